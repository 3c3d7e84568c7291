"""``@lean_kernel``: how the closed loop's per-tick kernels are compiled (no reference counts).

numba tracks every array it passes between compiled functions with an atomic reference count
(its runtime, NRT): a call that hands a record of arrays to a stage increments and decrements
the count of each array in it, and numba's pruning pass removes such pairs only within one
function. In the closed loop that was of the order of 100 atomic operations per tick, 15–18 %
of a run's CPU time (``perf``: the NRT_incref/NRT_decref bodies were the hottest code after
MuJoCo).

A kernel compiled with ``@lean_kernel`` is numba's ``njit(cache=True)`` without the runtime
(numba's ``_nrt=False`` option): it emits no reference counting at all. The price is that it
may not allocate (``np.empty``, ``np.zeros``, array expressions) or return an array; such a
kernel fails to compile with an error that names the allocation. It may call an ordinary
``@njit`` kernel that allocates and frees its own arrays (the fault-tolerant allocator's rare
refactorizations, the sensing estimator), as long as no new array crosses back. Work arrays
come from the caller instead (the records between stages, ``runs.loop.pipeline``).

Arrays handed to a lean kernel are owned by the caller, which keeps them alive for the call:
the closed loop's records and buffers are made in Python before the loop starts.

Every other kernel of the package says ``_nrt=True`` itself (``@njit(cache=True, _nrt=True)``),
and ``tests/common/test_lean_kernel.py`` checks it. numba compiles a callee that does not set
the flag with the flag of its first caller, keeps that one build for every caller of the same
signature, and caches it on disk under a key without the flag: a helper first reached from a
lean kernel was then its lean build for an ordinary caller too, in every process that loaded
the cache. A lean build that returns an array (``frames.rotation_matrix_into`` returns its
``out``) hands it back without a reference, which the ordinary caller then releases: the heap
broke ("double free") after a Gymnasium episode had filled the cache before a comparison.
"""

from __future__ import annotations

from numba import njit

lean_kernel = njit(cache=True, _nrt=False)
"""Decorator: ``@lean_kernel`` compiles a kernel that neither allocates nor counts references."""

"""The controller plug-in interface: what a controller declares, and its compiled kernel's ABI.

A controller is one :class:`Controller` object. It names itself, its gains (a frozen dataclass
that validates itself), the size of its internal state, and a compiled kernel that the closed
loop calls once per control tick. The built-in controllers (``control/smc.py`` …) are declared
exactly like a user's (``examples/pid_controller.py``) and found the same way
(``control/registry.py``).

The kernel's C signature (:data:`KERNEL_SIGNATURE`)::

    int64 kernel(double* parameters, int64 n_parameters,
                 double* state, int64 n_state,
                 double* tick, double* out)

- ``parameters``: the controller's constant vector for the run, built once by
  ``Controller.parameters(gains, context)`` (by default the gain fields in declaration order).
- ``state``: the controller's own state (integrators, previous values), ``state_size`` floats,
  zero at the start of a run, owned by the kernel.
- ``tick``: what the controller is given at this tick, :data:`TICK_SIZE` floats laid out by
  the ``TICK_*`` offsets: time [s], control period [s], measured η (6) [m, rad], measured ν
  (6) [m/s, rad/s], desired position p_d, velocity v_d and acceleration a_d (3 each) in the
  world frame [m, m/s, m/s²].
- ``out``: what it returns, :data:`OUT_SIZE` floats: the body wrench τ (6) [N, N m] and the
  sliding variable s (6) [m/s, rad/s] (or any 6 diagnostics; zeros if none).
- return value: :data:`KERNEL_OK`, or :data:`KERNEL_BAD_PARAMETERS` /
  :data:`KERNEL_BAD_STATE` when ``n_parameters`` / ``n_state`` is not what the kernel expects.
  The loop stops at the first non-zero status and the run fails with a message: a controller
  is never run on another controller's gains or state.

Why a C function pointer (numba ``cfunc``): the compiled loop takes the kernel as an argument,
so one loop serves every controller, and a function-pointer argument keeps the loop in numba's
on-disk cache across processes (a dispatcher argument would recompile the loop every process).
Write the kernel at module level with :func:`controller_kernel`, around an ``@njit`` function of
arrays (the ``tick`` function) that does the work: the ``tick`` function is what the
interpreted reference loop calls.

A controller in plain Python declares no kernel: its ``tick`` is an ordinary Python function of
numpy arrays with the same signature, which the compiled loop calls through a C callback of
:data:`KERNEL_SIGNATURE` (``control.python_tick``); :data:`KERNEL_PYTHON_FAILED` is reserved
for that callback (the tick raised, or returned no int status).

The kernel is compiled (or loaded from numba's on-disk cache) when a run first needs its
address, not when its module is imported (:class:`ControllerKernel`): listing the controllers,
or running one, compiles no other controller's kernel. The loop sees it as numba's first-class
function type of :data:`KERNEL_SIGNATURE` (numba's wrapper address protocol), the same type as
any other function pointer of that signature, so the loop's cached machine code serves them all.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import threading
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numba
import numba.experimental.function_type  # registers typeof of wrapper-address objects
import numpy as np
from numba import types
from numba.core.caching import FunctionCache
from numba.core.ccallback import CFunc
from numba.core.types import WrapperAddressProtocol

from odin_sim.control.model_terms import NominalModel
from odin_sim.control.regions import RegionArrays

TICK_TIME = 0
"""Offset of the time [s] in the tick record."""
TICK_DT = 1
"""Offset of the control period [s]."""
TICK_ETA = 2
"""Offset of the measured pose η (6): x, y, z [m] in W, ZYX Euler angles [rad]."""
TICK_NU = 8
"""Offset of the measured body velocity ν (6) [m/s, rad/s]."""
TICK_P_D = 14
"""Offset of the desired position p_d (3) [m] in W."""
TICK_V_D = 17
"""Offset of the desired velocity v_d (3) [m/s] in W."""
TICK_A_D = 20
"""Offset of the desired acceleration a_d (3) [m/s²] in W."""
TICK_SIZE = 23
"""Length of the tick record."""

OUT_TAU = 0
"""Offset of the body wrench τ (6) [N, N m] in the output record."""
OUT_SLIDING = 6
"""Offset of the sliding variable s (6) [m/s, rad/s]."""
OUT_SIZE = 12
"""Length of the output record."""

KERNEL_OK = 0
"""Kernel status: τ written."""
KERNEL_BAD_PARAMETERS = 1
"""Kernel status: the parameter vector's length is not the kernel's."""
KERNEL_BAD_STATE = 2
"""Kernel status: the state vector's length is not the kernel's."""
KERNEL_PYTHON_FAILED = -1
"""Kernel status, reserved: a plain-Python tick raised, or returned no int status
(``control.python_tick``: the adapter keeps what happened and the run reports it)."""

_DOUBLE_P = types.CPointer(types.float64)
KERNEL_SIGNATURE = types.int64(_DOUBLE_P, types.int64, _DOUBLE_P, types.int64, _DOUBLE_P, _DOUBLE_P)
"""C signature of every controller kernel (see the module docstring)."""


_COMPILE_LOCK = threading.Lock()
"""Held while a :class:`ControllerKernel` is compiled (two threads compile it once)."""


class ControllerKernel(WrapperAddressProtocol):
    """A controller kernel compiled on first use: a cached numba ``cfunc`` of
    :data:`KERNEL_SIGNATURE` around ``func``, built when its address is first asked for.

    Passed to a compiled function it is numba's first-class function type of the signature
    (``numba.core.types.WrapperAddressProtocol``): numba asks for :meth:`__wrapper_address__`
    when the call starts, which compiles the kernel, or loads it from numba's on-disk cache,
    once per process.

    Parameters
    ----------
    func : Callable
        The kernel's Python function, ``kernel(parameters, n_parameters, state, n_state, tick,
        out) -> status`` on C pointers (``carray`` views inside), as :data:`KERNEL_SIGNATURE`
        types it.
    """

    def __init__(self, func: Callable) -> None:
        functools.update_wrapper(self, func)
        self.py_func = func
        self._compiled: CFunc | None = None

    def signature(self) -> Any:
        """The kernel's numba signature.

        Returns
        -------
        numba.core.typing.templates.Signature
            :data:`KERNEL_SIGNATURE`.
        """
        return KERNEL_SIGNATURE

    @property
    def compiled(self) -> CFunc:
        """The numba ``cfunc``, compiled or loaded from the on-disk cache on first access."""
        with _COMPILE_LOCK:
            if self._compiled is None:
                self._compiled = numba.cfunc(KERNEL_SIGNATURE, cache=True)(self.py_func)
            return self._compiled

    @property
    def is_compiled(self) -> bool:
        """Whether this process has compiled (or loaded) the kernel yet."""
        return self._compiled is not None

    def cache(self) -> FunctionCache:
        """numba's on-disk cache of the kernel (what :attr:`compiled` loads from or fills).

        Returns
        -------
        numba.core.caching.FunctionCache
            The cache of ``func``, keyed like numba's own (``runs.loop.kernel_needs`` asks it
            whether the kernel is there).
        """
        return FunctionCache(self.py_func)

    def __wrapper_address__(self) -> int:
        return self.compiled.address

    def __repr__(self) -> str:
        return f"<controller kernel {self.py_func.__module__}.{self.py_func.__qualname__}>"


def controller_kernel(func: Callable) -> Any:
    """Declare ``func`` a controller kernel (:class:`ControllerKernel`: a cached numba ``cfunc``
    of the signature, compiled when a run first needs it).

    Use it at module level: a kernel built inside a function misses numba's cache in every new
    process. With ``NUMBA_DISABLE_JIT=1`` (the interpreted reference) nothing is compiled and
    ``func`` is returned as it is; only the ``tick`` function is called then.

    Parameters
    ----------
    func : Callable
        The kernel's Python function (:class:`ControllerKernel`, ``func``).

    Returns
    -------
    ControllerKernel or Callable
        The lazily compiled kernel, or ``func`` itself when numba's JIT is disabled.
    """
    if numba.config.DISABLE_JIT:
        return func
    return ControllerKernel(func)


def is_controller_kernel(kernel: object) -> bool:
    """Whether ``kernel`` is a kernel of :data:`KERNEL_SIGNATURE`: a :class:`ControllerKernel`,
    or a numba ``cfunc`` compiled with that signature.

    Parameters
    ----------
    kernel : object
        What a :class:`Controller` declares as its kernel.

    Returns
    -------
    bool
        True for a kernel the compiled loop can call.
    """
    if isinstance(kernel, ControllerKernel):
        return True
    return isinstance(kernel, CFunc) and kernel._sig == KERNEL_SIGNATURE


def _python_function(tick: Callable) -> Callable:
    return getattr(tick, "py_func", tick)


def where_defined(tick: Callable) -> str:
    """``file, line N`` of ``tick``'s definition (what a message names), or its ``repr``.

    Parameters
    ----------
    tick : Callable
        A tick function: a plain Python function, or a numba dispatcher (its ``py_func`` is
        the one looked up).

    Returns
    -------
    str
        ``"<file>, line <N>"`` of the function's first line, or ``repr(tick)`` for a callable
        without Python code (a builtin).
    """
    code = getattr(_python_function(tick), "__code__", None)
    if code is None:
        return repr(tick)
    return f"{code.co_filename}, line {code.co_firstlineno}"


def check_tick_signature(owner: str, tick: Callable) -> None:
    """Refuse a tick that cannot be called as ``tick(parameters, state, tick_record, out)``.

    A callable whose signature cannot be read (a builtin) is let through: its first call tells.

    Parameters
    ----------
    owner : str
        What the message names first: the controller (e.g. ``controller 'pid'``).
    tick : Callable
        The tick function (a numba dispatcher is checked through its ``py_func``).

    Raises
    ------
    ControllerError
        Naming the controller, the function's parameters and where it is defined.
    """
    function = _python_function(tick)
    try:
        signature = inspect.signature(function)
    except (TypeError, ValueError):  # a builtin without a signature: its first call tells
        return
    try:
        signature.bind(None, None, None, None)
    except TypeError:
        name = getattr(function, "__qualname__", repr(function))
        raise ControllerError(
            f"{owner}: tick must take four arguments (parameters, state, tick_record, out) and "
            f"return an int status; {name}{signature} ({where_defined(tick)}) does not"
        ) from None


@dataclass(frozen=True)
class ControllerContext:
    """What a controller may read to build its parameter vector, once per run.

    Attributes
    ----------
    nominal : NominalModel
        The controller's nominal model of the vehicle: M̂ [kg, kg m²] and the coefficients of
        Ĉ, D̂ and ĝ, in SI units (``control.model_terms``).
    region : RegionArrays
        The scenario's objective region as kernel arrays: kinds, parameters (n, 3) [m] and
        the gain k_p [1/m²] (``control.regions``).
    dt_control : float
        The control period [s].
    """

    nominal: NominalModel
    region: RegionArrays
    dt_control: float


def gain_vector(gains: object, context: ControllerContext | None = None) -> np.ndarray:
    """The gain dataclass's fields in declaration order, as float64: the default parameters.

    Parameters
    ----------
    gains : object
        A controller's frozen gains dataclass (each field in its own unit).
    context : ControllerContext, optional
        Ignored by this default.

    Returns
    -------
    numpy.ndarray
        (n_fields,) float64, in the fields' units.
    """
    del context  # the default ignores it
    return np.array([float(getattr(gains, f.name)) for f in dataclasses.fields(gains)])


class ControllerError(ValueError):
    """A controller that cannot be found, loaded or used (one line for the user)."""


class ControllerRaisedError(RuntimeError):
    """A plain-Python tick raised during a run: the run has no result (one line naming the
    file, the line and the exception; the CLI exits 1, as for any run that failed)."""


@dataclass(frozen=True)
class Controller:
    """A controller plug-in.

    Attributes
    ----------
    name : the name runs, metrics and recordings use (``odin-sim run --controller NAME``)
    description : one line for ``odin-sim list``
    gains : a frozen dataclass type whose fields (all with defaults) are the tunable gains;
        its ``__post_init__`` validates them (``odin_sim.common.validation``)
    state_size : length of the kernel's state vector [-]
    kernel : the compiled kernel (:func:`controller_kernel`); omitted (None) for a controller
        in plain Python
    tick : the ``@njit`` function of arrays the kernel wraps,
        ``tick(parameters, state, tick_record, out) -> status``; without a kernel, a plain
        Python function of the same signature, which the compiled loop calls at each control
        tick (``control.python_tick``) with numpy views of its records
    parameters : ``(gains, context) -> float64 vector`` for the kernel (default
        :func:`gain_vector`)
    tracks_region : whether the controller tracks the scenario's region rather than the point
        (metrics then measure the error beyond the region)
    label : its name in figures (default: ``name``)
    """

    name: str
    description: str
    gains: type
    state_size: int
    kernel: Any = None
    tick: Callable = None  # type: ignore[assignment]  (required: checked in __post_init__)
    parameters: Callable[[Any, ControllerContext], np.ndarray] = gain_vector
    tracks_region: bool = False
    label: str = ""

    def __post_init__(self) -> None:
        owner = f"controller {self.name!r}" if isinstance(self.name, str) else "controller"
        if not isinstance(self.name, str) or not self.name.isidentifier():
            raise ControllerError(f"{owner}: name must be a Python identifier, got {self.name!r}")
        if not (dataclasses.is_dataclass(self.gains) and isinstance(self.gains, type)):
            raise ControllerError(f"{owner}: gains must be a dataclass type, got {self.gains!r}")
        if not self.gains.__dataclass_params__.frozen:  # type: ignore[attr-defined]
            raise ControllerError(f"{owner}: gains must be a frozen dataclass")
        if isinstance(self.state_size, bool) or not isinstance(self.state_size, int):
            raise ControllerError(f"{owner}: state_size must be an int, got {self.state_size!r}")
        if self.state_size < 0:
            raise ControllerError(f"{owner}: state_size must be >= 0, got {self.state_size}")
        if not callable(self.tick) or not callable(self.parameters):
            raise ControllerError(f"{owner}: tick and parameters must be callable")
        if self.kernel is None:
            check_tick_signature(owner, self.tick)
        elif not numba.config.DISABLE_JIT and not is_controller_kernel(self.kernel):
            raise ControllerError(
                f"{owner}: kernel must be built with odin_sim.control.interface.controller_kernel "
                f"(a numba cfunc of signature {KERNEL_SIGNATURE}), or omitted for a tick in "
                "plain Python"
            )

    @property
    def is_python(self) -> bool:
        """Whether the tick is plain Python (no kernel declared): the loop calls it through
        ``control.python_tick``'s C callback."""
        return self.kernel is None

    def make_gains(self, overrides: Mapping[str, object] | None = None) -> Any:
        """The gain object: the dataclass defaults with ``overrides`` applied and validated.

        Parameters
        ----------
        overrides : Mapping[str, object], optional
            Gain field name → value, in the field's unit (the dataclass says it).

        Returns
        -------
        Any
            An instance of :attr:`gains`, validated by its ``__post_init__``.

        Raises
        ------
        ValueError
            For an unknown gain name or an invalid value (the message names the field).
        """
        overrides = dict(overrides or {})
        known = {f.name for f in dataclasses.fields(self.gains)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            expected = ", ".join(sorted(known))
            raise ValueError(f"{self.name}.{unknown[0]}: unknown gain; expected one of {expected}")
        return self.gains(**overrides)

    def parameter_vector(self, gains: object, context: ControllerContext) -> np.ndarray:
        """``parameters(gains, context)`` as a contiguous float64 vector, checked finite.

        Parameters
        ----------
        gains : object
            The controller's gains (:meth:`make_gains`).
        context : ControllerContext
            The run's nominal model, region and control period.

        Returns
        -------
        numpy.ndarray
            The kernel's constant vector (n_parameters,), float64.

        Raises
        ------
        ControllerError
            When ``parameters`` returns anything but a finite 1-D vector.
        """
        vector = np.ascontiguousarray(self.parameters(gains, context), dtype=np.float64)
        if vector.ndim != 1 or not np.all(np.isfinite(vector)):
            raise ControllerError(
                f"controller {self.name!r}: parameters() must return a finite 1-D vector, got "
                f"shape {vector.shape}"
            )
        return vector

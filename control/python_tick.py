"""A controller in plain Python: its ``tick`` called by the compiled loop through a C callback.

A :class:`~odin_sim.control.interface.Controller` declared without a ``kernel`` has a plain
Python ``tick(parameters, state, tick_record, out) -> status`` (numpy arrays in, an int
status out, as the compiled ``tick`` of ``control.interface``). The closed loop stays compiled:
at each control tick it calls the controller through a function pointer of
:data:`~odin_sim.control.interface.KERNEL_SIGNATURE`, and for a plain-Python tick that pointer
is a ``ctypes`` callback (:class:`PythonKernel`) into this process's interpreter. numba types
the callback as it types a compiled kernel (its wrapper address protocol, the same
first-class function type), so the loop's cached machine code serves both: nothing is
compiled for a Python controller, and the physics, hydrodynamics, sensing, allocation and
thrusters between two ticks run compiled.

The callback takes its pointers as ``c_void_p`` (plain ints: half the cost of ctypes' pointer
objects, measured ≈ 0.4–0.5 µs against ≈ 1.1 µs per call) and hands the user's function numpy
views of the loop's own records, made once per run and made again only if an address changes
(no array is allocated per call). The arrays are those records: the tick record and ``out``
are overwritten at every tick, so a tick that keeps one past its call must copy it.

Nothing may unwind through C: the callback catches every exception of the user's function,
keeps it (:attr:`PythonKernel.failure`) and returns
:data:`~odin_sim.control.interface.KERNEL_PYTHON_FAILED`; the loop stops at that status and the
run raises :func:`failure_error`'s error: ``ControllerRaisedError`` naming the file, line and
exception, ``ControllerError`` for a tick that returned no int status, or the stop signal
itself (Ctrl-C, SIGTERM: ``runs.stopping``) unchanged. A signal's handler can also run at the
very entry of the callback, before any ``try`` (Python checks for pending signals when a
function starts); ctypes then reports the exception to ``sys.unraisablehook`` and returns to
the loop. While a loop with a Python tick runs, :func:`guarded` puts a hook there that hands
such an exception to its callback, which fails on the next tick (or, at the last tick of the
loop's call, :func:`settled` makes it the status the loop returns).
"""

from __future__ import annotations

import contextlib
import ctypes
import sys
import threading
import traceback
from collections.abc import Callable, Iterator
from typing import TYPE_CHECKING, Any

import numba.experimental.function_type  # noqa: F401  (registers typeof of wrapper addresses)
import numpy as np
from numba.core.types import WrapperAddressProtocol

from odin_sim.control.interface import (
    KERNEL_PYTHON_FAILED,
    KERNEL_SIGNATURE,
    OUT_SIZE,
    TICK_SIZE,
    ControllerError,
    ControllerRaisedError,
    _python_function,
    where_defined,
)

if TYPE_CHECKING:
    from odin_sim.control.interface import Controller

_CALLBACK_TYPE = ctypes.CFUNCTYPE(
    ctypes.c_int64,
    ctypes.c_void_p, ctypes.c_int64, ctypes.c_void_p, ctypes.c_int64, ctypes.c_void_p,
    ctypes.c_void_p,
)  # fmt: skip
"""The C signature of :data:`KERNEL_SIGNATURE` for ctypes, pointers as ``void*`` (ints)."""

_INT64_MIN, _INT64_MAX = -(2**63), 2**63 - 1
_DOUBLE_P = ctypes.POINTER(ctypes.c_double)


class _BadStatusError(Exception):
    """A tick returned something that is not an int64 status."""

    def __init__(self, status: object) -> None:
        super().__init__(status)
        self.status = status


class PythonKernel(WrapperAddressProtocol):
    """One run's C-callable kernel around a plain-Python ``tick``.

    Passed to the compiled loop in place of a compiled kernel: numba reads
    :meth:`__wrapper_address__` (the ctypes callback's address) and :meth:`signature` when the
    call starts. :attr:`failure` holds what stopped the run (an exception of the tick, a
    status that is not an int), None while it runs well. One per run: it keeps that run's
    views and failure. It pickles as its controller (the callback is made again).

    Parameters
    ----------
    controller : Controller
        A controller without a compiled kernel (``is_python``): its ``tick`` is called.
    """

    def __init__(self, controller: Controller) -> None:
        self.controller = controller
        self.tick = controller.tick
        self.failure: BaseException | None = None
        self._addresses: tuple[int | None, ...] = (-1, -1, -1, -1)
        self._views: tuple[np.ndarray, ...] = ()
        self._callback = _CALLBACK_TYPE(self._from_c)

    def signature(self) -> Any:
        """The kernel's numba signature (:data:`KERNEL_SIGNATURE`).

        Returns
        -------
        numba.core.typing.templates.Signature
            ``int64(float64*, int64, float64*, int64, float64*, float64*)``, the same as a
            compiled kernel's.
        """
        return KERNEL_SIGNATURE

    def __wrapper_address__(self) -> int:
        return ctypes.cast(self._callback, ctypes.c_void_p).value  # type: ignore[return-value]

    def __reduce__(self) -> tuple:
        return (PythonKernel, (self.controller,))

    def __repr__(self) -> str:
        return f"<Python kernel of controller {self.controller.name!r}>"

    def call(
        self, parameters: np.ndarray, state: np.ndarray, tick: np.ndarray, out: np.ndarray
    ) -> int:
        """``tick(parameters, state, tick_record, out)``'s status; any exception of it, or a
        status that is not an int64, kept in :attr:`failure` and
        :data:`KERNEL_PYTHON_FAILED` returned (what the interpreted loop calls, too).

        Parameters
        ----------
        parameters : ndarray
            The controller's parameter vector for the run.
        state : ndarray
            Its state (``state_size`` floats), updated by the tick.
        tick : ndarray, shape (TICK_SIZE,)
            The tick record: time [s], dt [s], η [m, rad], ν [m/s, rad/s], p_d [m], v_d
            [m/s], a_d [m/s²].
        out : ndarray, shape (OUT_SIZE,)
            Receives τ (6) [N, N m] and s (6) [m/s, rad/s].

        Returns
        -------
        int
            The tick's status (a NumPy integer as an int), or ``KERNEL_PYTHON_FAILED`` once a
            failure is kept (the tick is then not called again).
        """
        if self.failure is not None:
            return KERNEL_PYTHON_FAILED
        try:
            status = self.tick(parameters, state, tick, out)
        except BaseException as exc:  # Ctrl-C too: nothing unwinds through C
            self.failure = exc
            return KERNEL_PYTHON_FAILED
        if type(status) is int and _INT64_MIN <= status <= _INT64_MAX:
            return status
        return self._status(status)

    def _status(self, status: object) -> int:
        """A status that is not a plain int: a numpy integer's value, or the failure kept."""
        if isinstance(status, np.integer) and _INT64_MIN <= status <= _INT64_MAX:
            return int(status)
        self.failure = _BadStatusError(status)
        return KERNEL_PYTHON_FAILED

    def _from_c(
        self,
        parameters: int | None,
        n_parameters: int,
        state: int | None,
        n_state: int,
        tick: int | None,
        out: int | None,
    ) -> int:
        """The C callback: :meth:`call` on the views of the loop's records (bound once; again
        only if an address changes), written out here (one Python call less per tick)."""
        try:
            if (parameters, state, tick, out) != self._addresses:
                self._bind(parameters, n_parameters, state, n_state, tick, out)
            if self.failure is not None:
                return KERNEL_PYTHON_FAILED
            views = self._views
            status = self.tick(views[0], views[1], views[2], views[3])
            if type(status) is int and _INT64_MIN <= status <= _INT64_MAX:
                return status
            return self._status(status)
        except BaseException as exc:  # the tick's, or a signal between two bytecodes
            if self.failure is None:
                self.failure = exc
            return KERNEL_PYTHON_FAILED

    def _bind(
        self,
        parameters: int | None,
        n_parameters: int,
        state: int | None,
        n_state: int,
        tick: int | None,
        out: int | None,
    ) -> None:
        self._views = (
            _view(parameters, n_parameters), _view(state, n_state), _view(tick, TICK_SIZE),
            _view(out, OUT_SIZE),
        )  # fmt: skip
        self._addresses = (parameters, state, tick, out)


def _view(address: int | None, length: int) -> np.ndarray:
    """A float64 vector of ``length`` over the loop's memory at ``address`` (not a copy)."""
    if not address or length <= 0:
        return np.empty(0)
    return np.ctypeslib.as_array(ctypes.cast(address, _DOUBLE_P), shape=(length,))


def failure_error(kernel: object, tick: int, dt_control: float) -> BaseException | None:
    """The error a run stopped by ``kernel`` at ``tick`` raises, or None if ``kernel`` is no
    :class:`PythonKernel` or it kept no failure (the status is then the tick's own).

    A stop signal (``KeyboardInterrupt``, ``SystemExit``) is given back as it is; an
    exception of the tick becomes a :class:`ControllerRaisedError`, a wrong status a
    :class:`ControllerError`, each one line.

    Parameters
    ----------
    kernel : object
        What the loop was handed (:func:`loop_kernel`).
    tick : int
        The control tick the run stopped at (0-based).
    dt_control : float
        The control period [s]: the message gives t = tick · dt_control [s].

    Returns
    -------
    BaseException or None
        The error to raise (naming the controller, the tick, t [s] and where the tick
        raised), or None.
    """
    if not isinstance(kernel, PythonKernel) or kernel.failure is None:
        return None
    failure, name = kernel.failure, kernel.controller.name
    at = f"at tick {tick} (t = {tick * dt_control:.6g} s)"
    if isinstance(failure, _BadStatusError):
        return ControllerError(
            f"controller {name!r}: its tick ({where_defined(kernel.tick)}) returned "
            f"{_short(repr(failure.status))} {at}; expected an int status (KERNEL_OK, 0, "
            "once τ is written to out)"
        )
    if not isinstance(failure, Exception):
        return failure  # KeyboardInterrupt (runs.stopping's StopRequested), SystemExit
    text = f"{type(failure).__name__}: {failure}" if str(failure) else type(failure).__name__
    return ControllerRaisedError(
        f"controller {name!r}: its tick raised {_short(text)} ({_location(failure, kernel.tick)}) "
        f"{at}"
    )


def _short(text: str, limit: int = 300) -> str:
    """``text`` on one line (runs of whitespace as one space), cut to ``limit`` characters."""
    text = " ".join(text.split())
    return text if len(text) <= limit else f"{text[: limit - 1]}…"


def _location(failure: BaseException, tick: Callable) -> str:
    """``file, line N, in function`` of the tick's innermost frame in its own file (where the
    user's code raised, or called what raised), and the frame that raised if it is another."""
    frames = [
        frame
        for frame in traceback.extract_tb(failure.__traceback__)
        if frame.filename != __file__  # the adapter's own frames
    ]
    if not frames:
        return where_defined(tick)
    code = getattr(_python_function(tick), "__code__", None)
    own = [f for f in frames if code is not None and f.filename == code.co_filename]
    frame = (own or frames)[-1]
    text = f"{frame.filename}, line {frame.lineno}, in {frame.name}"
    raised = frames[-1]
    if raised is not frame:
        text += f"; raised in {raised.filename}, line {raised.lineno}, in {raised.name}"
    return text


_HOOK_LOCK = threading.Lock()
_hook_users = 0
_previous_hook: Callable[[Any], object] | None = None


def _unraisable(unraisable: Any) -> None:
    """``sys.unraisablehook`` while :func:`guarded`: an exception ctypes could not hand back
    from a :class:`PythonKernel`'s callback (a signal handled at its entry) is kept as that
    kernel's failure; anything else goes to the previous hook."""
    owner = getattr(unraisable.object, "__self__", None)
    if isinstance(owner, PythonKernel) and unraisable.exc_value is not None:
        if owner.failure is None:
            owner.failure = unraisable.exc_value
        return
    (_previous_hook or sys.__unraisablehook__)(unraisable)


@contextlib.contextmanager
def guarded(kernel: object) -> Iterator[None]:
    """A block in which the compiled loop may call ``kernel``: if it is a
    :class:`PythonKernel`, ``sys.unraisablehook`` hands it the exceptions its callback could
    not catch (see the module docstring); the previous hook is back when the last block ends.
    Nothing is changed for a compiled kernel.

    Parameters
    ----------
    kernel : object
        What the loop is handed (:func:`loop_kernel`).

    Yields
    ------
    None
        Once, with the hook in place for a :class:`PythonKernel`.
    """
    global _hook_users, _previous_hook
    if not isinstance(kernel, PythonKernel):
        yield
        return
    with _HOOK_LOCK:
        if _hook_users == 0:
            _previous_hook = sys.unraisablehook
            sys.unraisablehook = _unraisable
        _hook_users += 1
    try:
        yield
    finally:
        with _HOOK_LOCK:
            _hook_users -= 1
            if _hook_users == 0:
                if sys.unraisablehook is _unraisable:
                    sys.unraisablehook = _previous_hook or sys.__unraisablehook__
                _previous_hook = None


def settled(kernel: object, status: int, row: int, last_row: int) -> tuple[int, int]:
    """The loop's (status, row), with a failure that ctypes could not return to it (kept by
    :func:`guarded`'s hook while the loop went on to its end) made the status of ``last_row``,
    so that the run still stops with it.

    Parameters
    ----------
    kernel : object
        What the loop was handed.
    status : int
        The loop's status (0: it ran to its end).
    row : int
        The row the loop stopped at (its last row when the status is 0).
    last_row : int
        The chunk's last row.

    Returns
    -------
    tuple[int, int]
        (``KERNEL_PYTHON_FAILED``, ``last_row``) for a Python kernel with a kept failure after
        a status of 0; else (``status``, ``row``) unchanged.
    """
    if status == 0 and isinstance(kernel, PythonKernel) and kernel.failure is not None:
        return KERNEL_PYTHON_FAILED, last_row
    return status, row


def loop_kernel(controller: Controller) -> Any:
    """What the compiled loop is handed for ``controller``: its compiled kernel, or a new
    :class:`PythonKernel` (one per run) for a plain-Python tick.

    Parameters
    ----------
    controller : Controller
        The run's controller.

    Returns
    -------
    ControllerKernel or PythonKernel
        ``controller.kernel``, or a new :class:`PythonKernel` of it.
    """
    return PythonKernel(controller) if controller.is_python else controller.kernel

"""The compiled kernels a command's runs need, whether numba's on-disk cache holds them, and the
one line the CLI prints while they compile.

A run calls a few compiled functions from Python, and every other kernel is compiled into one
of them: the closed loop in the form its scenario asks for (``runs.loop.closed_loop.loop_form``:
ideal or realistic sensing, blind or fault-tolerant allocation; one entry of
``closed_loop_chunk`` per form), its controller's kernel (``control.interface.ControllerKernel``)
and three small helpers (the initial attitude's quaternion, the rotation of a quaternion,
MuJoCo's zero timer). Each need is a :class:`KernelNeed`, a small picklable value that a worker
process can be handed to compile it (:func:`compile_need`).

Cold or warm is numba's own test (:func:`is_cached`): whether the function's cache index (its
``.nbi`` file in the cache folder) holds the key numba would look up, i.e. the signature, this
machine's CPU and the function's bytecode, with the index stamped with the source file's
present time and size (numba's ``Cache._index_key`` and ``IndexDataCacheFile._load_index``).
An entry found there is loaded instead of compiled.

The expected time of the notice (:func:`notice`) is an estimate from times measured on a
2-core machine (:data:`EXPECTED_S`), spread over the processes that compile.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numba
from numba.core.caching import FunctionCache
from numba.core.registry import cpu_target

from odin_sim.common.frames import quat_to_rotation, quat_wxyz_from_euler
from odin_sim.common.mujoco_timers import TIMER_SIGNATURE, _zero_seconds, zero_timer
from odin_sim.control.interface import ControllerKernel
from odin_sim.control.registry import load_controller
from odin_sim.hydro.simulator import helper_argument_types
from odin_sim.runs.config.scenario import load_scenario
from odin_sim.runs.config.toml import toml_value
from odin_sim.runs.errors import PROG
from odin_sim.runs.loop.closed_loop import closed_loop_chunk, loop_argument_types, loop_form

if TYPE_CHECKING:
    from odin_sim.runs.config.campaign import Campaign
    from odin_sim.runs.config.scenario import Scenario
    from odin_sim.runs.config.tuning import Tuning

LOOP = "loop"
CONTROLLER = "controller"
HELPERS = "helpers"

EXPECTED_S: dict[str, float] = {
    "loop": 5.0,
    "loop realistic sensing": 16.0,
    "loop box_qp": 10.0,
    "helpers": 0.5,
    "smc": 2.0,
    "fuzzy_smc": 3.0,
    "stsmc": 2.5,
    "region_stsmc": 5.5,
    "plug-in": 3.0,
}
"""Seconds to compile each kind of kernel (measured on this project's 2-core machine, rounded
up): the loop, and what realistic sensing and the box-QP allocator add to it; the built-in
controllers; a plug-in controller (a guess)."""


@dataclass(frozen=True, order=True)
class KernelNeed:
    """One compiled function (or, for ``helpers``, three small ones) that a run needs.

    ``kind`` is :data:`LOOP` (with ``realistic`` and ``allocator``: the loop's form),
    :data:`CONTROLLER` (with ``controller``: a name or ``path/file.py:NAME``) or
    :data:`HELPERS`.

    Attributes
    ----------
    kind : str
        :data:`LOOP`, :data:`CONTROLLER` or :data:`HELPERS`.
    realistic : bool
        The loop's form: realistic sensing.
    allocator : str
        The loop's form: the allocator's name.
    controller : str
        The controller's name or file spec.
    """

    kind: str
    realistic: bool = False
    allocator: str = ""
    controller: str = ""

    @property
    def label(self) -> str:
        """What it is, for the notice."""
        if self.kind == LOOP:
            sensing = "realistic" if self.realistic else "ideal"
            return f"the closed loop for {sensing} sensing and {self.allocator} allocation"
        if self.kind == CONTROLLER:
            return f"the {self.controller} controller"
        return "three small helpers"

    @property
    def expected_s(self) -> float:
        """About how long it takes to compile [s] (:data:`EXPECTED_S`)."""
        if self.kind == LOOP:
            extra = EXPECTED_S["loop realistic sensing"] if self.realistic else 0.0
            if self.allocator == "box_qp":
                extra += EXPECTED_S["loop box_qp"]
            return EXPECTED_S["loop"] + extra
        if self.kind == CONTROLLER:
            return EXPECTED_S.get(self.controller, EXPECTED_S["plug-in"])
        return EXPECTED_S["helpers"]


def run_needs(scenario: Scenario, controller: str) -> frozenset[KernelNeed]:
    """The kernels a run of ``controller`` (a name or file spec) on ``scenario`` calls from
    Python; none with ``NUMBA_DISABLE_JIT=1``.

    Parameters
    ----------
    scenario : Scenario
        The run's scenario (its loop form).
    controller : str
        The controller's name or ``path/file.py:NAME``.

    Returns
    -------
    frozenset[KernelNeed]
        The loop of its form, the controller, the helpers.
    """
    if numba.config.DISABLE_JIT:
        return frozenset()

    realistic, allocator = loop_form(scenario)
    return frozenset(
        {
            KernelNeed(LOOP, realistic=realistic, allocator=allocator),
            KernelNeed(CONTROLLER, controller=controller),
            KernelNeed(HELPERS),
        }
    )


def campaign_needs(campaign: Campaign) -> frozenset[KernelNeed]:
    """The kernels a campaign's runs need (``runs.config.campaign``): each controller with each loop
    form its grid reaches.

    The form depends only on a scenario's ``[sensing]`` and ``[thrusters]`` tables, which
    sampled keys (numbers) cannot switch, so one grid combination is loaded (as the campaign's
    runs load it) per scenario file and distinct values under those two tables, not one per
    run.

    Parameters
    ----------
    campaign : Campaign
        The campaign.

    Returns
    -------
    frozenset[KernelNeed]
        The union of :func:`run_needs` over its forms and controllers.
    """
    forms: dict[tuple, Scenario] = {}
    for combo in campaign.combinations():
        scenario = str(combo.get("scenario", campaign.scenarios[0]))
        settings = {**campaign.fixed, **{k: v for k, v in combo.items() if k != "scenario"}}
        relevant = tuple(
            (key, toml_value(value))
            for key, value in settings.items()
            if key.split(".")[0] in ("sensing", "thrusters")
        )
        if (scenario, relevant) not in forms:
            overrides = [f"{key}={toml_value(value)}" for key, value in settings.items()]
            forms[scenario, relevant] = load_scenario(scenario, overrides)
    return frozenset().union(
        *(run_needs(s, c) for s in forms.values() for c in campaign.controllers)
    )


def tuning_needs(tuning: Tuning) -> frozenset[KernelNeed]:
    """The kernels a tuning's trials need (``runs.config.tuning``): one scenario, one controller
    (the gains a trial sets do not change the loop's form).

    Parameters
    ----------
    tuning : Tuning
        The tuning.

    Returns
    -------
    frozenset[KernelNeed]
        :func:`run_needs` of its scenario and controller.
    """
    return run_needs(load_scenario(tuning.scenario, tuning.base_overrides()), tuning.controller)


def _entries(need: KernelNeed) -> list[tuple[Any, Any]]:
    """(numba cache, signature) of each function of ``need`` that numba compiles on demand."""
    if need.kind == LOOP:
        signature = loop_argument_types(need.realistic, need.allocator)
        return [(closed_loop_chunk._cache, signature)]
    if need.kind == CONTROLLER:
        kernel = load_controller(need.controller).kernel
        if not isinstance(kernel, ControllerKernel):
            return []  # a cfunc built by the plug-in itself: compiled when it was imported
        return [(kernel.cache(), kernel.signature())]

    attitude, rotation = helper_argument_types()
    return [
        (quat_wxyz_from_euler._cache, attitude),
        (quat_to_rotation._cache, rotation),
        (FunctionCache(_zero_seconds), TIMER_SIGNATURE),
    ]


def is_cached(need: KernelNeed) -> bool:
    """Whether numba's on-disk cache holds every function of ``need`` for this machine (what
    numba would load rather than compile).

    Parameters
    ----------
    need : KernelNeed
        What to look up.

    Returns
    -------
    bool
        Every entry is in the cache's index.
    """
    codegen = cpu_target.target_context.codegen()
    for cache, signature in _entries(need):
        key = cache._index_key(signature, codegen)
        if key not in cache._cache_file._load_index():
            return False
    return True


def missing(needs: Iterable[KernelNeed]) -> list[KernelNeed]:
    """The needs numba's cache does not hold, the longest to compile first.

    Parameters
    ----------
    needs : Iterable[KernelNeed]
        What a run or campaign needs.

    Returns
    -------
    list[KernelNeed]
        Those not cached, by expected compile time [s], longest first.
    """
    return sorted(
        (need for need in set(needs) if not is_cached(need)),
        key=lambda need: (-need.expected_s, need),
    )


def compile_need(need: KernelNeed) -> None:
    """Compile ``need`` in this process (numba saves it in its cache), or load it if cached.

    Parameters
    ----------
    need : KernelNeed
        What to compile.

    Returns
    -------
    None
    """
    if need.kind == LOOP:
        closed_loop_chunk.compile(loop_argument_types(need.realistic, need.allocator))
    elif need.kind == CONTROLLER:
        kernel = load_controller(need.controller).kernel
        if isinstance(kernel, ControllerKernel):
            kernel.compiled  # noqa: B018  (compiles or loads it)
    else:
        attitude, rotation = helper_argument_types()
        quat_wxyz_from_euler.compile(attitude)
        quat_to_rotation.compile(rotation)
        zero_timer()


def compile_quietly(need: KernelNeed) -> None:
    """:func:`compile_need` (its parameter and result), any error dropped: the run that needs
    the kernel compiles it again and reports the error as the run's own (a pool's warm-up
    task).

    Parameters
    ----------
    need : KernelNeed
        As :func:`compile_need`.

    Returns
    -------
    None
    """
    try:
        compile_need(need)
    except Exception:
        pass


def expected_seconds(needs: Sequence[KernelNeed], processes: int) -> float:
    """About how long compiling ``needs`` takes on ``processes`` processes [s]: the longest
    first, each to the least busy process (what a pool does with them in that order).

    Parameters
    ----------
    needs : Sequence[KernelNeed]
        What to compile.
    processes : int
        Processes compiling in parallel.

    Returns
    -------
    float
        The longest process's total [s].
    """
    loads = [0.0] * max(1, min(processes, len(needs) or 1))
    for need in sorted(needs, key=lambda n: -n.expected_s):
        loads[loads.index(min(loads))] += need.expected_s
    return max(loads)


def notice(needs: Sequence[KernelNeed], processes: int = 1, what: str = "this run needs") -> str:
    """The line the CLI prints once while ``needs`` compile (``processes`` in parallel);
    ``what`` names who needs them.

    Parameters
    ----------
    needs : Sequence[KernelNeed]
        What compiles.
    processes : int
        Processes compiling in parallel.
    what : str
        Who needs them, in the sentence.

    Returns
    -------
    str
        One line, with the expected time [s] rounded up to 5 s and numba's cache folder.
    """
    seconds = 5 * math.ceil(expected_seconds(needs, processes) / 5)
    names = ", ".join(need.label for need in needs)
    return (
        f"{PROG}: compiling the simulation kernels {what}, first time only (about "
        f"{seconds} s): {names}; cache: {numba.config.CACHE_DIR}"
    )

"""Throughput of the Gymnasium environments against MuJoCo's bare step on the same machine.

Run by hand (not a timed test), from the repository root::

    python benchmarks/envs.py [--repeats 11] [--steps 20]

For N = 1, 16 and 64 vehicles, ``gymnasium.make_vec("odin_sim/StationKeeping-v0", num_envs=N,
vectorization_mode="vector_entry_point")`` (and the single env ``gymnasium.make`` for N = 1)
takes ``--steps`` agent steps with random actions (a ∈ U[−0.3, 0.3]⁶, long episodes so that no
reset falls inside a timed round). Printed: agent steps/s and physics steps/s (50 per agent
step at the default 0.05 s period and 1 ms physics).

Baseline, measured in the same rounds: MuJoCo's bare ``mj_step`` on one MjData of the same
model (started in an env vehicle's state, as the other bare items), from a compiled loop (the
floor: no forces, no controller, no Python), as steps/s on one core; issue 21's target is
N = 64 at ≥ 0.7 × floor × cores (the cores numba's threads use).
The machine's speed changes within a run (other processes share its cores), so every ratio is
taken per round, between items measured in that round, and reported as the median of the
rounds' ratios and their range.

The items of a round (:data:`ITEMS`), each in physics steps per second, decompose floor ×
cores → N = 64 (:data:`RATIOS`; the chain's four factors multiply to the target's ratio in
every round):

- ``threads``: one MjData per thread stepped by every thread at once (a ``prange`` over
  ``cores`` MjData): do the cores give ``cores`` × the floor at all;
- ``serial64``: the bare step of 64 MjData on one thread, 50 steps each in turn (the env's
  pattern): the cost of 64 states in the caches instead of one;
- ``parallel``: the same in a ``prange``, one call per agent step: the bare step of the
  vector env's work on all cores;
- ``hydro64``: the hydrodynamic force of those 64 × 50 steps alone, one thread (calls/s);
- ``own64``: the bare step of a second 64-vehicle env's MjData, each vehicle with its own
  MjModel (as the env makes them), one thread;
- ``physics64``: the env's physics steps alone (``hydro.stepping.physics_steps``: the force
  and ``mj_step``, on the same MjData), one thread;
- ``kernel_serial``, ``kernel``, ``kernel_chunk1``: the vector env's compiled step
  (``envs.kernels.fleet_act_serial`` and ``fleet_act``, the latter with numba's default and
  with a chunk size of 1 vehicle), called directly on that second env: the env's own
  work per physics step beyond ``mj_step``, and the ``prange``'s scheduling;
- ``single``, ``N=1``, ``N=16``, ``N=64``: the environments through Gymnasium;
  ``N=64 clocked`` again, with the compiled call timed inside ``step``: the Python share of a
  vector step (:data:`PYTHON`).

Beside it, MarineGym's published figure (arXiv 2503.09203): 250 000 frames/s for its GPU-
parallel underwater-vehicle simulation on one NVIDIA RTX 3060 (a different simulator, vehicle
and hardware: a scale, not a comparison).

``--json PATH`` also writes the figures as data (:func:`figures`: every round's rates
[steps/s], their medians and ranges, the per-round ratios, the load, the set-up);
``docs/results/benchmarks/envs.json`` is the file README's Gymnasium section and the
Performance page are rendered from (``tools/benchmark_report.py``, ``python tools/pages.py``).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from collections.abc import Callable
from datetime import UTC, datetime
from pathlib import Path

import gymnasium as gym
import mujoco
import numba
import numpy as np
from numba import njit, prange

import odin_sim.envs  # noqa: F401  (registers the ids)
from odin_sim.common.atomic import write_text
from odin_sim.common.mujoco_c import mj_step
from odin_sim.common.mujoco_timers import timers_off
from odin_sim.envs import vector
from odin_sim.envs.kernels import Fleet, _vehicle, fleet_act, fleet_act_serial
from odin_sim.hydro.forces import hydro_generalized_force
from odin_sim.hydro.stepping import physics_steps

ENV_ID = "odin_sim/StationKeeping-v0"
SIZES = (1, 16, 64)
FLEET = 64
"""Vehicles of the decomposition's items (the target's N)."""
OPTIONS = {"duration_s": 3600.0, "max_error_m": 1e6}
MARINEGYM = "MarineGym (arXiv 2503.09203): 250 000 frames/s on one NVIDIA RTX 3060 GPU"
TARGET = 0.7
"""N = 64's physics steps/s over floor × cores that issue 21 asks for."""
ITEMS = {
    "floor": "bare `mj_step`, one MjData, one core",
    "threads": "bare `mj_step`, one MjData per thread, all threads",
    "serial64": "bare `mj_step`, 64 MjData in turn, one core",
    "parallel": "bare `mj_step`, 64 MjData in a `prange`",
    "hydro64": "hydrodynamic force alone, 64 × 50 per agent step, one core [calls/s]",
    "own64": "bare `mj_step` of the env's 64 vehicles (a MjModel each), one core",
    "physics64": "the env's physics steps alone (force + `mj_step`), 64 vehicles, one core",
    "kernel_serial": "the env's compiled step, 64 vehicles, one core",
    "kernel": "the env's compiled step, 64 vehicles, `prange`",
    "kernel_chunk1": "the env's compiled step, 64 vehicles, `prange`, chunks of 1",
    "single": "`gym.make` (one env)",
    **{f"N={n}": f"`make_vec`, N = {n}" for n in SIZES},
    "N=64 clocked": "`make_vec`, N = 64, its compiled call timed",
}
"""The items of a round, in their order, and their labels (rates in physics steps/s)."""
ENVIRONMENTS = ("single", *(f"N={n}" for n in SIZES), "N=64 clocked")
"""The items measured through Gymnasium (their agent steps/s: physics steps/s ÷ 50)."""
RATIOS = {
    "target": ("N=64 ÷ floor × cores", "N=64", ("floor", "cores")),
    "threads": ("(a) all threads ÷ floor × cores", "threads", ("floor", "cores")),
    "memory": ("(b) 64 MjData ÷ one MjData, one core", "serial64", ("floor",)),
    "scaling": ("64 MjData: `prange` ÷ one core × cores", "parallel", ("serial64", "cores")),
    "env_work": ("(c) env's compiled step ÷ bare `mj_step`, `prange`", "kernel", ("parallel",)),
    "python": ("(d) `make_vec` N = 64 ÷ its compiled step", "N=64", ("kernel",)),
    "env_work_serial": (
        "(c) env's compiled step ÷ bare `mj_step`, one core",
        "kernel_serial",
        ("serial64",),
    ),
    "models": (
        "(c) the env's 64 MjModel and MjData ÷ 64 MjData of one MjModel, bare, one core",
        "own64",
        ("serial64",),
    ),
    "physics": (
        "(c) env's physics steps alone ÷ their bare `mj_step`, one core",
        "physics64",
        ("own64",),
    ),
    "tick_stages": (
        "(c) env's compiled step ÷ its physics steps alone, one core",
        "kernel_serial",
        ("physics64",),
    ),
    "hydro_share": (
        "(c) hydrodynamic force's time ÷ compiled step's, one core",
        "kernel_serial",
        ("hydro64",),
    ),
    "chunk1": ("(d) chunks of 1 vehicle ÷ numba's default", "kernel_chunk1", ("kernel",)),
    "bare": ("N=64 ÷ bare `mj_step` of 64 MjData, `prange`", "N=64", ("parallel",)),
}
"""Per-round ratios: name → (label, numerator, denominators); ``cores`` is numba's threads.
``target`` = ``memory`` × ``scaling`` × ``env_work`` × ``python`` in every round."""
PYTHON = "python_ms_per_vector_step"
"""The JSON key of the Python time per N = 64 vector step [ms], and its share of the step."""


@njit(cache=True, _nrt=True)
def _bare_steps(model: int, data: int, n: int) -> None:
    for _ in range(n):
        mj_step(model, data)


@njit(cache=True, parallel=True, _nrt=True)
def _bare_parallel(model: int, datas: np.ndarray, n: int) -> None:
    for i in prange(datas.shape[0]):
        for _ in range(n):
            mj_step(model, datas[i])


@njit(cache=True, _nrt=True)
def _bare_serial(model: int, datas: np.ndarray, n: int) -> None:
    for i in range(datas.shape[0]):
        for _ in range(n):
            mj_step(model, datas[i])


@njit(cache=True, _nrt=True)
def _bare_own(addresses: np.ndarray, n: int) -> None:
    for i in range(addresses.shape[0]):
        for _ in range(n):
            mj_step(addresses[i, 0], addresses[i, 1])


@njit(cache=True, _nrt=True)
def _hydro_calls(
    qpos: np.ndarray, qvel: np.ndarray, coefficients: np.ndarray, calls: int, force: np.ndarray
) -> None:
    current = np.zeros(3)
    for k in range(calls):
        i = k % qpos.shape[0]
        hydro_generalized_force(qpos[i], qvel[i], current, current, coefficients, force)


@njit(cache=True, _nrt=True)
def _fleet_physics(
    fleet: Fleet, coefficients: np.ndarray, steps_per_tick: int, force: np.ndarray
) -> None:
    for i in range(fleet.rows.shape[0]):
        mj, schedule, _ = _vehicle(fleet, i, steps_per_tick, 0.0)
        physics_steps(
            mj, coefficients, schedule.current_velocity, schedule.current_acceleration, 0,
            steps_per_tick, force,
        )  # fmt: skip


def _like(model: mujoco.MjModel, data: mujoco.MjData) -> mujoco.MjData:
    """A MjData of ``model`` in ``data``'s state (pose, velocity, commands, thrusts, applied
    force): the bare steps start where the env's vehicles are."""
    like = mujoco.MjData(model)
    for name in ("qpos", "qvel", "ctrl", "act", "qfrc_applied"):
        getattr(like, name)[:] = getattr(data, name)
    return like


def _timed(call: Callable[[], object], repeat: int = 1) -> float:
    """Seconds of ``repeat`` calls of ``call``."""
    start = time.perf_counter()
    for _ in range(repeat):
        call()
    return time.perf_counter() - start


def _agent_seconds(env: object, actions: np.ndarray) -> float:
    """Seconds of ``env``'s steps over ``actions`` ((steps, 6) or, vector, (steps, N, 6))."""
    start = time.perf_counter()
    for action in actions:
        env.step(action)  # type: ignore[attr-defined]
    return time.perf_counter() - start


class _KernelClock:
    """``envs.vector``'s compiled calls, timed (the vector step calls them by module name)."""

    def __init__(self) -> None:
        self.seconds = 0.0
        self.kernels = (vector.fleet_act, vector.fleet_act_serial)

    def __enter__(self) -> _KernelClock:
        vector.fleet_act, vector.fleet_act_serial = (self._clocked(k) for k in self.kernels)
        return self

    def __exit__(self, *exc: object) -> None:
        vector.fleet_act, vector.fleet_act_serial = self.kernels

    def _clocked(self, kernel: Callable) -> Callable:
        def clocked(*arguments: object) -> None:
            start = time.perf_counter()
            kernel(*arguments)
            self.seconds += time.perf_counter() - start

        return clocked


def per_round_ratios(rounds: dict[str, list[float]], cores: int) -> dict[str, list[float]]:
    """Each of :data:`RATIOS` in each round, from that round's rates.

    Parameters
    ----------
    rounds : dict[str, list[float]]
        Per item of :data:`ITEMS`, its rate in each round [1/s].
    cores : int
        numba's threads.

    Returns
    -------
    dict[str, list[float]]
        Per ratio, its value in each round [-].
    """
    ratios = {}
    for name, (_, numerator, denominators) in RATIOS.items():
        values = []
        for k, value in enumerate(rounds[numerator]):
            below = 1.0
            for item in denominators:
                below *= cores if item == "cores" else rounds[item][k]
            values.append(value / below)
        ratios[name] = values
    return ratios


def _spread(values: list[float]) -> dict:
    return {"median": statistics.median(values), "min": min(values), "max": max(values)}


def figures(
    rounds: dict[str, list[float]],
    python_s: list[float],
    load: tuple[tuple[float, ...], tuple[float, ...]],
    cores: int,
    steps_per_agent: int,
    args: argparse.Namespace,
) -> dict:
    """The run's figures as data (what ``--json`` writes and :func:`report` prints).

    Parameters
    ----------
    rounds : dict[str, list[float]]
        Per item of :data:`ITEMS`, its rate in each round: physics steps per second
        (``hydro64``: force evaluations per second).
    python_s : list[float]
        Per round, the Python time per N = 64 vector step [s] (``N=64 clocked``'s step time
        less its compiled call's).
    load : tuple of two tuples of float
        ``os.getloadavg()`` (1, 5, 15 min) before and after the rounds.
    cores : int
        numba's threads.
    steps_per_agent : int
        Physics steps per agent step [-].
    args : argparse.Namespace
        The command line (``repeats``, ``steps``).

    Returns
    -------
    dict
        JSON-ready: the set-up, the load, per item its rounds, median, min and max [1/s], per
        ratio its rounds, median, min and max [-], and the Python time per vector step [ms].
    """
    ratios = per_round_ratios(rounds, cores)
    step_s = [steps_per_agent * FLEET / rate for rate in rounds["N=64 clocked"]]
    return {
        "benchmark": "benchmarks/envs.py",
        "date_utc": datetime.now(UTC).strftime("%Y-%m-%dT%H:%MZ"),
        "env_id": ENV_ID,
        "options": OPTIONS,
        "repeats": args.repeats,
        "agent_steps_per_round": args.steps,
        "physics_steps_per_agent_step": steps_per_agent,
        "numba_threads": cores,
        "load_before": list(load[0]),
        "load_after": list(load[1]),
        "labels": ITEMS,
        "physics_steps_per_s": {
            name: {**_spread(values), "rounds": values} for name, values in rounds.items()
        },
        "ratios": {
            name: {"label": RATIOS[name][0], **_spread(values), "rounds": values}
            for name, values in ratios.items()
        },
        PYTHON: {
            **_spread([1e3 * s for s in python_s]),
            "share_of_step": _spread([s / t for s, t in zip(python_s, step_s, strict=True)]),
        },
        "target": TARGET,
        "marinegym": MARINEGYM,
    }


def report(data: dict) -> str:
    """The printed report of :func:`figures`' data: the rates and the per-round ratios."""
    rates = data["physics_steps_per_s"]
    cores = data["numba_threads"]
    per_agent = data["physics_steps_per_agent_step"]
    floor = rates["floor"]["median"]
    lines = [
        f"load (1, 5, 15 min) before {tuple(data['load_before'])}, after "
        f"{tuple(data['load_after'])}; numba threads {cores}; {data['repeats']} rounds",
        f"bare mj_step, one core: {floor:,.0f} steps/s ({1e6 / floor:.2f} µs/step)",
        f"{'item':62} {'agent/s':>9} {'physics/s':>10} {'range over rounds':>21}",
    ]
    for name, label in data["labels"].items():
        item = rates[name]
        agent = f"{item['median'] / per_agent:9,.0f}" if name in ENVIRONMENTS else " " * 9
        lines.append(
            f"{label:62} {agent} {item['median']:10,.0f} {item['min']:10,.0f}-{item['max']:<10,.0f}"
        )
    lines.append("per-round ratios: median (range)")
    for item in data["ratios"].values():
        spread = f"{item['median']:.3f} ({item['min']:.3f}-{item['max']:.3f})"
        lines.append(f"  {item['label']:60} {spread}")
    python = data[PYTHON]
    share = python["share_of_step"]
    lines.append(
        f"Python per N=64 vector step: {python['median']:.3f} ms ({python['min']:.3f}-"
        f"{python['max']:.3f}), {share['median']:.3f} of the step"
    )
    met = data["ratios"]["target"]["median"] >= data["target"]
    lines.append(
        f"target: N=64 >= {data['target']:.2f} x floor x cores: {'met' if met else 'not met'}. "
        f"For scale: {data['marinegym']}"
    )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=11)
    parser.add_argument("--steps", type=int, default=20, help="agent steps per timed round")
    parser.add_argument(
        "--json", type=Path, default=None, help="also write the figures here (JSON)"
    )
    args = parser.parse_args()
    load_before = os.getloadavg()
    cores = numba.config.NUMBA_NUM_THREADS
    rng = np.random.default_rng(0)

    single = gym.make(ENV_ID, **OPTIONS)
    single.reset(seed=0)
    vectors = {}
    for n in SIZES:
        env = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", **OPTIONS)
        env.reset(seed=0)
        vectors[n] = env
    probe = gym.make_vec(ENV_ID, num_envs=FLEET, vectorization_mode="vector_entry_point", **OPTIONS)
    probe.reset(seed=FLEET)
    probe.step(rng.uniform(-0.3, 0.3, probe.action_space.shape).astype(np.float32))
    steps_per_agent = round(single.unwrapped.control_period_s / single.unwrapped.timestep_s)
    model = single.unwrapped.vehicle.simulator.model
    m = model._address
    datas_keep = [_like(model, vehicle.simulator.data) for vehicle in probe.vehicles]
    one_data = _like(model, probe.vehicles[0].simulator.data)
    datas = np.array([d._address for d in datas_keep], dtype=np.intp)
    thread_datas = datas[:cores].copy()
    coefficients = probe.vehicles[0].plant.hydro_coefficients
    qpos = np.array([v.mj.qpos for v in probe.vehicles])
    qvel = np.array([v.mj.qvel for v in probe.vehicles])
    force = np.zeros(6)
    ticks = args.steps
    fleet_steps = ticks * FLEET * steps_per_agent  # physics steps of an N = 64 item

    def kernel_rate(kernel: Callable, chunk: int = 0) -> float:
        arguments = probe._fleet_arguments()
        old = numba.set_parallel_chunksize(chunk)
        try:
            seconds = _timed(lambda: kernel(*arguments), ticks)
        finally:
            numba.set_parallel_chunksize(old)
        return fleet_steps / seconds

    clock_python: list[float] = []

    def clocked(actions: np.ndarray) -> float:
        with _KernelClock() as clock:
            seconds = _agent_seconds(vectors[FLEET], actions)
        clock_python.append((seconds - clock.seconds) / ticks)
        return fleet_steps / seconds

    def env_rate(name: str) -> float:
        n = 1 if name == "single" else FLEET if name == "N=64 clocked" else int(name[2:])
        shape = (ticks, 6) if name == "single" else (ticks, n, 6)
        actions = rng.uniform(-0.3, 0.3, shape).astype(np.float32)
        if name == "N=64 clocked":
            return clocked(actions)
        env = single if name == "single" else vectors[n]
        return ticks * n * steps_per_agent / _agent_seconds(env, actions)

    def rate(call: Callable[[], object], repeat: int = 1) -> float:
        return fleet_steps / _timed(call, repeat)

    d = one_data._address
    measure = {
        "floor": lambda: rate(lambda: _bare_steps(m, d, fleet_steps)),
        "threads": lambda: rate(lambda: _bare_parallel(m, thread_datas, fleet_steps // cores)),
        "serial64": lambda: rate(lambda: _bare_serial(m, datas, steps_per_agent), ticks),
        "parallel": lambda: rate(lambda: _bare_parallel(m, datas, steps_per_agent), ticks),
        "hydro64": lambda: rate(lambda: _hydro_calls(qpos, qvel, coefficients, fleet_steps, force)),
        "own64": lambda: rate(lambda: _bare_own(probe.fleet.mujoco, steps_per_agent), ticks),
        "physics64": lambda: rate(
            lambda: _fleet_physics(probe.fleet, coefficients, steps_per_agent, force), ticks
        ),
        "kernel_serial": lambda: kernel_rate(fleet_act_serial),
        "kernel": lambda: kernel_rate(fleet_act),
        "kernel_chunk1": lambda: kernel_rate(fleet_act, 1),
        **{name: (lambda name=name: env_rate(name)) for name in ENVIRONMENTS},
    }
    assert list(measure) == list(ITEMS)
    rounds: dict[str, list[float]] = {name: [] for name in ITEMS}
    with timers_off():
        for call in measure.values():  # compile / load, and warm up
            call()
        clock_python.clear()
        for _ in range(args.repeats):
            for name, call in measure.items():
                rounds[name].append(call())
    load_after = os.getloadavg()

    data = figures(rounds, clock_python, (load_before, load_after), cores, steps_per_agent, args)
    print(report(data))
    if args.json is not None:
        write_text(args.json, json.dumps(data, indent=2) + "\n")
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()

"""Throughput of the Gymnasium environments against MuJoCo's bare step on the same machine.

Run by hand (not a timed test), from the repository root::

    python benchmarks/envs.py [--repeats 5] [--steps 40]

For N = 1, 16 and 64 vehicles, ``gymnasium.make_vec("odin_sim/StationKeeping-v0", num_envs=N,
vectorization_mode="vector_entry_point")`` (and the single env ``gymnasium.make`` for N = 1)
takes ``--steps`` agent steps with random actions (a ∈ U[−0.3, 0.3]⁶, long episodes so that no
reset falls inside a timed round). Printed: agent steps/s and physics steps/s (50 per agent
step at the default 0.05 s period and 1 ms physics), medians of ``--repeats`` interleaved
rounds.

Baseline, measured in the same run and rounds: MuJoCo's bare ``mj_step`` on one MjData of the
same model, from a compiled loop (the floor: no forces, no controller, no Python), as steps/s
on one core; the target is N = 64 at ≥ 0.7 × floor × cores (the cores numba's threads use).
Also printed: the bare ``mj_step`` of N MjData in a numba ``prange`` (what the cores give the
bare step together), and the load (``os.getloadavg``) before and after.

Beside it, MarineGym's published figure (arXiv 2503.09203): 250 000 frames/s for its GPU-
parallel underwater-vehicle simulation on one NVIDIA RTX 3060 (a different simulator, vehicle
and hardware: a scale, not a comparison).

``--json PATH`` also writes the figures as data (:func:`figures`: the medians and ranges
[steps/s], the load, the set-up); ``docs/results/benchmarks/envs.json`` is the file README's
Gymnasium section and the Performance page are rendered from (``tools/benchmark_report.py``,
``python tools/pages.py``).
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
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

ENV_ID = "odin_sim/StationKeeping-v0"
SIZES = (1, 16, 64)
OPTIONS = {"duration_s": 3600.0, "max_error_m": 1e6}
MARINEGYM = "MarineGym (arXiv 2503.09203): 250 000 frames/s on one NVIDIA RTX 3060 GPU"
TARGET = 0.7
"""N = 64's physics steps/s over floor × cores that issue 21 asks for."""


@njit(cache=True)
def _bare_steps(model: int, data: int, n: int) -> None:
    for _ in range(n):
        mj_step(model, data)


@njit(cache=True, parallel=True)
def _bare_parallel(model: int, datas: np.ndarray, n: int) -> None:
    for i in prange(datas.shape[0]):
        for _ in range(n):
            mj_step(model, datas[i])


def _floor(model: mujoco.MjModel, data: mujoco.MjData, steps: int) -> float:
    """Bare mj_step per second, one core."""
    start = time.perf_counter()
    _bare_steps(model._address, data._address, steps)
    return steps / (time.perf_counter() - start)


def _parallel_floor(model: mujoco.MjModel, datas: np.ndarray, steps: int) -> float:
    """Bare mj_step per second over N MjData in a prange (all cores)."""
    start = time.perf_counter()
    _bare_parallel(model._address, datas, steps)
    return datas.shape[0] * steps / (time.perf_counter() - start)


def _agent_rate(env: object, actions: np.ndarray) -> float:
    """Agent steps per second of ``env`` over ``actions`` (vector: (steps, N, 6))."""
    start = time.perf_counter()
    for action in actions:
        env.step(action)  # type: ignore[attr-defined]
    elapsed = time.perf_counter() - start
    per_step = actions.shape[1] if actions.ndim == 3 else 1
    return actions.shape[0] * per_step / elapsed


def figures(
    rates: dict[str, list[float]],
    load: tuple[tuple[float, ...], tuple[float, ...]],
    cores: int,
    steps_per_agent: int,
    args: argparse.Namespace,
) -> dict:
    """The run's figures as data (what ``--json`` writes and :func:`report` prints).

    Parameters
    ----------
    rates : dict[str, list[float]]
        Per item, its rate in each round: ``floor`` and ``parallel`` in bare ``mj_step`` per
        second, ``single`` and ``N=n`` in agent steps per second.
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
        JSON-ready: the set-up, the load, and per item its median, min and max [1/s].
    """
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
        "steps_per_s": {
            name: {
                "median": statistics.median(values),
                "min": min(values),
                "max": max(values),
            }
            for name, values in rates.items()
        },
        "target": TARGET,
        "marinegym": MARINEGYM,
    }


def report(data: dict) -> str:
    """The printed report of :func:`figures`' data: steps/s and their ratio to the floor."""
    rates = data["steps_per_s"]
    median = {name: item["median"] for name, item in rates.items()}
    cores = data["numba_threads"]
    per_agent = data["physics_steps_per_agent_step"]
    target = median["floor"] * cores
    lines = [
        f"load (1, 5, 15 min) before {tuple(data['load_before'])}, after "
        f"{tuple(data['load_after'])}; numba threads {cores}",
        f"bare mj_step, one core: {median['floor']:,.0f} steps/s "
        f"({1e6 / median['floor']:.2f} µs/step); x {cores} cores = {target:,.0f} steps/s",
        f"bare mj_step, 64 MjData in prange: {median['parallel']:,.0f} steps/s "
        f"({median['parallel'] / target:.2f} x floor x cores)",
        f"{'':14} {'agent steps/s':>14} {'physics steps/s':>16} {'/ floor x cores':>16}",
    ]
    for name in ("single", *(f"N={n}" for n in SIZES)):
        agent = median[name]
        physics = agent * per_agent
        label = "gym.make" if name == "single" else f"make_vec {name}"
        lines.append(f"{label:14} {agent:14,.0f} {physics:16,.0f} {physics / target:16.2f}")
    lines.append(
        f"ranges over {data['repeats']} rounds: "
        + ", ".join(f"{k} {v['min']:,.0f}-{v['max']:,.0f}" for k, v in rates.items())
    )
    lines.append(
        f"target: N=64 >= {data['target']:.2f} x floor x cores. For scale: {data['marinegym']}"
    )
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--steps", type=int, default=40, help="agent steps per timed round")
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
    steps_per_agent = round(single.unwrapped.control_period_s / single.unwrapped.timestep_s)
    model = single.unwrapped.vehicle.simulator.model
    one_data = mujoco.MjData(model)
    datas_keep = [mujoco.MjData(model) for _ in range(64)]
    datas = np.array([d._address for d in datas_keep], dtype=np.intp)
    bare_steps = args.steps * steps_per_agent * 16

    rates: dict[str, list[float]] = {"floor": [], "parallel": [], "single": []}
    rates |= {f"N={n}": [] for n in SIZES}
    with timers_off():
        _floor(model, one_data, 100)
        _parallel_floor(model, datas, 10)
        for env in (single, *vectors.values()):  # compile / load, and warm up
            shape = (2, *env.action_space.shape)
            _agent_rate(env, rng.uniform(-0.3, 0.3, shape).astype(np.float32))
        for _ in range(args.repeats):
            rates["floor"].append(_floor(model, one_data, bare_steps))
            rates["parallel"].append(_parallel_floor(model, datas, bare_steps // 64))
            actions = rng.uniform(-0.3, 0.3, (args.steps, 6)).astype(np.float32)
            rates["single"].append(_agent_rate(single, actions))
            for n, env in vectors.items():
                actions = rng.uniform(-0.3, 0.3, (args.steps, n, 6)).astype(np.float32)
                rates[f"N={n}"].append(_agent_rate(env, actions))
    load_after = os.getloadavg()

    data = figures(rates, (load_before, load_after), cores, steps_per_agent, args)
    print(report(data))
    if args.json is not None:
        write_text(args.json, json.dumps(data, indent=2) + "\n")
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()

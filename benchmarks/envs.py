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
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import gymnasium as gym
import mujoco
import numba
import numpy as np
from numba import njit, prange

import odin_sim.envs  # noqa: F401  (registers the ids)
from odin_sim.common.mujoco_c import mj_step
from odin_sim.common.mujoco_timers import timers_off

ENV_ID = "odin_sim/StationKeeping-v0"
SIZES = (1, 16, 64)
OPTIONS = {"duration_s": 3600.0, "max_error_m": 1e6}
MARINEGYM = "MarineGym (arXiv 2503.09203): 250 000 frames/s on one NVIDIA RTX 3060 GPU"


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--steps", type=int, default=40, help="agent steps per timed round")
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
    data = mujoco.MjData(model)
    datas_keep = [mujoco.MjData(model) for _ in range(64)]
    datas = np.array([d._address for d in datas_keep], dtype=np.intp)
    bare_steps = args.steps * steps_per_agent * 16

    rates: dict[str, list[float]] = {"floor": [], "parallel": [], "single": []}
    rates |= {f"N={n}": [] for n in SIZES}
    with timers_off():
        _floor(model, data, 100)
        _parallel_floor(model, datas, 10)
        for env in (single, *vectors.values()):  # compile / load, and warm up
            shape = (2, *env.action_space.shape)
            _agent_rate(env, rng.uniform(-0.3, 0.3, shape).astype(np.float32))
        for _ in range(args.repeats):
            rates["floor"].append(_floor(model, data, bare_steps))
            rates["parallel"].append(_parallel_floor(model, datas, bare_steps // 64))
            actions = rng.uniform(-0.3, 0.3, (args.steps, 6)).astype(np.float32)
            rates["single"].append(_agent_rate(single, actions))
            for n, env in vectors.items():
                actions = rng.uniform(-0.3, 0.3, (args.steps, n, 6)).astype(np.float32)
                rates[f"N={n}"].append(_agent_rate(env, actions))
    load_after = os.getloadavg()

    median = {name: statistics.median(values) for name, values in rates.items()}
    target = median["floor"] * cores
    print(f"load (1, 5, 15 min) before {load_before}, after {load_after}; numba threads {cores}")
    print(
        f"bare mj_step, one core: {median['floor']:,.0f} steps/s "
        f"({1e6 / median['floor']:.2f} µs/step); x {cores} cores = {target:,.0f} steps/s"
    )
    print(
        f"bare mj_step, 64 MjData in prange: {median['parallel']:,.0f} steps/s "
        f"({median['parallel'] / target:.2f} x floor x cores)"
    )
    print(f"{'':14} {'agent steps/s':>14} {'physics steps/s':>16} {'/ floor x cores':>16}")
    for name in ("single", *(f"N={n}" for n in SIZES)):
        agent = median[name]
        physics = agent * steps_per_agent
        label = "gym.make" if name == "single" else f"make_vec {name}"
        print(f"{label:14} {agent:14,.0f} {physics:16,.0f} {physics / target:16.2f}")
    spread = {name: (min(v), max(v)) for name, v in rates.items()}
    print(f"ranges over {args.repeats} rounds: " + ", ".join(
        f"{k} {lo:,.0f}-{hi:,.0f}" for k, (lo, hi) in spread.items()
    ))  # fmt: skip
    print(f"target: N=64 >= 0.70 x floor x cores. For scale: {MARINEGYM}")


if __name__ == "__main__":
    main()

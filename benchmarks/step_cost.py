"""Cost of a physics step, and the integrator / time step choice by measurement.

Run by hand (not a test), from the repository root::

    PYTHONPATH=. python benchmarks/step_cost.py [--repeats 7]

Part 1, in one process, median over ``--repeats`` rounds (interleaved, one of each per round)
of µs per physics step at the default 1 ms, Euler, and its ratio to the bare step:

- bare ``mujoco.mj_step(m, d, nstep=N)`` on the ODIN model (added mass in the armature,
  eight lagged thrusters), no callback: the floor;
- the compiled hydro step, ``Simulator(compiled=True).step(N)``;
- the reference Python-callback step, ``Simulator(compiled=False).step(N)``.

Part 2, for the choice of the default: each (integrator, dt) runs the 20 s six-DOF comparison
of ``tests/hydro/test_vehicle_reference.py`` (scripted thrusts, constant and sine current) and
reports the final and maximum position [mm] and attitude [deg] errors against the independent
integration of Fossen's equations (``tests/support/fossen_reference.py``, imported from there: the
test and this script share one reference model), and the wall time per simulated second [ms].
Euler runs on the compiled path, RK4 and implicitfast on the reference (callback) path, the
only one that supports them.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:  # run as a script: make the repository importable
    sys.path.insert(0, str(REPO))

import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from odin_sim.hydro.currents import ConstantCurrent, SineNoiseCurrent  # noqa: E402
from odin_sim.hydro.model import build_model  # noqa: E402
from odin_sim.hydro.simulator import Simulator  # noqa: E402
from tests.support import fossen_reference as fr  # noqa: E402

DURATION_S = 20.0
THRUSTS = np.array([4.0, -3.0, 2.0, 5.0, 1.0, -2.0, 3.0, 0.5])  # [N], any moderate command


def _median_us_per_step(
    items: dict[str, tuple[Callable[[], None], Callable[[int], None], int]], repeats: int
) -> dict[str, float]:
    """Median µs per step of each item; ``items`` maps name → (reset, run n steps, n).

    The reset (not timed) starts every round from the same state, so that a long benchmark
    never drives the vehicle into a regime it would not reach in use.
    """
    samples: dict[str, list[float]] = {name: [] for name in items}
    for reset, run, n in items.values():  # warm-up (numba, caches)
        reset()
        run(min(n, 1000))
    for _ in range(repeats):
        for name, (reset, run, n) in items.items():
            reset()
            start = time.perf_counter()
            run(n)
            samples[name].append((time.perf_counter() - start) / n * 1e6)
    return {name: statistics.median(values) for name, values in samples.items()}


def step_costs(repeats: int) -> None:
    vehicle = build_model()
    model = vehicle.model
    data = mujoco.MjData(model)

    def reset_bare() -> None:
        mujoco.mj_resetData(model, data)
        data.ctrl[:] = THRUSTS

    def bare(n: int) -> None:
        mujoco.mj_step(model, data, nstep=n)

    def resetter(sim: Simulator) -> Callable[[], None]:
        def reset() -> None:
            sim.reset()
            sim.set_thrusts(THRUSTS)

        return reset

    compiled = Simulator(compiled=True)
    reference = Simulator(compiled=False)
    items = {
        "bare mj_step (nstep=N, no callback)": (reset_bare, bare, 20_000),
        "compiled hydro step (Simulator, compiled=True)": (
            resetter(compiled),
            compiled.step,
            20_000,
        ),
        "reference step (Python mjcb_passive)": (resetter(reference), reference.step, 5_000),
    }
    costs = _median_us_per_step(items, repeats)
    floor = costs["bare mj_step (nstep=N, no callback)"]
    print(
        f"Step cost at dt = {vehicle.timestep * 1e3:g} ms, Euler, median of {repeats} repeats "
        "(20 000 steps; 5 000 for the callback)"
    )
    print(f"{'':48s} {'µs/step':>9s} {'× bare':>8s}")
    for name, cost in costs.items():
        print(f"{name:48s} {cost:9.2f} {cost / floor:8.2f}")
    print()


def _hydro_current(current: fr.ReferenceCurrent) -> ConstantCurrent | SineNoiseCurrent:
    if not any(current.amplitude):
        return ConstantCurrent(current.mean)
    return SineNoiseCurrent(
        amplitude_mps=current.amplitude,
        frequency_hz=current.frequency_hz,
        mean_mps=current.mean,
        phase_rad=current.phase_rad,
    )


def integrator_table(repeats: int) -> None:
    n_periods = round(DURATION_S / fr.CONTROL_PERIOD_S)
    params = fr.ReferenceParams.from_vehicle(build_model())
    x0 = fr.initial_state(fr.INITIAL_ETA, fr.INITIAL_NU)
    currents = {"constant": fr.CONSTANT_CURRENT, "sine": fr.SINE_CURRENT}
    references = {}
    for name, current in currents.items():
        start = time.perf_counter()
        references[name] = fr.simulate(
            params, fr.scripted_thrusts, current, x0, fr.CONTROL_PERIOD_S, n_periods
        )
        print(f"reference ({name} current): {time.perf_counter() - start:.1f} s wall")
    cases = [
        ("euler", 0.002, True),
        ("euler", 0.001, True),
        ("euler", 0.0005, True),
        ("rk4", 0.002, False),
        ("rk4", 0.001, False),
        ("implicitfast", 0.002, False),
        ("implicitfast", 0.001, False),
    ]
    print(
        f"\nError against the independent integration after {DURATION_S:g} s (max over the run "
        "in brackets), cost per simulated second"
    )
    header = (
        f"{'integrator':13s} {'path':9s} {'dt [ms]':>7s} | "
        f"{'constant: pos [mm]':>22s} {'att [deg]':>18s} | "
        f"{'sine: pos [mm]':>22s} {'att [deg]':>18s} | {'cost [ms/sim s]':>15s}"
    )
    print(header)
    print("-" * len(header))
    for integrator, dt, compiled in cases:
        cells = []
        wall = []
        for name, current in currents.items():
            sim = Simulator(
                current=_hydro_current(current),
                timestep=dt,
                integrator=integrator,
                compiled=compiled,
            )
            for _ in range(repeats):  # deterministic: the errors are the same every time
                sim.reset(fr.INITIAL_ETA, fr.INITIAL_NU)
                start = time.perf_counter()
                qpos = fr.drive(sim, fr.scripted_thrusts, n_periods)
                wall.append(time.perf_counter() - start)
            position, attitude = fr.trajectory_errors(qpos, references[name])
            cells.append(
                f"{position[-1] * 1e3:9.2e} ({position.max() * 1e3:9.2e}) "
                f"{attitude[-1]:8.2e} ({attitude.max():8.2e})"
            )
        cost_ms = statistics.median(wall) / DURATION_S * 1e3
        path = "compiled" if compiled else "callback"
        print(
            f"{integrator:13s} {path:9s} {dt * 1e3:7.1f} | {cells[0]} | {cells[1]} | "
            f"{cost_ms:15.2f}"
        )
    print(
        f"\ncost: median wall time of the 20 s run (commands set every 20 ms, {repeats} runs per "
        "current) / 20 s"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7, help="rounds per step-cost figure")
    parser.add_argument(
        "--table-repeats", type=int, default=3, help="timed runs per table cell and current"
    )
    args = parser.parse_args()
    print(f"mujoco {mujoco.__version__}, numpy {np.__version__}, python {sys.version.split()[0]}\n")
    step_costs(args.repeats)
    integrator_table(args.table_repeats)


if __name__ == "__main__":
    main()

"""Scenarios built in code for the loop's tests: real :class:`Scenario` objects, not fakes.

``make_scenario(**fields)`` is a frozen ``runs.config.scenario.Scenario`` with the defaults
below (station keeping at the origin, 1 ms physics step, 1 kHz control, no current, ideal
sensing, no faults) and any field replaced. The kinds (``path_kind``, ``region_shape``,
``current_kind``) follow the objects given unless they are given too. It is a function, not
only a fixture (``tests/conftest.py``'s ``scenario_factory``), because some modules build
their cases at import time and a subprocess builds them again.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from odin_sim.control.lawnmower import LawnmowerPath
from odin_sim.control.reference import HelixPath, PaperPath, PointPath
from odin_sim.control.regions import BoxRegion, EllipsoidRegion, SphereRegion
from odin_sim.hydro.currents import (
    ConstantCurrent,
    NoCurrent,
    PerAxisCurrent,
    SineNoiseCurrent,
    TidalCurrent,
    WindowedCurrent,
)
from odin_sim.hydro.model import ThrusterParams
from odin_sim.hydro.params import HydroParams
from odin_sim.runs.config.scenario import Scenario
from odin_sim.runs.metrics.run_metrics import MetricSettings

__all__ = ["make_scenario"]

_PATH_KINDS = {
    PaperPath: "paper",
    PointPath: "point",
    HelixPath: "helix",
    LawnmowerPath: "lawnmower",
}
_REGION_SHAPES = {SphereRegion: "sphere", BoxRegion: "box", EllipsoidRegion: "ellipsoid"}
_CURRENT_KINDS = {
    NoCurrent: "none",
    ConstantCurrent: "constant",
    SineNoiseCurrent: "sine_noise",
    PerAxisCurrent: "per_axis",
    TidalCurrent: "tidal",
}


def _kind(value: object, kinds: dict[type, str], default: str) -> str:
    return next((k for t, k in kinds.items() if isinstance(value, t)), default)


def make_scenario(**fields: object) -> Scenario:
    """A validated-shape Scenario built in code: the defaults with ``fields`` replaced.

    ``initial_eta`` may be any 6-sequence [m, rad]; it is stored as a read-only array, as
    ``load_scenario`` stores it. Unknown field names are a TypeError (the dataclass's).
    """
    values: dict[str, object] = {
        "name": "test",
        "source": Path("<built in a test>"),
        "description": "",
        "duration_s": 2.0,
        "seed": 0,
        "timestep_s": 0.001,
        "control_rate_hz": 1000.0,
        "record_rate_hz": 50.0,
        "velocity_feedback": "ground",
        "model_error": 0.0,
        "hydro": HydroParams(),
        "thrusters": ThrusterParams(),
        "path": PointPath((0.0, 0.0, 0.0)),
        "initial_eta": (0.0,) * 6,
        "region": SphereRegion(0.2),
        "current": NoCurrent(),
        "perturbation_window_s": (math.nan, math.nan),
        "metrics": MetricSettings(),
        "controller_gains": {},
    }
    values.update(fields)
    values.setdefault("path_kind", _kind(values["path"], _PATH_KINDS, "point"))
    values.setdefault("region_shape", _kind(values["region"], _REGION_SHAPES, "sphere"))
    current = values["current"]
    while isinstance(current, WindowedCurrent):  # a window is a sub-table of its current's
        current = current.inner
    values.setdefault("current_kind", _kind(current, _CURRENT_KINDS, "none"))
    eta = np.array(values["initial_eta"], dtype=float)
    eta.setflags(write=False)
    values["initial_eta"] = eta
    return Scenario(**values)  # type: ignore[arg-type]

"""Bad input raises a ValueError whose message starts with (or names) the offending field."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
import trimesh

from odin_sim.assets import HULL_MESH, MESH_DIR, ODIN_XML
from odin_sim.hydro.currents import (
    ConstantCurrent,
    PerAxisCurrent,
    SineNoiseCurrent,
    WindowedCurrent,
)
from odin_sim.hydro.model import ThrusterParams, build_model
from odin_sim.hydro.params import HydroParams
from odin_sim.hydro.simulator import Simulator

NAN = float("nan")


@pytest.fixture(scope="module")
def sim() -> Simulator:
    return Simulator()


def _model_copy(tmp_path: Path, old: str, new: str) -> Path:
    """A copy of odin.xml (with its meshes) with one attribute text replaced."""
    text = ODIN_XML.read_text()
    assert text.count(old) == 1
    shutil.copytree(MESH_DIR, tmp_path / "meshes")
    path = tmp_path / "odin.xml"
    path.write_text(text.replace(old, new))
    return path


def test_negative_dry_mass(tmp_path: Path) -> None:
    """MuJoCo's compiler would make it zero silently; build_model names the mass."""
    xml = _model_copy(tmp_path, 'mass="125"', 'mass="-125"')
    with pytest.raises(ValueError, match=r"body 'odin' mass: expected a positive dry mass"):
        build_model(xml_path=xml)


def test_negative_hull_volume(tmp_path: Path) -> None:
    """An inside-out (but watertight) hull has a negative volume."""
    mesh = trimesh.load(HULL_MESH, force="mesh")
    mesh.invert()
    path = tmp_path / "inverted_hull.stl"
    mesh.export(path)
    with pytest.raises(ValueError, match=r"hull mesh volume: expected a positive"):
        build_model(hull_mesh=path)


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("added_mass_linear", -1.0, "added_mass_linear: expected a finite number >= 0"),
        ("water_density", -1025.0, "water_density: expected a finite number > 0"),
        ("water_density", NAN, "water_density: expected a finite number"),
        ("net_buoyancy", NAN, "net_buoyancy: expected a finite number"),
        ("damping_linear", (5.0, 5.0, NAN, 1.0, 1.0, 1.0), "damping_linear: expected 6 finite n"),
        ("damping_quadratic", (1.0, 2.0), "damping_quadratic: expected 6 finite numbers"),
        ("quadratic_drag", "spherical", 'quadratic_drag: expected one of "isotropic" | "per_axis"'),
        ("added_inertia_rotational", (1.0, -1.0, 1.0), "added_inertia_rotational: expected 3"),
    ],
)
def test_bad_hydro_parameter(field: str, value: object, message: str) -> None:
    with pytest.raises(ValueError, match=f"^{message}"):
        HydroParams(**{field: value})


def test_unknown_hydro_parameter() -> None:
    with pytest.raises(ValueError, match=r"unknown hydro parameter.*added_mas$"):
        HydroParams().replace(added_mas=3.0)


def test_net_buoyancy_beyond_the_ballast() -> None:
    with pytest.raises(ValueError, match=r"^net_buoyancy: expected .* <= .* negative trim ballast"):
        build_model(HydroParams(net_buoyancy=100.0))


@pytest.mark.parametrize(
    ("field", "value"), [("max_thrust", -50.0), ("time_constant", NAN), ("max_thrust", 0.0)]
)
def test_bad_thruster_parameter(field: str, value: float) -> None:
    with pytest.raises(ValueError, match=f"^{field}: expected a finite number > 0"):
        ThrusterParams(**{field: value})


@pytest.mark.parametrize("value", [NAN, -0.001, 0.0])
def test_bad_timestep(value: float) -> None:
    with pytest.raises(ValueError, match=r"^timestep: expected a finite number > 0"):
        build_model(timestep=value)


@pytest.mark.parametrize("thrusts", [np.zeros(7), np.zeros(9), np.zeros((2, 8)), 3.0])
def test_wrong_length_thrust_vector(sim: Simulator, thrusts: object) -> None:
    with pytest.raises(ValueError, match=r"^thrusts: expected 8 finite numbers"):
        sim.set_thrusts(thrusts)  # type: ignore[arg-type]


def test_nan_thrust(sim: Simulator) -> None:
    with pytest.raises(ValueError, match=r"^thrusts: expected 8 finite numbers"):
        sim.set_thrusts(np.array([0, 0, NAN, 0, 0, 0, 0, 0]))


def test_bad_wrench(sim: Simulator) -> None:
    with pytest.raises(ValueError, match=r"^wrench: expected 6 finite numbers"):
        sim.set_wrench(np.zeros(8))
    with pytest.raises(ValueError, match=r"^wrench: expected 6 finite numbers"):
        sim.set_wrench(np.array([1.0, NAN, 0, 0, 0, 0]))


def test_bad_initial_state(sim: Simulator) -> None:
    with pytest.raises(ValueError, match=r"^initial_eta: expected 6 finite numbers"):
        sim.reset(np.array([0, 0, NAN, 0, 0, 0]))
    with pytest.raises(ValueError, match=r"^nu: expected 6 finite numbers"):
        sim.reset(None, np.zeros(3))


def test_bad_step_count_and_duration(sim: Simulator) -> None:
    with pytest.raises(ValueError, match=r"^n_steps: expected an integer >= 0"):
        sim.step(-1)
    with pytest.raises(ValueError, match=r"^n_steps: expected an integer >= 0"):
        sim.step(2.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"^duration: expected a finite number >= 0"):
        sim.advance(NAN)


def test_unknown_integrator() -> None:
    with pytest.raises(ValueError, match=r'^integrator: expected one of "euler" \| "rk4"'):
        Simulator(integrator="rk45")
    with pytest.raises(ValueError, match=r"^integrator: the compiled path"):
        Simulator(integrator="rk4", compiled=True)


@pytest.mark.parametrize("current", ["tidal", {"kind": "sine"}, 0.05])
def test_unknown_current_kind(current: object) -> None:
    with pytest.raises(ValueError, match=r"^current: expected a current"):
        Simulator(current=current)  # type: ignore[arg-type]


def test_unknown_current_kind_inside_a_composite() -> None:
    with pytest.raises(ValueError, match=r"^y: expected a current"):
        PerAxisCurrent(y="sine")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"^inner: expected a current"):
        WindowedCurrent("constant", start_s=1.0, end_s=2.0)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: ConstantCurrent((0.1, NAN, 0.0)), "^velocity_mps: expected 3 finite numbers"),
        (lambda: ConstantCurrent((0.1, 0.2)), r"^velocity_mps: expected 3 finite numbers"),
        (lambda: SineNoiseCurrent((0.1, 0, 0), NAN), "^frequency_hz: expected a finite number"),
        (
            lambda: SineNoiseCurrent((0.1, 0, 0), 0.1, noise_std_mps=(-0.1, 0, 0)),
            "^noise_std_mps: expected 3 finite numbers >= 0",
        ),
        (lambda: SineNoiseCurrent((0.1, 0, 0), 0.1, seed=-1), "^seed: expected an integer >= 0"),
        (
            lambda: WindowedCurrent(ConstantCurrent((0.1, 0, 0)), start_s=2.0, end_s=1.0),
            "^end_s: expected a finite number > 2",
        ),
    ],
)
def test_bad_current_field(make, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        make()

"""Rerun recordings (.rrd) of closed-loop runs: one run, or several controllers overlaid.

A recording holds the 3-D scene (hull and thruster pods under the moving vehicle transform,
desired and actual paths, the moving objective region, thrust arrows), the time series of
the paper's figures (position error and its norm, body force and moment, thruster forces,
current, sliding variable), the run's metadata as recording properties and a text document,
and a blueprint laid out like the paper's Figs. 4-6.

Everything is logged in columns (``send_columns``) at ``RecordingInfo.recording_rate_hz``,
taken from the full-rate :class:`~runs.signals.RunSignals` by index stride, in chunks of
``runs.outputs.record_spool.READ_ROWS`` rows (60 s at 50 Hz): a recording is written from a
``runs.outputs.record_spool.RecordSource`` — a run's spool file (what ``odin-sim`` writes, the rows
kept as the run went) or whole signals in memory — one chunk at a time into the file sink, so
that writing it takes memory independent of the run's duration and its size grows with
record_rate_hz × duration only. The static 3-D paths (``desired_path``, ``trajectory``) are
drawn from the source's overview (every recorded row for runs up to
``OVERVIEW_ROWS`` recorded rows, else evenly thinned to that many). Files are written
atomically: a failed write leaves neither the ``.rrd`` nor its temporary file, and a file
exists only once it is complete.

Entity paths, for a single run (``write_run_recording``)::

    world/vehicle                 Transform3D over sim_time (pose eta)
    world/vehicle/hull            Mesh3D, static
    world/vehicle/pods            Mesh3D of the eight pods, static
    world/vehicle/thrust          Arrows3D: static origins, vectors over sim_time
    world/desired_path            LineStrips3D, static
    world/trajectory              LineStrips3D, static
    world/region                  Ellipsoids3D over sim_time (region controller only)
    plots/<signal>                Scalars over sim_time, one entity per signal group
    info                          TextDocument, static

and for a comparison (``write_comparison_recording``) the same with ``world/<controller>/...``
in place of ``world/...`` and ``plots/<signal>/<controller>`` in place of ``plots/<signal>``.
``<signal>`` is one of :data:`PLOT_SIGNALS`.
"""

from __future__ import annotations

import math
import re
import uuid
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from odin_sim.assets import HULL_MESH, POD_MESH
from odin_sim.common import validation as check
from odin_sim.common.atomic import atomic_path
from odin_sim.common.frames import quat_xyzw_from_euler
from odin_sim.runs.outputs.record_spool import InMemoryRecord, RecordRows, RecordSource
from odin_sim.runs.outputs.recording_meshes import MeshArrays, mesh_arrays
from odin_sim.runs.signals import RunSignals, downsample_indices

APPLICATION_ID: str = "odin-sim"
"""Rerun application id of every recording of this project."""

TIMELINE: str = "sim_time"
"""Name of the timeline (a duration, in seconds of simulated time)."""

N_THRUSTERS: int = 8

PLOT_SIGNALS: tuple[str, ...] = (
    "position_error",
    "error_norm",
    "force",
    "moment",
    "thrust",
    "current",
    "sliding",
    "estimation_error",
)
"""Signal groups logged under ``plots/``, one Scalars entity (per controller) each."""

_SERIES_NAMES: dict[str, list[str]] = {
    "position_error": ["e_x", "e_y", "e_z"],
    "error_norm": ["|e|"],
    "force": ["X", "Y", "Z"],
    "moment": ["K", "M", "N"],
    "thrust": [f"T{i + 1}" for i in range(N_THRUSTERS)],
    "current": ["V_cx", "V_cy", "V_cz"],
    "sliding": [f"s_{i + 1}" for i in range(6)],
    "estimation_error": ["p̂_x − p_x", "p̂_y − p_y", "p̂_z − p_z"],
}

_HULL_RGBA = (242, 191, 26, 255)  # assets/odin.xml material hull_yellow (0.95 0.75 0.1)
_POD_RGBA = (77, 77, 89, 255)  # assets/odin.xml material pod_grey (0.3 0.3 0.35)
_AXIS_RGB = [(230, 60, 60), (60, 180, 75), (60, 100, 230)]
_EIGHT_RGB = [  # thrusters T1..T8 (Tableau 10)
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
]
_PALETTE_RGB = _EIGHT_RGB[:6]  # one colour per controller in comparisons
_CONTROLLER_KEY = re.compile(r"^[A-Za-z0-9_\-]+$")


@dataclass(frozen=True)
class RecordingInfo:
    """What a recording states about its run, and how it draws it.

    Attributes
    ----------
    scenario : str
        The scenario's name.
    controller : str
        The controller's name.
    gains : Mapping[str, float | Sequence[float]]
        The controller's gains, name → value (a scalar or a sequence), each in its own unit.
    seed : int
        The run's random seed.
    version : str
        The odin-sim version that produced the run.
    thruster_positions_body : numpy.ndarray
        (8, 3) thruster positions in B [m].
    thruster_directions_body : numpy.ndarray
        (8, 3) thrust directions in B, unit vectors [-].
    region_shape : str
        The objective region's shape ("sphere", ...), or "none" for point controllers.
    region_size_m : float
        The region's size (a sphere's radius) [m], NaN when there is none.
    recording_rate_hz : float
        The rate the full-rate signals are downsampled to [Hz].
    arrow_scale : float
        The length of a thrust arrow per newton [m/N].
    """

    scenario: str
    controller: str
    gains: Mapping[str, float | Sequence[float]]
    seed: int
    version: str
    thruster_positions_body: np.ndarray
    thruster_directions_body: np.ndarray
    region_shape: str = "none"
    region_size_m: float = math.nan
    recording_rate_hz: float = 50.0
    arrow_scale: float = 0.01


def _rotation_z_to(direction: np.ndarray) -> np.ndarray:
    """(3, 3) minimal rotation taking +z onto the unit vector ``direction`` (as MJCF zaxis)."""
    d = direction / np.linalg.norm(direction)
    z = np.array([0.0, 0.0, 1.0])
    c = float(z @ d)
    if c < -1.0 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])  # half turn about x
    v = np.cross(z, d)
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.eye(3) + vx + vx @ vx / (1.0 + c)


_ROW_WIDTHS = {
    "eta": 6,
    "position_desired": 3,
    "position_error": 3,
    "wrench_realized": 6,
    "thrust": N_THRUSTERS,
    "current": 3,
    "sliding": 6,
}
"""Columns of the arrays a recording logs."""
_SIGNAL_WIDTHS = {**_ROW_WIDTHS, "nu": 6, "wrench_command": 6, "thrust_command": N_THRUSTERS}
"""Columns of the RunSignals arrays checked before recording whole signals."""


def _check_shapes(
    rows: RunSignals | RecordRows, widths: dict[str, int], label: str, after_s: float
) -> None:
    """Raise ValueError naming the field when an array has the wrong shape, or the times do
    not increase strictly (from ``after_s``, the previous chunk's last time)."""
    n = rows.n_samples
    if rows.time_s.ndim != 1 or n < 1:
        raise ValueError(f"{label}: time_s must be a non-empty (N,) array, got {rows.time_s.shape}")
    for name, width in widths.items():
        shape = np.shape(getattr(rows, name))
        if shape != (n, width):
            raise ValueError(
                f"{label}: RunSignals.{name} must have shape ({n}, {width}) to match time_s,"
                f" got {shape}"
            )
    if not (rows.time_s[0] > after_s and np.all(np.diff(rows.time_s) > 0)):
        raise ValueError(f"{label}: RunSignals.time_s must be strictly increasing")


def _check_signals(signals: RunSignals, label: str) -> None:
    """Raise ValueError naming the field when a RunSignals array has the wrong shape."""
    _check_shapes(signals, _SIGNAL_WIDTHS, label, -math.inf)


def _check_rows(rows: RecordRows, label: str, after_s: float) -> None:
    """Raise ValueError naming the field when a chunk of recorded rows is malformed."""
    _check_shapes(rows, _ROW_WIDTHS, label, after_s)


def _check_info(info: RecordingInfo, label: str) -> None:
    for name in ("thruster_positions_body", "thruster_directions_body"):
        shape = np.shape(getattr(info, name))
        if shape != (N_THRUSTERS, 3):
            raise ValueError(
                f"{label}: RecordingInfo.{name} must have shape ({N_THRUSTERS}, 3), got {shape}"
            )
    if not np.all(np.linalg.norm(info.thruster_directions_body, axis=1) > 0):
        raise ValueError(f"{label}: RecordingInfo.thruster_directions_body has a zero row")
    check.positive("recording_rate_hz", info.recording_rate_hz, owner=f"{label}: RecordingInfo")


def _load_mesh(path: Path) -> MeshArrays:
    """trimesh's reading of the STL ``path``, kept in the cache
    (``runs.outputs.recording_meshes``)."""
    return mesh_arrays(Path(path))


def _pods_mesh(positions: np.ndarray, directions: np.ndarray) -> rr.Mesh3D:
    """One Mesh3D holding the pod mesh placed at each thruster, its z axis along the thrust."""
    pod = _load_mesh(POD_MESH)
    vertices, normals, faces = [], [], []
    for i, (p, d) in enumerate(zip(positions, directions, strict=True)):
        R = _rotation_z_to(np.asarray(d, dtype=np.float64))
        vertices.append(pod.vertices @ R.T + p)
        normals.append(pod.vertex_normals @ R.T)
        faces.append(pod.faces + i * len(pod.vertices))
    return rr.Mesh3D(
        vertex_positions=np.concatenate(vertices),
        vertex_normals=np.concatenate(normals),
        triangle_indices=np.concatenate(faces),
        albedo_factor=_POD_RGBA,
    )


def _log_world_static(
    rec: rr.RecordingStream,
    prefix: str,
    overview: RecordRows,
    info: RecordingInfo,
    hull: rr.Mesh3D,
    color: tuple[int, int, int] | None,
) -> None:
    """The static part of one run's 3-D scene under ``prefix`` (``world`` or
    ``world/<controller>``): meshes, arrow origins, the paths (from the overview), region style."""
    rec.log(f"{prefix}/vehicle/hull", hull, static=True, strict=True)
    positions = np.asarray(info.thruster_positions_body, dtype=np.float64)
    rec.log(
        f"{prefix}/vehicle/pods", _pods_mesh(positions, _directions(info)), static=True,
        strict=True,
    )  # fmt: skip
    rec.log(
        f"{prefix}/vehicle/thrust",
        rr.Arrows3D.from_fields(
            origins=positions,
            colors=_EIGHT_RGB,
            labels=[f"T{i + 1}" for i in range(N_THRUSTERS)],
            show_labels=False,
        ),
        static=True,
        strict=True,
    )
    rec.log(
        f"{prefix}/desired_path",
        rr.LineStrips3D([overview.position_desired], colors=[(200, 200, 200)], radii=0.005),
        static=True,
        strict=True,
    )
    rec.log(
        f"{prefix}/trajectory",
        rr.LineStrips3D([overview.eta[:, :3]], colors=[color or (242, 191, 26)], radii=0.008),
        static=True,
        strict=True,
    )
    if math.isfinite(float(overview.region_radius_m)):
        rec.log(
            f"{prefix}/region",
            rr.Ellipsoids3D.from_fields(
                colors=[(*(color or (60, 160, 230)), 90)],
                fill_mode=rr.components.FillMode.MajorWireframe,
            ),
            static=True,
            strict=True,
        )


def _directions(info: RecordingInfo) -> np.ndarray:
    directions = np.asarray(info.thruster_directions_body, dtype=np.float64)
    return directions / np.linalg.norm(directions, axis=1, keepdims=True)


def _log_world(
    rec: rr.RecordingStream,
    prefix: str,
    rows: RecordRows,
    info: RecordingInfo,
    time: rr.TimeColumn,
) -> None:
    """One chunk of the run's moving 3-D scene: pose, thrust arrows, region centre."""
    eta = rows.eta
    rec.send_columns(
        f"{prefix}/vehicle",
        indexes=[time],
        columns=rr.Transform3D.columns(
            translation=eta[:, :3], quaternion=quat_xyzw_from_euler(eta[:, 3:])
        ),
        strict=True,
    )
    n = rows.n_samples
    vectors = rows.thrust[:, :, None] * _directions(info)[None, :, :] * info.arrow_scale
    rec.send_columns(
        f"{prefix}/vehicle/thrust",
        indexes=[time],
        columns=rr.Arrows3D.columns(vectors=vectors.reshape(-1, 3)).partition(
            np.full(n, N_THRUSTERS)
        ),
        strict=True,
    )
    radius = float(rows.region_radius_m)
    if math.isfinite(radius):
        rec.send_columns(
            f"{prefix}/region",
            indexes=[time],
            columns=rr.Ellipsoids3D.columns(
                centers=rows.position_desired, half_sizes=np.full((n, 3), radius)
            ),
            strict=True,
        )


_SERIES_WIDTHS = {"error_norm": 1, "thrust": N_THRUSTERS, "sliding": 6}


def _plot_values(rows: RecordRows) -> dict[str, np.ndarray]:
    e = rows.position_error
    w = rows.wrench_realized
    return {
        "position_error": e,
        "error_norm": np.linalg.norm(e, axis=1)[:, None],
        "force": w[:, :3],
        "moment": w[:, 3:],
        "thrust": rows.thrust,
        "current": rows.current,
        "sliding": rows.sliding,
        # what the controller was given minus the truth (zero with ideal sensing)
        "estimation_error": (
            np.zeros((rows.n_samples, 3))
            if rows.eta_measured is None
            else rows.eta_measured[:, :3] - rows.eta[:, :3]
        ),
    }


def _plot_path(signal: str, controller: str | None) -> str:
    return f"plots/{signal}" if controller is None else f"plots/{signal}/{controller}"


def _log_plot_styles(
    rec: rr.RecordingStream, controller: str | None, color: tuple[int, int, int] | None
) -> None:
    """The static series names and colours of one run's plots."""
    for signal in PLOT_SIGNALS:
        names = _SERIES_NAMES[signal]
        width = len(names)
        if controller is not None:
            names = [f"{controller} {n}" for n in names]
        if width == 1 and color is not None:
            colors = [color]
        elif width == 3:
            colors = _AXIS_RGB
        elif width == N_THRUSTERS:
            colors = _EIGHT_RGB
        else:
            colors = _PALETTE_RGB[:width]
        rec.log(
            _plot_path(signal, controller), rr.SeriesLines(names=names, colors=colors),
            static=True, strict=True,
        )  # fmt: skip


def _log_plots(
    rec: rr.RecordingStream,
    rows: RecordRows,
    time: rr.TimeColumn,
    controller: str | None,
) -> None:
    """One chunk of one run's time series under ``plots/<signal>[/<controller>]``."""
    for signal, values in _plot_values(rows).items():
        rec.send_columns(
            _plot_path(signal, controller), indexes=[time],
            columns=rr.Scalars.columns(scalars=values), strict=True,
        )  # fmt: skip


def _info_markdown(runs: Mapping[str, RecordingInfo]) -> str:
    lines = []
    for key, info in runs.items():
        lines += [
            f"## {key}",
            "",
            "| field | value |",
            "| --- | --- |",
            f"| scenario | {info.scenario} |",
            f"| controller | {info.controller} |",
            f"| seed | {info.seed} |",
            f"| version | {info.version} |",
            f"| region | {info.region_shape} {info.region_size_m:g} m |",
            f"| recording rate | {info.recording_rate_hz:g} Hz |",
            f"| thrust arrows | {info.arrow_scale:g} m/N |",
        ]
        lines += [f"| gain {k} | {_gain_list(v)} |" for k, v in info.gains.items()]
        lines.append("")
    return "\n".join(lines)


def _gain_list(value: float | Sequence[float]) -> list[float] | float:
    a = np.asarray(value, dtype=np.float64)
    return float(a) if a.ndim == 0 else a.ravel().tolist()


def _send_properties(rec: rr.RecordingStream, key: str | None, info: RecordingInfo) -> None:
    """Recording properties of one run (``run`` and ``gains``, suffixed ``_<key>`` if given)."""
    suffix = "" if key is None else f"_{key}"
    rec.send_property(
        f"run{suffix}",
        rr.AnyValues(
            scenario=info.scenario,
            controller=info.controller,
            seed=int(info.seed),
            version=info.version,
            region_shape=info.region_shape,
            region_size_m=float(info.region_size_m),
            recording_rate_hz=float(info.recording_rate_hz),
        ),
    )
    if info.gains:
        gains = {k: np.atleast_1d(np.asarray(v, dtype=np.float64)) for k, v in info.gains.items()}
        rec.send_property(f"gains{suffix}", rr.AnyValues(**gains))


def _blueprint(controllers: Sequence[str] | None) -> rrb.Blueprint:
    """Layout after the paper: 3-D view (Fig. 4), error convergence (Fig. 5), thrusters (Fig. 6)."""

    def per_controller(signal: str, title: str) -> rrb.Container | rrb.View:
        if controllers is None:
            return rrb.TimeSeriesView(origin=f"plots/{signal}", name=title)
        return rrb.Tabs(
            *[
                rrb.TimeSeriesView(origin=f"plots/{signal}/{c}", name=f"{title}: {c}")
                for c in controllers
            ]
        )

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                rrb.Spatial3DView(origin="world", name="Vehicle and paths (Fig. 4)"),
                rrb.TextDocumentView(origin="info", name="Run"),
                row_shares=[4, 1],
            ),
            rrb.Vertical(
                rrb.TimeSeriesView(origin="plots/error_norm", name="Position error norm (Fig. 5)"),
                rrb.TimeSeriesView(origin="plots/position_error", name="Position error (Fig. 5)"),
                per_controller("thrust", "Thruster forces (Fig. 6)"),
                rrb.Tabs(
                    per_controller("force", "Body force"),
                    per_controller("moment", "Body moment"),
                    per_controller("sliding", "Sliding variable"),
                    per_controller("current", "Current"),
                    per_controller("estimation_error", "Estimate − truth (position)"),
                ),
            ),
            column_shares=[3, 2],
        ),
        collapse_panels=False,
    )


Recorded = RunSignals | RecordSource
"""What a recording is written from: a run's whole signals, or a record source."""


def _source(recorded: Recorded, info: RecordingInfo, label: str) -> RecordSource:
    """``recorded`` as a record source (whole signals are checked first, as a whole)."""
    if isinstance(recorded, RunSignals):
        _check_signals(recorded, label)
        return InMemoryRecord(recorded, info.recording_rate_hz)
    return recorded


def _write_atomically(
    path: Path,
    runs: Mapping[str, tuple[Recorded, RecordingInfo]],
    comparison: bool,
) -> None:
    """Validate, then record ``runs`` into a temporary file beside ``path`` and rename it."""
    if not runs:
        raise ValueError("no runs to record")
    sources: dict[str, tuple[RecordSource, RecordingInfo]] = {}
    for key, (recorded, info) in runs.items():
        if comparison and not _CONTROLLER_KEY.match(key):
            raise ValueError(
                f"controller key {key!r} must match {_CONTROLLER_KEY.pattern} (entity path part)"
            )
        _check_info(info, key)
        sources[key] = (_source(recorded, info, key), info)

    path = Path(path)
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=uuid.uuid4())
    try:
        # common.atomic: a hidden name beside path, fsynced and renamed (mode 0666 & ~umask)
        with atomic_path(path) as tmp:
            controllers = list(runs) if comparison else None
            rec.save(tmp, default_blueprint=_blueprint(controllers))
            first = next(iter(runs.values()))[1]
            name = (
                f"{first.scenario}: {', '.join(runs)}"
                if comparison
                else f"{first.scenario}: {first.controller}"
            )
            rec.send_recording_name(name)
            infos = {k: i for k, (_, i) in runs.items()}
            rec.log(
                "info",
                rr.TextDocument(_info_markdown(infos), media_type="text/markdown"),
                static=True,
                strict=True,
            )
            hull_mesh = _load_mesh(HULL_MESH)
            hull = rr.Mesh3D(
                vertex_positions=hull_mesh.vertices,
                triangle_indices=hull_mesh.faces,
                vertex_normals=hull_mesh.vertex_normals,
                albedo_factor=_HULL_RGBA,
            )
            for n, (key, (source, info)) in enumerate(sources.items()):
                color = _PALETTE_RGB[n % len(_PALETTE_RGB)] if comparison else None
                prefix = f"world/{key}" if comparison else "world"
                controller = key if comparison else None
                overview = source.overview()
                _check_rows(overview, key, -math.inf)
                _send_properties(rec, controller, info)
                _log_world_static(rec, prefix, overview, info, hull, color)
                _log_plot_styles(rec, controller, color)
                last = -math.inf
                for rows in source.chunks():
                    _check_rows(rows, key, last)
                    time = rr.TimeColumn(TIMELINE, duration=rows.time_s)
                    _log_world(rec, prefix, rows, info, time)
                    _log_plots(rec, rows, time, controller)
                    rec.flush()  # this chunk goes to the file before the next is read
                    last = float(rows.time_s[-1])
            rec.flush()
            rec.disconnect()
    except BaseException:
        rec.disconnect()
        raise


def write_run_recording(path: Path, signals: Recorded, info: RecordingInfo) -> None:
    """Record one run into the Rerun file ``path`` (replaced atomically).

    Parameters
    ----------
    path : Path
        The destination ``.rrd`` file; its folder must exist.
    signals : RunSignals or RecordSource
        The run's full-rate signals, or its record source (a spool's
        ``runs.outputs.record_spool.RecordedRun``, read in chunks); SI units, as recorded.
    info : RecordingInfo
        The run's metadata and drawing parameters.

    Raises
    ------
    ValueError
        Signals or info of the wrong shape (nothing is written).
    """
    _write_atomically(Path(path), {info.controller: (signals, info)}, comparison=False)


def write_comparison_recording(
    path: Path, runs: Mapping[str, tuple[Recorded, RecordingInfo]]
) -> None:
    """Record several runs (one per controller) into one Rerun file, overlaid in the same plots.

    Parameters
    ----------
    path : destination ``.rrd`` file; its folder must exist
    runs : controller key -> (signals or record source, info); the key names the entities
        (``world/<key>/...``, ``plots/<signal>/<key>``) and must match ``[A-Za-z0-9_-]+``

    Raises
    ------
    ValueError : an empty mapping, a bad key, or signals or info of the wrong shape
    """
    _write_atomically(Path(path), runs, comparison=True)


__all__ = [
    "APPLICATION_ID",
    "PLOT_SIGNALS",
    "TIMELINE",
    "RecordingInfo",
    "downsample_indices",
    "write_comparison_recording",
    "write_run_recording",
]

"""Comparisons of metrics dictionaries (``metrics.json``), leaf by leaf, with the reasons.

- :func:`metric_differences`: streamed metrics (``runs.metrics.stream``) against
  ``compute_metrics`` of the whole signals: bit for bit, except the :data:`SUMMED` figures,
  equal within :data:`REL` relative (sums in another order differ by a few ulps);
- :func:`committed_differences`: a fresh run's metrics against the committed
  ``docs/results``: relative :data:`REL_TOL` (absolute :data:`ABS_TOL` near zero, one sample
  :data:`SAMPLE_S` for threshold-crossing times), for another machine's libm; same machine:
  bit-identical (tests/results/test_paper_results.py says why).
"""

from __future__ import annotations

import math

SUMMED = {
    "mean_error_m", "rms_error_m", "force_norm_N", "moment_norm_Nm", "force_rms_N",
    "moment_rms_Nm", "force_integral_Ns", "moment_integral_Nms", "chattering",
    "chattering_command", "thruster_effort", "thruster_effort_sq", "estimation_error_rms_m",
    "estimation_error_rms_mps", "estimation_error_rms_deg",
}  # fmt: skip
"""Figures that are sums over samples: equal to rounding. Everything else: bit for bit."""
REL = 1e-12
"""Relative tolerance of a SUMMED figure, streamed against whole [-]."""

REL_TOL = 1e-6
"""Relative tolerance of a fresh run's figure against the committed one [-]."""
ABS_TOL = 1e-9
"""Absolute tolerance for committed figures near zero [their unit]."""
SAMPLE_S = 1e-3
"""One control step [s]: a threshold crossing may move by one sample."""


def metric_differences(whole: object, stream: object, where: str = "metrics") -> list[str]:
    """Every leaf where ``stream`` is not ``whole`` (exactly, or within REL for SUMMED keys)."""
    if isinstance(whole, dict):
        if not isinstance(stream, dict) or list(whole) != list(stream):
            return [f"{where}: keys {list(whole)} != {list(stream or {})}"]  # type: ignore[arg-type]
        return [d for k in whole for d in metric_differences(whole[k], stream[k], f"{where}.{k}")]
    if isinstance(whole, list):
        if not isinstance(stream, list) or len(whole) != len(stream):
            return [f"{where}: {whole!r} != {stream!r}"]
        return [d for i, (a, b) in enumerate(zip(whole, stream, strict=True))
                for d in metric_differences(a, b, f"{where}[{i}]")]  # fmt: skip
    key = where.rsplit(".", 1)[-1]
    if key in SUMMED and isinstance(whole, float) and isinstance(stream, float):
        ok = math.isclose(whole, stream, rel_tol=REL, abs_tol=1e-300)
    else:
        ok = type(whole) is type(stream) and (whole == stream or whole is stream)
    return [] if ok else [f"{where}: whole {whole!r}, stream {stream!r}"]


def committed_differences(committed: object, fresh: object, where: str) -> list[str]:
    """Every leaf where ``fresh`` differs from ``committed`` beyond the tolerances."""
    if isinstance(committed, dict):
        if not isinstance(fresh, dict) or set(committed) != set(fresh):
            return [f"{where}: keys {sorted(committed)} != {sorted(fresh or {})}"]  # type: ignore[arg-type]
        return [
            d
            for k in committed
            for d in committed_differences(committed[k], fresh[k], f"{where}.{k}")
        ]
    if isinstance(committed, list):
        if not isinstance(fresh, list) or len(committed) != len(fresh):
            return [f"{where}: {committed!r} != {fresh!r}"]
        return [d for i, (a, b) in enumerate(zip(committed, fresh, strict=True))
                for d in committed_differences(a, b, f"{where}[{i}]")]  # fmt: skip
    if isinstance(committed, bool) or not isinstance(committed, int | float):
        return [] if committed == fresh else [f"{where}: {committed!r} != {fresh!r}"]
    if not isinstance(fresh, int | float) or isinstance(fresh, bool):
        return [f"{where}: {committed!r} != {fresh!r}"]
    is_time = "time" in where and where.endswith(("_s", ".x", ".y", ".z"))
    tol = max(REL_TOL * abs(committed), ABS_TOL, SAMPLE_S if is_time else 0.0)
    return (
        []
        if math.isclose(committed, fresh, rel_tol=0, abs_tol=tol)
        else [f"{where}: committed {committed!r}, now {fresh!r}"]
    )

"""Currents realized chunk by chunk (``sampler(dt).next(n)``) equal the whole-run realization.

A long run realizes its current one chunk at a time (runs.loop.closed_loop); the pieces must be the
samples of one whole-run realization bit for bit, for every kind, whatever the chunk sizes
(including empty and one-sample chunks). The whole-run values are also checked against an
independent computation here (the documented formulas, the Gauss–Markov recursion in plain
Python from one draw of the white noise), which is what ``realize`` computed before chunking.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from odin_sim.hydro.currents import (
    ConstantCurrent,
    NoCurrent,
    PerAxisCurrent,
    SineNoiseCurrent,
    TidalCurrent,
    WindowedCurrent,
    require_current,
)

DT = 0.001
NOISY_SINE = SineNoiseCurrent(
    amplitude_mps=(0.05, 0.02, -0.03), frequency_hz=0.5, mean_mps=(0.01, 0.0, 0.0),
    phase_rad=0.3, noise_std_mps=(0.01, 0.02, 0.0), noise_correlation_time_s=0.2,
    noise_filter_time_s=0.05, seed=42,
)  # fmt: skip
CURRENTS = {
    "none": NoCurrent(),
    "constant": ConstantCurrent((0.1, -0.2, 0.05)),
    "sine_noise": NOISY_SINE,
    "windowed": WindowedCurrent(NOISY_SINE, start_s=0.5, end_s=2.0, ramp_s=0.3),
    "windowed_constant": WindowedCurrent(ConstantCurrent((0.05, 0.05, 0.05)), 0.2, 1.5, 0.1),
    "per_axis": PerAxisCurrent(x=NOISY_SINE, z=ConstantCurrent((0.0, 0.0, 0.1))),
    "per_axis_windowed": PerAxisCurrent(y=WindowedCurrent(NOISY_SINE, 0.1, 2.5, 0.5), z=NOISY_SINE),
    "tidal": TidalCurrent(0.4, 0.1, orientation_rad=0.3, phase_rad=1.0, period_s=2.0),
    "per_axis_tidal": PerAxisCurrent(x=TidalCurrent(0.3, period_s=1.5), y=NOISY_SINE),
}
CHUNKINGS = [[3000], [1, 2999], [0, 7, 0, 1000, 1, 1992], [333] * 9 + [3], [1024, 1024, 952]]


@pytest.mark.parametrize("name", list(CURRENTS))
@pytest.mark.parametrize("sizes", CHUNKINGS, ids=lambda s: f"{len(s)}-chunks")
def test_chunks_concatenate_to_the_whole_realization_bit_for_bit(name, sizes) -> None:
    current = CURRENTS[name]
    whole_v, whole_a = current.realize(DT, sum(sizes))
    sampler = current.sampler(DT)
    pieces = [sampler.next(n) for n in sizes]
    for (v, a), n in zip(pieces, sizes, strict=True):
        assert v.shape == (n, 3) and a.shape == (n, 3)
    assert np.concatenate([v for v, _ in pieces]).tobytes() == whole_v.tobytes()
    assert np.concatenate([a for _, a in pieces]).tobytes() == whole_a.tobytes()


def _sine_noise_reference(c: SineNoiseCurrent, dt: float, n: int) -> tuple[np.ndarray, np.ndarray]:
    """The documented sine plus filtered Gauss–Markov noise, written out independently."""
    t = np.arange(n) * dt
    omega = 2.0 * np.pi * c.frequency_hz
    amp = np.asarray(c.amplitude_mps)
    v = np.asarray(c.mean_mps) + np.sin(omega * t + c.phase_rad)[:, None] * amp
    a = omega * np.cos(omega * t + c.phase_rad)[:, None] * amp
    std = np.asarray(c.noise_std_mps)
    white = np.random.Generator(np.random.PCG64(c.seed)).standard_normal((n, 3))
    decay = math.exp(-dt / c.noise_correlation_time_s)
    innovation = std * math.sqrt(1.0 - decay * decay)
    alpha = 1.0 - math.exp(-dt / c.noise_filter_time_s)
    gm = np.empty((n, 3))
    nf = np.empty((n, 3))
    for i in range(3):
        gm[0, i] = std[i] * white[0, i]
        nf[0, i] = gm[0, i]
        for k in range(1, n):
            gm[k, i] = decay * gm[k - 1, i] + innovation[i] * white[k, i]
            nf[k, i] = nf[k - 1, i] + alpha * (gm[k - 1, i] - nf[k - 1, i])
    return v + nf, a + (gm - nf) / c.noise_filter_time_s


def test_whole_realization_is_the_documented_process() -> None:
    v, a = NOISY_SINE.realize(DT, 2500)
    v_ref, a_ref = _sine_noise_reference(NOISY_SINE, DT, 2500)
    assert v.tobytes() == v_ref.tobytes()
    assert a.tobytes() == a_ref.tobytes()
    windowed = CURRENTS["windowed"]
    w, w_dot = windowed.envelope(np.arange(2500) * DT)
    v_w, a_w = windowed.realize(DT, 2500)
    assert v_w.tobytes() == (w[:, None] * v_ref).tobytes()
    assert a_w.tobytes() == (w[:, None] * a_ref + w_dot[:, None] * v_ref).tobytes()


def test_tidal_current_sampler_is_its_realize_range() -> None:
    tidal = CURRENTS["tidal"]
    sampler = tidal.sampler(DT)
    sampler.next(1234)
    v, a = sampler.next(777)
    v_ref, a_ref = tidal.realize_range(DT, 1234, 777)
    assert v.tobytes() == v_ref.tobytes() and a.tobytes() == a_ref.tobytes()


def test_a_current_without_a_sampler_is_refused() -> None:
    class RealizeOnly:
        def realize(self, dt: float, n: int):
            return np.zeros((n, 3)), np.zeros((n, 3))

    with pytest.raises(ValueError, match="sampler"):
        require_current("current", RealizeOnly())


# --------------------------------------------------------------------------- sensing noise


def _sensing_config(*overrides: str):
    from odin_sim.runs.config.scenario import load_scenario

    scenario = load_scenario("station-keeping", ["sensing.mode=realistic", *overrides],
                             check_vehicle=False)  # fmt: skip
    return scenario.sensing, scenario.control_rate_hz


@pytest.mark.parametrize("sizes", [[12345], [1, 7, 5000, 3, 2000, 5334], [997] * 12 + [381]])
def test_sensor_noise_in_chunks_is_the_whole_run_draw(sizes) -> None:
    """NoiseStream's chunks hold draw_noise's rows, bit for bit, at the offsets they state."""
    from odin_sim.hydro.sensing.stage import NoiseStream, decimations, draw_noise

    config, rate = _sensing_config("sensing.dvl.dropout_probability=0.3")
    n_ticks = sum(sizes)
    whole = draw_noise(config, 11, n_ticks, rate)
    stream = NoiseStream(config, 11, n_ticks, rate)
    dec = decimations(config, rate)[:5]
    names = ("imu", "ahrs", "dvl", "depth", "usbl")
    seen = dict.fromkeys(names, 0)
    first = 0
    for size in sizes:
        chunk = stream.chunk(first, size)
        assert chunk.init.tobytes() == whole.init.tobytes()
        for j, name in enumerate(names):
            rows, all_rows = getattr(chunk, name), getattr(whole, name)
            offset = int(chunk.offsets[j])
            # every sample the chunk's ticks read (ticks k ≡ 0 mod d) is there, at k // d − offset
            for k in range(first, first + size):
                if k % dec[j] == 0:
                    assert rows[k // dec[j] - offset].tobytes() == all_rows[k // dec[j]].tobytes()
            assert rows.tobytes() == all_rows[offset : offset + rows.shape[0]].tobytes()
            seen[name] += rows.shape[0]
        first += size
    for j, name in enumerate(names):  # every sample of the run once, none skipped or repeated
        assert seen[name] == (n_ticks - 1) // dec[j] + 1


def test_sensor_noise_chunks_must_follow_each_other() -> None:
    from odin_sim.hydro.sensing.stage import NoiseStream

    config, rate = _sensing_config()
    stream = NoiseStream(config, 1, 1000, rate)
    stream.chunk(0, 100)
    with pytest.raises(ValueError, match="follow"):
        stream.chunk(150, 100)

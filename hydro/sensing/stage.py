"""The realistic measurement stage: sensors sampled on control ticks, fused by the ESKF.

At control tick k (period Δt_c), with the truth η, ν and the water velocity V_c:

1. every ``dec_imu`` ticks the IMU samples means over its period (a delta-velocity,
   delta-angle IMU at the body origin, where the MJCF's IMU site is): the accelerometer the
   specific force f = R_kᵀ((v_W(k) − v_W(k − dec))/(dec Δt_c) − g), g = (0, 0, −g) in W (at
   rest f = (0, 0, +g) in a level body), the gyro the mean of ω over the ticks k − dec + 1 …
   k (MuJoCo's semi-implicit step turns the body by the post-step ω); the filter propagates
   over that period;
2. AHRS, depth, DVL (bottom and water track, with dropouts) update when their tick comes;
3. a USBL fix is taken every ``dec_usbl`` ticks from the true position and applied when it
   arrives ``latency`` ticks later (``sensing.ekf.update_position``);
4. the controller gets η̂ = (p̂, Euler(q̂)) and ν̂ = (R̂ᵀ v̂, ω_m − b̂_g) over ground, or with
   ``velocity_feedback = "water"`` ν̂ = (R̂ᵀ(v̂ − V̂_c), ω_m − b̂_g): relative to the estimated
   water.

The estimate is that of tick k (propagated to it, updated with the samples taken at it) and
is held between IMU samples. Noise comes pre-drawn from the scenario's seed, so the compiled
and the interpreted stage see the same numbers: for the whole run (:func:`draw_noise`, the
definition), or one chunk of ticks at a time (:class:`NoiseStream`, what a run uses: its
memory does not grow with the run's duration). Both give the same numbers bit for bit; a
chunk's arrays hold only its rows, and ``SensorNoise.offsets`` says which (the stage reads
sample j of a sensor at row j − offset).

Start (k = 0): the true biases are drawn from N(0, σ_b0²); the estimate starts at the truth
plus a draw from N(0, P₀) in position, velocity and attitude, at zero biases and zero current,
with P₀ = diag(σ_p0², σ_v0², σ_θ0², σ_bg0², σ_ba0², σ_c0²).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit

from odin_sim.common.frames import (
    euler_from_quat_wxyz,
    quat_exp,
    quat_from_euler_into,
    quat_multiply,
    quat_to_rotation,
)
from odin_sim.hydro.sensing.config import SensingConfig
from odin_sim.hydro.sensing.ekf import (
    propagate,
    update_attitude,
    update_depth,
    update_position,
    update_velocity,
)
from odin_sim.hydro.sensing.layout import (
    C_AHRS,
    C_BT,
    C_BT_LOST,
    C_DEPTH,
    C_IMU,
    C_USBL,
    C_WT,
    C_WT_LOST,
    DVL_COLUMNS,
    E_BA,
    E_BG,
    E_C,
    E_P,
    E_TH,
    E_V,
    IMU_COLUMNS,
    INIT_COLUMNS,
    N_ERR,
    P_ACCEL_BIAS0,
    P_ACCEL_NOISE,
    P_ACCEL_WALK,
    P_AHRS_HEADING,
    P_AHRS_RP,
    P_BT_FLOOR,
    P_BT_ON,
    P_BT_SCALE,
    P_CURRENT_WALK,
    P_DEC_AHRS,
    P_DEC_DEPTH,
    P_DEC_DVL,
    P_DEC_IMU,
    P_DEC_USBL,
    P_DEPTH_STD,
    P_DT,
    P_DVL_DROPOUT,
    P_GRAVITY,
    P_GYRO_BIAS0,
    P_GYRO_NOISE,
    P_GYRO_WALK,
    P_INIT_C,
    P_INIT_P,
    P_INIT_TH,
    P_INIT_V,
    P_REALISTIC,
    P_SIZE,
    P_STEP,
    P_USBL_FLOOR,
    P_USBL_LATENCY,
    P_USBL_SCALE,
    P_USBL_TRANSCEIVER,
    P_VELOCITY_MODE,
    P_WT_FLOOR,
    P_WT_ON,
    P_WT_SCALE,
    S_BIAS,
    S_COUNT,
    S_COV,
    S_IMU,
    S_OMEGA_SUM,
    S_PENDING,
    S_SIZE,
    S_TICK,
    S_V_PREV,
    S_X,
    X_BA,
    X_BG,
    X_C,
    X_P,
    X_Q,
    X_SIZE,
    X_V,
)
from odin_sim.hydro.sensing.sensors import (
    ahrs_sample,
    depth_sample,
    dvl_sample,
    dvl_std,
    imu_sample,
    usbl_sample,
    usbl_std,
)

NOISE_STREAM = 0x5E45
"""Second word of the noise generator's seed: a stream apart from the current's noise."""


class SensorNoise(NamedTuple):
    """Pre-drawn noise, one row per sample (N(0, 1) normals, U[0, 1) uniforms).

    Attributes
    ----------
    imu : ndarray, shape (n_imu, 12)
        Gyro white, gyro walk, accelerometer white, accelerometer walk normals.
    ahrs : ndarray, shape (n_ahrs, 3)
        Roll, pitch, heading normals.
    dvl : ndarray, shape (n_dvl, 8)
        Bottom and water track normals (6), their dropout uniforms (2).
    depth : ndarray, shape (n_depth, 1)
        Depth normals.
    usbl : ndarray, shape (n_usbl, 3)
        USBL normals.
    init : ndarray, shape (1, 21)
        The start's draws: true biases, the estimate's initial errors.
    offsets : ndarray, shape (5,)
        int64: the sample index of row 0 of imu, ahrs, dvl, depth and usbl (all 0 for a
        whole run's noise, :func:`draw_noise`; a chunk's first sample for
        :class:`NoiseStream`).
    """

    imu: np.ndarray
    ahrs: np.ndarray
    dvl: np.ndarray
    depth: np.ndarray
    usbl: np.ndarray
    init: np.ndarray
    offsets: np.ndarray


NOISE_COLUMNS = (IMU_COLUMNS, 3, DVL_COLUMNS, 1, 3)
"""Columns of the imu, ahrs, dvl, depth and usbl arrays."""


def empty_noise() -> SensorNoise:
    """No noise (ideal mode): zero rows of each array.

    Returns
    -------
    SensorNoise
        Arrays of 0 rows and the right columns, offsets zero.
    """
    cols = (*NOISE_COLUMNS, INIT_COLUMNS)
    return SensorNoise(*(np.zeros((0, c)) for c in cols), np.zeros(5, dtype=np.int64))


def decimations(config: SensingConfig, control_rate_hz: float) -> tuple[int, ...]:
    """Control ticks per sample of IMU, AHRS, DVL, depth, USBL, and the USBL latency [ticks].

    Parameters
    ----------
    config : SensingConfig
        The sensors' rates [Hz] and the USBL latency [s].
    control_rate_hz : float
        The control rate [Hz].

    Returns
    -------
    tuple[int, ...]
        Six counts: round(f_c / rate) (>= 1) per sensor, and round(latency · f_c).
    """
    rates = (config.imu, config.ahrs, config.dvl, config.depth, config.usbl)
    decs = tuple(max(1, round(control_rate_hz / s.rate_hz)) for s in rates)
    return (*decs, round(config.usbl.latency_s * control_rate_hz))


def draw_noise(
    config: SensingConfig, seed: int, n_ticks: int, control_rate_hz: float
) -> SensorNoise:
    """The run's noise from ``numpy.random.default_rng([seed, NOISE_STREAM])``, fixed order.

    The definition of the run's noise. Memory: about 8 B × (12 f_imu + 3 f_ahrs + 8 f_dvl +
    f_depth + 3 f_usbl) per second of run (≈ 20 kB/s with the defaults: 20 MB for 270 s … 4 h
    ≈ 290 MB); a run draws the same numbers one chunk at a time (:class:`NoiseStream`).

    Parameters
    ----------
    config : SensingConfig
        The sensors' rates.
    seed : int
        The scenario's seed.
    n_ticks : int
        Control ticks of the run.
    control_rate_hz : float
        The control rate [Hz].

    Returns
    -------
    SensorNoise
        n_ticks // dec + 1 rows per sensor, offsets zero.
    """
    rng = np.random.default_rng([seed, NOISE_STREAM])
    dec = decimations(config, control_rate_hz)
    n = [n_ticks // d + 1 for d in dec[:5]]
    imu = rng.standard_normal((n[0], IMU_COLUMNS))
    ahrs = rng.standard_normal((n[1], 3))
    dvl = np.empty((n[2], DVL_COLUMNS))
    dvl[:, :6] = rng.standard_normal((n[2], 6))
    dvl[:, 6:] = rng.random((n[2], 2))
    depth = rng.standard_normal((n[3], 1))
    usbl = rng.standard_normal((n[4], 3))
    init = rng.standard_normal((1, INIT_COLUMNS))
    return SensorNoise(imu, ahrs, dvl, depth, usbl, init, np.zeros(5, dtype=np.int64))


_DRAW_BLOCK_VALUES = 1 << 20
"""Values drawn per call when :class:`NoiseStream` skips through a block (8 MB)."""


class NoiseStream:
    """:func:`draw_noise`'s numbers, handed out one chunk of ticks at a time.

    ``draw_noise`` draws its blocks one after the other from one generator (all the IMU rows,
    then the AHRS rows, the DVL normals, the DVL uniforms, depth, USBL, and the initial draw).
    Here, at construction, the generator is run through those blocks once, a bounded number
    of values at a time and discarding them, to record its state at the start of each block
    (≈ 0.3 s of drawing for 4 h at the default rates); each block then gets a generator of
    its own restored to that state. A chunk draws the rows its ticks need from each: draws of
    a ``Generator`` concatenate (it keeps no cached value), so the rows are those of the
    whole-run draw bit for bit. :meth:`chunk` must be called for consecutive chunks.

    Parameters
    ----------
    config : SensingConfig
        The sensors' rates.
    seed : int
        The scenario's seed.
    n_ticks : int
        Control ticks of the run.
    control_rate_hz : float
        The control rate [Hz].
    """

    def __init__(
        self, config: SensingConfig, seed: int, n_ticks: int, control_rate_hz: float
    ) -> None:
        rng = np.random.default_rng([seed, NOISE_STREAM])
        dec = decimations(config, control_rate_hz)
        self._decimations = dec[:5]
        rows = [n_ticks // d + 1 for d in dec[:5]]
        blocks = [  # (rows, columns, uniform) in draw_noise's order
            (rows[0], IMU_COLUMNS, False), (rows[1], 3, False), (rows[2], 6, False),
            (rows[2], 2, True), (rows[3], 1, False), (rows[4], 3, False),
        ]  # fmt: skip
        self._generators = []
        for n_rows, columns, uniform in blocks:
            self._generators.append(_generator_at(rng.bit_generator.state))
            step = max(1, _DRAW_BLOCK_VALUES // columns)
            for start in range(0, n_rows, step):
                shape = (min(step, n_rows - start), columns)
                rng.random(shape) if uniform else rng.standard_normal(shape)
        self._init = rng.standard_normal((1, INIT_COLUMNS))
        self._next_row = [0] * 5

    def chunk(self, first_tick: int, n_ticks: int) -> SensorNoise:
        """The noise of ticks ``first_tick`` … ``first_tick + n_ticks − 1`` (consecutive).

        Parameters
        ----------
        first_tick : int
            The chunk's first control tick: the tick after the previous chunk's last.
        n_ticks : int
            Its ticks.

        Returns
        -------
        SensorNoise
            The rows of the samples at those ticks, ``offsets`` their first sample indices.

        Raises
        ------
        ValueError
            When the chunk does not follow the previous one.
        """
        arrays, offsets = [], np.zeros(5, dtype=np.int64)
        for j, d in enumerate(self._decimations):
            first = -(-first_tick // d)  # samples j·d within the chunk's ticks
            last = (first_tick + n_ticks - 1) // d
            if first != self._next_row[j]:
                raise ValueError(
                    f"NoiseStream.chunk: ticks from {first_tick} do not follow the last chunk"
                )
            count = max(0, last - first + 1)
            self._next_row[j] = first + count
            offsets[j] = first
            arrays.append(self._draw(j, count))
        imu, ahrs, dvl, depth, usbl = arrays
        return SensorNoise(imu, ahrs, dvl, depth, usbl, self._init, offsets)

    def _draw(self, sensor: int, count: int) -> np.ndarray:
        if sensor != 2:
            index = sensor if sensor < 2 else sensor + 1
            return self._generators[index].standard_normal((count, NOISE_COLUMNS[sensor]))
        dvl = np.empty((count, DVL_COLUMNS))
        dvl[:, :6] = self._generators[2].standard_normal((count, 6))
        dvl[:, 6:] = self._generators[3].random((count, 2))
        return dvl


def _generator_at(state: dict) -> np.random.Generator:
    """A PCG64 generator restored to ``state`` (``bit_generator.state``)."""
    bit_generator = np.random.PCG64()
    bit_generator.state = state
    return np.random.Generator(bit_generator)


def parameter_vector(
    config: SensingConfig,
    velocity_mode: float,
    control_rate_hz: float,
    gravity: float,
    physics_step_s: float = 0.001,
) -> np.ndarray:
    """The stage's parameter vector (``sensing.layout``), SI units, angles in rad.

    Parameters
    ----------
    config : SensingConfig
        Sensors and estimator (degrees are converted to radians).
    velocity_mode : float
        0 over ground, 1 relative to the water (``runs.loop.closed_loop.VELOCITY_*``).
    control_rate_hz : float
        The control rate [Hz].
    gravity : float
        |g| [m/s²].
    physics_step_s : float
        The truth's integrator step [s] (``sensing.ekf.propagate``'s h).

    Returns
    -------
    ndarray, shape (P_SIZE,)
        The vector, laid out as ``sensing.layout``'s ``P_*`` say.
    """
    p = np.zeros(P_SIZE)
    p[P_STEP] = physics_step_s
    p[P_VELOCITY_MODE] = velocity_mode
    p[P_REALISTIC] = 1.0 if config.realistic else 0.0
    p[P_DT] = 1.0 / control_rate_hz
    p[P_DEC_IMU : P_USBL_LATENCY + 1] = decimations(config, control_rate_hz)
    imu, ahrs, dvl, usbl, est = config.imu, config.ahrs, config.dvl, config.usbl, config.estimator
    p[P_GYRO_NOISE] = imu.gyro_noise_rad_s_rthz
    p[P_GYRO_WALK] = imu.gyro_bias_walk_rad_s_rts
    p[P_GYRO_BIAS0] = imu.gyro_bias_initial_rad_s
    p[P_ACCEL_NOISE] = imu.accel_noise_mps2_rthz
    p[P_ACCEL_WALK] = imu.accel_bias_walk_mps2_rts
    p[P_ACCEL_BIAS0] = imu.accel_bias_initial_mps2
    p[P_AHRS_RP] = math.radians(ahrs.roll_pitch_std_deg)
    p[P_AHRS_HEADING] = math.radians(ahrs.heading_std_deg)
    p[P_BT_SCALE], p[P_BT_FLOOR] = dvl.bottom_scale, dvl.bottom_floor_mps
    p[P_WT_SCALE], p[P_WT_FLOOR] = dvl.water_scale, dvl.water_floor_mps
    p[P_DVL_DROPOUT] = dvl.dropout_probability
    p[P_BT_ON] = 1.0 if dvl.bottom_track else 0.0
    p[P_WT_ON] = 1.0 if dvl.water_track else 0.0
    p[P_DEPTH_STD] = config.depth.std_m
    p[P_USBL_FLOOR], p[P_USBL_SCALE] = usbl.std_floor_m, usbl.std_per_range
    p[P_USBL_TRANSCEIVER : P_USBL_TRANSCEIVER + 3] = usbl.transceiver_m
    p[P_GRAVITY] = gravity
    p[P_CURRENT_WALK] = est.current_walk_mps_rts
    p[P_INIT_P] = est.initial_position_std_m
    p[P_INIT_V] = est.initial_velocity_std_mps
    p[P_INIT_TH] = math.radians(est.initial_attitude_std_deg)
    p[P_INIT_C] = est.initial_current_std_mps
    return p


def state_vector(config: SensingConfig) -> np.ndarray:
    """Zero state of the right length (empty in ideal mode).

    Parameters
    ----------
    config : SensingConfig
        Its ``mode``.

    Returns
    -------
    ndarray
        ``S_SIZE`` zeros (realistic), or none (ideal).
    """
    return np.zeros(S_SIZE if config.realistic else 0)


@njit(cache=True, _nrt=True)
def _initialize(
    truth: np.ndarray, v_world: np.ndarray, params: np.ndarray, state: np.ndarray,
    init: np.ndarray,
) -> None:  # fmt: skip
    """True biases and the filter's initial estimate and covariance (module docstring)."""
    for i in range(3):
        state[S_BIAS + i] = params[P_GYRO_BIAS0] * init[i]
        state[S_BIAS + 3 + i] = params[P_ACCEL_BIAS0] * init[3 + i]
        state[S_X + X_P + i] = truth[i] + params[P_INIT_P] * init[6 + i]
        state[S_X + X_V + i] = v_world[i] + params[P_INIT_V] * init[9 + i]
        state[S_X + X_BG + i] = 0.0
        state[S_X + X_BA + i] = 0.0
        state[S_X + X_C + i] = 0.0
    q = np.empty(4)
    quat_from_euler_into(truth[3], truth[4], truth[5], q)
    e = np.empty(4)
    s = params[P_INIT_TH]
    quat_exp(s * init[12], s * init[13], s * init[14], e)
    q_hat = np.empty(4)
    quat_multiply(q, e, q_hat)
    state[S_X + X_Q : S_X + X_Q + 4] = q_hat
    sig = np.empty(N_ERR)
    for i in range(3):
        sig[E_P + i] = params[P_INIT_P]
        sig[E_V + i] = params[P_INIT_V]
        sig[E_TH + i] = params[P_INIT_TH]
        sig[E_BG + i] = params[P_GYRO_BIAS0]
        sig[E_BA + i] = params[P_ACCEL_BIAS0]
        sig[E_C + i] = params[P_INIT_C]
    for i in range(N_ERR):
        for j in range(N_ERR):
            state[S_COV + N_ERR * i + j] = sig[i] * sig[i] if i == j else 0.0
    for i in range(3):
        state[S_V_PREV + i] = v_world[i]


@njit(cache=True, _nrt=True)
def sensed_measure(
    truth: np.ndarray,
    R: np.ndarray,
    current_velocity: np.ndarray,
    params: np.ndarray,
    state: np.ndarray,
    noise: SensorNoise,
    out: np.ndarray,
) -> None:
    """One tick of the realistic stage: out (12) = η̂ [m, rad], ν̂ [m/s, rad/s] (docstring).

    Parameters
    ----------
    truth : ndarray, shape (12,)
        The true η [m, rad] and ν [m/s, rad/s] (body velocity over ground, in B).
    R : ndarray, shape (3, 3)
        The true rotation, body to W.
    current_velocity : ndarray, shape (3,)
        The water velocity V_c [m/s] in W.
    params : ndarray
        :func:`parameter_vector`.
    state : ndarray, shape (S_SIZE,)
        The stage's state (zero at the start of a run), updated in place.
    noise : SensorNoise
        The noise of this tick's chunk.
    out : ndarray, shape (12,)
        Receives η̂ and ν̂ (over ground, or relative to the estimated water).
    """
    k = int(state[S_TICK])
    state[S_TICK] = k + 1
    v_world = np.empty(3)
    for i in range(3):
        v_world[i] = R[i, 0] * truth[6] + R[i, 1] * truth[7] + R[i, 2] * truth[8]
    x = state[S_X : S_X + X_SIZE]
    P = state[S_COV : S_COV + N_ERR * N_ERR].reshape((N_ERR, N_ERR))
    counts = state[S_COUNT : S_COUNT + 8]
    dx = np.zeros(N_ERR)
    if k == 0:
        _initialize(truth, v_world, params, state, noise.init[0])
    dt = params[P_DT]
    q_true = np.empty(4)
    quat_from_euler_into(truth[3], truth[4], truth[5], q_true)

    dec = int(params[P_DEC_IMU])
    omega = state[S_OMEGA_SUM : S_OMEGA_SUM + 3]
    if k == 0:
        omega[:] = dec * truth[9:12]  # at rest before the run: ω(0) over the first period
    else:
        omega += truth[9:12]
    if k % dec == 0:
        dt_imu = dec * dt
        omega /= dec
        g = params[P_GRAVITY]
        f = np.empty(3)
        a = np.empty(3)
        for i in range(3):
            a[i] = (v_world[i] - state[S_V_PREV + i]) / dt_imu
            state[S_V_PREV + i] = v_world[i]
        a[2] += g  # a − g with g = (0, 0, −g)
        for i in range(3):
            f[i] = R[0, i] * a[0] + R[1, i] * a[1] + R[2, i] * a[2]
        imu = state[S_IMU : S_IMU + 6]
        imu_sample(omega, f, state[S_BIAS : S_BIAS + 6], noise.imu[k // dec - noise.offsets[0]],
                   params, dt_imu, imu)  # fmt: skip
        omega[:] = 0.0
        counts[C_IMU] += 1.0
        if k > 0:
            q_diag = np.zeros(N_ERR)
            for i in range(3):
                q_diag[E_V + i] = params[P_ACCEL_NOISE] ** 2
                q_diag[E_TH + i] = params[P_GYRO_NOISE] ** 2
                q_diag[E_BG + i] = params[P_GYRO_WALK] ** 2
                q_diag[E_BA + i] = params[P_ACCEL_WALK] ** 2
                q_diag[E_C + i] = params[P_CURRENT_WALK] ** 2
            propagate(x, P, imu, dt_imu, g, q_diag, params[P_STEP])

    dec = int(params[P_DEC_AHRS])
    if k % dec == 0:
        q_m = np.empty(4)
        ahrs_sample(q_true, noise.ahrs[k // dec - noise.offsets[1]], params, q_m)
        std = np.array([params[P_AHRS_RP], params[P_AHRS_RP], params[P_AHRS_HEADING]])
        update_attitude(x, P, dx, q_m, std)
        counts[C_AHRS] += 1.0

    dec = int(params[P_DEC_DEPTH])
    if k % dec == 0:
        z = depth_sample(truth[2], noise.depth[k // dec - noise.offsets[3]], params)
        update_depth(x, P, dx, z, params[P_DEPTH_STD])
        counts[C_DEPTH] += 1.0

    dec = int(params[P_DEC_DVL])
    if k % dec == 0:
        dvl = np.empty(6)
        valid = np.empty(2)
        dvl_sample(R, v_world, current_velocity, noise.dvl[k // dec - noise.offsets[2]], params,
                   dvl, valid)  # fmt: skip
        if params[P_BT_ON] != 0.0:
            if valid[0] != 0.0:
                speed = math.sqrt(dvl[0] ** 2 + dvl[1] ** 2 + dvl[2] ** 2)
                std = dvl_std(speed, params[P_BT_SCALE], params[P_BT_FLOOR])
                update_velocity(x, P, dx, dvl[0:3], std, False)
                counts[C_BT] += 1.0
            else:
                counts[C_BT_LOST] += 1.0
        if params[P_WT_ON] != 0.0:
            if valid[1] != 0.0:
                speed = math.sqrt(dvl[3] ** 2 + dvl[4] ** 2 + dvl[5] ** 2)
                std = dvl_std(speed, params[P_WT_SCALE], params[P_WT_FLOOR])
                update_velocity(x, P, dx, dvl[3:6], std, True)
                counts[C_WT] += 1.0
            else:
                counts[C_WT_LOST] += 1.0

    dec = int(params[P_DEC_USBL])
    pending = state[S_PENDING : S_PENDING + 8]
    if k % dec == 0:
        usbl_sample(truth[0:3], noise.usbl[k // dec - noise.offsets[4]], params, pending[2:5])
        pending[0] = 1.0
        pending[1] = k + params[P_USBL_LATENCY]
        for i in range(3):
            pending[5 + i] = x[X_P + i]
    if pending[0] != 0.0 and k >= pending[1]:
        std = usbl_std(pending[5:8], params)
        update_position(x, P, dx, pending[2:5], pending[5:8], std)
        pending[0] = 0.0
        counts[C_USBL] += 1.0

    write_estimate(x, state[S_IMU : S_IMU + 3], params[P_VELOCITY_MODE] == 1.0, out)


@njit(cache=True, _nrt=True)
def write_estimate(x: np.ndarray, gyro: np.ndarray, water: bool, out: np.ndarray) -> None:
    """out = η̂ (6), ν̂ (6) from the nominal state and the latest gyro sample.

    Parameters
    ----------
    x : ndarray, shape (19,)
        The filter's nominal state.
    gyro : ndarray, shape (3,)
        The latest gyro sample ω_m [rad/s] in B.
    water : bool
        ν̂ relative to the estimated water (R̂ᵀ(v̂ − V̂_c)) instead of over ground.
    out : ndarray, shape (12,)
        Receives p̂ [m] in W, Euler(q̂) [rad], the body velocity [m/s] and ω_m − b̂_g [rad/s].
    """
    Rh = np.empty((3, 3))
    quat_to_rotation(x[X_Q : X_Q + 4], Rh)
    phi, theta, psi = euler_from_quat_wxyz(x[X_Q : X_Q + 4])
    out[3], out[4], out[5] = phi, theta, psi
    for i in range(3):
        out[i] = x[X_P + i]
        out[9 + i] = gyro[i] - x[X_BG + i]
    for i in range(3):
        s = 0.0
        for j in range(3):
            s += Rh[j, i] * (x[X_V + j] - (x[X_C + j] if water else 0.0))
        out[6 + i] = s

"""Sensor models: truth plus seeded noise, one compiled function per sensor.

Each takes the true quantity, one row of pre-drawn standard normals (``sensing.noise``) and
the stage's parameter vector (``sensing.layout``). Per-sample standard deviations:

- IMU at rate f_s (period Δt): gyro ω_m = ω + b_g + σ_g n, σ_g = N_g √f_s (N_g the noise
  density [rad/s/√Hz]); b_g ← b_g + W_g √Δt n' (random walk W_g [rad/s/√s]); the same for
  the accelerometer on the specific force f = Rᵀ(a − g) [m/s²] (at rest: +g along body z up);
- AHRS: q_m = q ⊗ Exp(n), n = (σ_rp n₁, σ_rp n₂, σ_h n₃) (local rotation vector [rad]);
- DVL: bottom track v_B = Rᵀ v_W, water track v_B,r = Rᵀ (v_W − V_c), each axis with
  σ = scale·‖v‖ + floor, each ping lost with probability p_d;
- depth: z_m = z + σ_z n;
- USBL: p_m = p + σ n per axis, σ = floor + per_range·‖p − p_transceiver‖.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from odin_sim.common.frames import quat_exp, quat_multiply
from odin_sim.hydro.sensing.layout import (
    P_ACCEL_NOISE,
    P_ACCEL_WALK,
    P_AHRS_HEADING,
    P_AHRS_RP,
    P_BT_FLOOR,
    P_BT_SCALE,
    P_DEPTH_STD,
    P_DVL_DROPOUT,
    P_GYRO_NOISE,
    P_GYRO_WALK,
    P_USBL_FLOOR,
    P_USBL_SCALE,
    P_USBL_TRANSCEIVER,
    P_WT_FLOOR,
    P_WT_SCALE,
)


@njit(cache=True, _nrt=True)
def imu_sample(
    omega: np.ndarray,
    specific_force: np.ndarray,
    bias: np.ndarray,
    noise: np.ndarray,
    params: np.ndarray,
    dt_imu: float,
    out: np.ndarray,
) -> None:
    """out (6) = gyro [rad/s], accelerometer [m/s²]; then the biases ``bias`` (6) walk on.

    Parameters
    ----------
    omega : ndarray, shape (3,)
        True mean angular rate over the IMU period [rad/s] in B.
    specific_force : ndarray, shape (3,)
        True mean specific force [m/s²] in B.
    bias : ndarray, shape (6,)
        The true gyro [rad/s] and accelerometer [m/s²] biases; walked on in place after
        the sample (σ = walk · √dt_imu).
    noise : ndarray, shape (12,)
        N(0, 1) draws: gyro white, gyro walk, accel white, accel walk (3 each).
    params : ndarray
        The stage's parameter vector (noise densities, walks).
    dt_imu : float
        The IMU period [s]: white noise σ = density · √(1/dt_imu).
    out : ndarray, shape (6,)
        Receives the gyro [rad/s] and accelerometer [m/s²] sample.
    """
    rate = 1.0 / dt_imu
    sg = params[P_GYRO_NOISE] * math.sqrt(rate)
    sa = params[P_ACCEL_NOISE] * math.sqrt(rate)
    wg = params[P_GYRO_WALK] * math.sqrt(dt_imu)
    wa = params[P_ACCEL_WALK] * math.sqrt(dt_imu)
    for i in range(3):
        out[i] = omega[i] + bias[i] + sg * noise[i]
        out[3 + i] = specific_force[i] + bias[3 + i] + sa * noise[6 + i]
        bias[i] += wg * noise[3 + i]
        bias[3 + i] += wa * noise[9 + i]


@njit(cache=True, _nrt=True)
def ahrs_sample(q: np.ndarray, noise: np.ndarray, params: np.ndarray, out: np.ndarray) -> None:
    """out (4) = q ⊗ Exp(σ_rp n₁, σ_rp n₂, σ_h n₃), the measured attitude quaternion.

    Parameters
    ----------
    q : ndarray, shape (4,)
        The true attitude [w, x, y, z], body to W.
    noise : ndarray, shape (3,)
        N(0, 1) draws n₁, n₂, n₃.
    params : ndarray
        The stage's parameter vector (σ_rp, σ_h [rad]).
    out : ndarray, shape (4,)
        Receives the measured quaternion.
    """
    e = np.empty(4)
    srp, sh = params[P_AHRS_RP], params[P_AHRS_HEADING]
    quat_exp(srp * noise[0], srp * noise[1], sh * noise[2], e)
    quat_multiply(q, e, out)


@njit(cache=True, _nrt=True)
def dvl_std(speed: float, scale: float, floor: float) -> float:
    """Per-axis σ [m/s] = scale·speed + floor.

    Parameters
    ----------
    speed : float
        The measured track's speed |v| [m/s].
    scale : float
        Noise per unit speed [-].
    floor : float
        Noise floor [m/s].

    Returns
    -------
    float
        σ [m/s].
    """
    return scale * speed + floor


@njit(cache=True, _nrt=True)
def dvl_sample(
    R: np.ndarray,
    v_world: np.ndarray,
    current: np.ndarray,
    noise: np.ndarray,
    params: np.ndarray,
    out: np.ndarray,
    valid: np.ndarray,
) -> None:
    """out[0:3] bottom track Rᵀ v_W, out[3:6] water track Rᵀ(v_W − V_c) [m/s] with noise.

    Parameters
    ----------
    R : ndarray, shape (3, 3)
        The true rotation, body to W.
    v_world : ndarray, shape (3,)
        The true velocity over ground [m/s] in W.
    current : ndarray, shape (3,)
        The water velocity V_c [m/s] in W.
    noise : ndarray, shape (8,)
        Six N(0, 1) draws (bottom, water) and two U[0, 1) draws (their dropouts).
    params : ndarray
        The stage's parameter vector (scales, floors, dropout probability).
    out : ndarray, shape (6,)
        Receives the bottom-track and water-track velocities [m/s] in B.
    valid : ndarray, shape (2,)
        valid[0], valid[1]: 1.0 when that ping came back, 0.0 when it dropped out.
    """
    bt = np.empty(3)
    wt = np.empty(3)
    for i in range(3):
        bt[i] = R[0, i] * v_world[0] + R[1, i] * v_world[1] + R[2, i] * v_world[2]
        wt[i] = bt[i] - (R[0, i] * current[0] + R[1, i] * current[1] + R[2, i] * current[2])
    sb = dvl_std(math.sqrt(bt[0] ** 2 + bt[1] ** 2 + bt[2] ** 2),
                 params[P_BT_SCALE], params[P_BT_FLOOR])  # fmt: skip
    sw = dvl_std(math.sqrt(wt[0] ** 2 + wt[1] ** 2 + wt[2] ** 2),
                 params[P_WT_SCALE], params[P_WT_FLOOR])  # fmt: skip
    for i in range(3):
        out[i] = bt[i] + sb * noise[i]
        out[3 + i] = wt[i] + sw * noise[3 + i]
    valid[0] = 1.0 if noise[6] >= params[P_DVL_DROPOUT] else 0.0
    valid[1] = 1.0 if noise[7] >= params[P_DVL_DROPOUT] else 0.0


@njit(cache=True, _nrt=True)
def depth_sample(z: float, noise: np.ndarray, params: np.ndarray) -> float:
    """Measured z [m] (W, up) = z + σ_z n.

    Parameters
    ----------
    z : float
        True z of the vehicle [m] in W (up positive).
    noise : ndarray, shape (1,)
        One N(0, 1) draw n.
    params : ndarray
        The stage's parameter vector (σ_z [m]).

    Returns
    -------
    float
        The measured z [m].
    """
    return z + params[P_DEPTH_STD] * noise[0]


@njit(cache=True, _nrt=True)
def usbl_std(p: np.ndarray, params: np.ndarray) -> float:
    """Per-axis σ [m] = floor + per_range · slant range to the transceiver.

    Parameters
    ----------
    p : ndarray, shape (3,)
        A position [m] in W.
    params : ndarray
        The stage's parameter vector (floor [m], per range [-], transceiver [m] in W).

    Returns
    -------
    float
        σ [m].
    """
    d2 = 0.0
    for i in range(3):
        d2 += (p[i] - params[P_USBL_TRANSCEIVER + i]) ** 2
    return params[P_USBL_FLOOR] + params[P_USBL_SCALE] * math.sqrt(d2)


@njit(cache=True, _nrt=True)
def usbl_sample(p: np.ndarray, noise: np.ndarray, params: np.ndarray, out: np.ndarray) -> None:
    """out (3) = p + σ(p) n [m] in W.

    Parameters
    ----------
    p : ndarray, shape (3,)
        The true position [m] in W.
    noise : ndarray, shape (3,)
        N(0, 1) draws n.
    params : ndarray
        The stage's parameter vector (:func:`usbl_std`'s).
    out : ndarray, shape (3,)
        Receives the fix [m] in W.
    """
    s = usbl_std(p, params)
    for i in range(3):
        out[i] = p[i] + s * noise[i]

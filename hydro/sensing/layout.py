"""Offsets into the measurement stage's parameter and state vectors (``SensingSlot``).

Parameters (run constants; angles in rad, rates as whole ticks per sample)::

    P_VELOCITY_MODE  0/1 ground/water (runs.loop.closed_loop.VELOCITY_*)
    P_REALISTIC      0 ideal (exact state), 1 sensors + estimator
    P_DT             control period [s]
    P_DEC_*          control ticks per sample of IMU, AHRS, DVL, depth, USBL
    P_USBL_LATENCY   ticks between a USBL fix and its arrival
    ... the sensor and estimator parameters below, SI units

State (zero at the start of a run, owned by the stage): tick counter, the previous true
world velocity (for the specific force), the true sensor biases, the latest IMU sample, the
filter's nominal state x̂ and covariance P, the USBL fix in flight, sample counters.
"""

from __future__ import annotations

P_VELOCITY_MODE = 0
P_REALISTIC = 1
P_DT = 2
P_DEC_IMU = 3
P_DEC_AHRS = 4
P_DEC_DVL = 5
P_DEC_DEPTH = 6
P_DEC_USBL = 7
P_USBL_LATENCY = 8
P_GYRO_NOISE = 9  # [rad/s/√Hz]
P_GYRO_WALK = 10  # [rad/s/√s]
P_GYRO_BIAS0 = 11  # [rad/s]
P_ACCEL_NOISE = 12  # [m/s²/√Hz]
P_ACCEL_WALK = 13  # [m/s²/√s]
P_ACCEL_BIAS0 = 14  # [m/s²]
P_AHRS_RP = 15  # [rad]
P_AHRS_HEADING = 16  # [rad]
P_BT_SCALE = 17  # [-]
P_BT_FLOOR = 18  # [m/s]
P_WT_SCALE = 19  # [-]
P_WT_FLOOR = 20  # [m/s]
P_DVL_DROPOUT = 21  # [-]
P_BT_ON = 22
P_WT_ON = 23
P_DEPTH_STD = 24  # [m]
P_USBL_FLOOR = 25  # [m]
P_USBL_SCALE = 26  # [-]
P_USBL_TRANSCEIVER = 27  # (3) [m] in W
P_GRAVITY = 30  # [m/s²]
P_CURRENT_WALK = 31  # [m/s/√s]
P_INIT_P = 32  # [m]
P_INIT_V = 33  # [m/s]
P_INIT_TH = 34  # [rad]
P_INIT_C = 35  # [m/s]
P_STEP = 36  # physics step h [s] of the simulated truth (semi-implicit Euler)
P_SIZE = 37

N_ERR = 18
"""Error-state size: δp, δv (W), δθ (local), δb_g, δb_a, δV_c (W)."""
E_P, E_V, E_TH, E_BG, E_BA, E_C = 0, 3, 6, 9, 12, 15

S_TICK = 0
S_V_PREV = 1  # (3) true world velocity at the previous tick [m/s]
S_BIAS = 4  # (6) true gyro bias [rad/s], accel bias [m/s²]
S_IMU = 10  # (6) latest gyro [rad/s] and accelerometer [m/s²] sample
S_X = 16  # nominal state (19): p (3), v_W (3), q (4), b_g (3), b_a (3), V_c (3)
X_P, X_V, X_Q, X_BG, X_BA, X_C = 0, 3, 6, 10, 13, 16
X_SIZE = 19
S_COV = S_X + X_SIZE  # P (18 × 18), row-major
S_PENDING = S_COV + N_ERR * N_ERR  # USBL in flight: flag, arrival tick, fix (3), p̂ then (3)
S_COUNT = S_PENDING + 8  # samples used: IMU, AHRS, DVL-BT, DVL-WT, depth, USBL, BT lost, WT lost
C_IMU, C_AHRS, C_BT, C_WT, C_DEPTH, C_USBL, C_BT_LOST, C_WT_LOST = range(8)
S_OMEGA_SUM = S_COUNT + 8  # (3) Σ ω over the ticks since the last IMU sample [rad/s]
S_SIZE = S_OMEGA_SUM + 3

# Columns of the pre-drawn noise (standard normals N(0, 1), uniforms U[0, 1)).
IMU_COLUMNS = 12  # gyro white (3), gyro walk (3), accel white (3), accel walk (3)
DVL_COLUMNS = 8  # bottom (3), water (3) normals; bottom, water dropout uniforms
INIT_COLUMNS = 21  # true gyro, accel bias (6); estimate error p, v, θ (9), V_c (3); spare (3)

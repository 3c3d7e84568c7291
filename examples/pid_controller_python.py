"""The PID of ``examples/pid_controller.py`` in plain Python and numpy: no numba, no kernel.

A controller plug-in whose ``tick`` is an ordinary Python function (README, "Writing a
controller", "In plain Python"). The closed loop stays compiled and calls it at each control
tick (``odin_sim.control.python_tick``); its signals equal the compiled PID's to 1e-12
(``tests/control/test_python_controllers.py``). Run it as any controller::

    odin-sim run station-keeping --controller examples/pid_controller_python.py:PID_PY
    odin-sim compare station-keeping --controller examples/pid_controller.py:PID \\
        --controller examples/pid_controller_python.py:PID_PY

The law is the compiled example's: per body degree of freedom, with the pose error in the body
frame, τ = −k_p e − k_i ∫e dt − k_d ė (see that file), with the same gains.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from odin_sim.common.validation import require_nonnegative, require_positive
from odin_sim.control.interface import (
    KERNEL_BAD_PARAMETERS,
    KERNEL_BAD_STATE,
    KERNEL_OK,
    OUT_SLIDING,
    OUT_TAU,
    TICK_DT,
    TICK_ETA,
    TICK_NU,
    TICK_P_D,
    TICK_V_D,
    Controller,
)


@dataclass(frozen=True)
class PIDGains:
    """The compiled example's gains (defaults and checks the same: a test compares them).

    Attributes
    ----------
    kp : position gain [N/m]
    ki : position integral gain [N/(m s)]
    kd : velocity gain [N s/m]
    kp_att : attitude gain [N m/rad]
    ki_att : attitude integral gain [N m/(rad s)]
    kd_att : angular-velocity gain [N m s/rad]
    """

    kp: float = 40.0
    ki: float = 4.0
    kd: float = 80.0
    kp_att: float = 20.0
    ki_att: float = 1.0
    kd_att: float = 10.0

    def __post_init__(self) -> None:
        for name in ("kp", "kd", "kp_att", "kd_att"):
            require_positive("PID_py", name, getattr(self, name))
        for name in ("ki", "ki_att"):
            require_nonnegative("PID_py", name, getattr(self, name))


STATE_SIZE = 6  # ∫e dt: position [m s], attitude [rad s]


def body_to_world(phi: float, theta: float, psi: float) -> np.ndarray:
    """R = R_z(ψ) R_y(θ) R_x(φ) (3, 3), body to world, for ZYX Euler angles [rad].

    Parameters
    ----------
    phi, theta, psi : float
        Roll, pitch and yaw [rad].

    Returns
    -------
    ndarray, shape (3, 3)
        R [-]: a body-frame vector v is R v in the world frame.
    """
    cf, sf = math.cos(phi), math.sin(phi)
    ct, st = math.cos(theta), math.sin(theta)
    cp, sp = math.cos(psi), math.sin(psi)
    return np.array(
        [
            [cp * ct, -sp * cf + cp * st * sf, sp * sf + cp * cf * st],
            [sp * ct, cp * cf + sf * st * sp, -cp * sf + st * sp * cf],
            [-st, ct * sf, ct * cf],
        ]
    )


def pid_tick(parameters: np.ndarray, state: np.ndarray, tick: np.ndarray, out: np.ndarray) -> int:
    """τ (6,) [N, N m] into ``out``; the body-frame error e into the sliding slot (diagnostic).

    Parameters
    ----------
    parameters : ndarray, shape (6,)
        The six gains (``PIDGains``' fields in order, their units), float64.
    state : ndarray, shape (6,)
        ∫e dt: position [m s] in B, attitude [rad s]; advanced by dt in place.
    tick : ndarray, shape (TICK_SIZE,)
        The tick record (``control.interface.TICK_*``): dt [s], η [m, rad], ν [m/s, rad/s],
        p_d [m] and v_d [m/s] in W are read.
    out : ndarray, shape (OUT_SIZE,)
        Receives τ (6) [N, N m] in B and e (6): Rᵀ(p − p_d) [m] and the Euler angles [rad].

    Returns
    -------
    int
        ``KERNEL_OK``; ``KERNEL_BAD_PARAMETERS`` unless 6 parameters, ``KERNEL_BAD_STATE``
        unless 6 state floats.
    """
    if parameters.shape[0] != 6:
        return KERNEL_BAD_PARAMETERS
    if state.shape[0] != STATE_SIZE:
        return KERNEL_BAD_STATE
    kp, ki, kd, kp_att, ki_att, kd_att = parameters
    dt = tick[TICK_DT]
    eta = tick[TICK_ETA : TICK_ETA + 6]
    nu = tick[TICK_NU : TICK_NU + 6]
    R = body_to_world(eta[3], eta[4], eta[5])
    offset = eta[:3] - tick[TICK_P_D : TICK_P_D + 3]
    v_d = tick[TICK_V_D : TICK_V_D + 3]
    # Rᵀ (p − p_d) and ν − Rᵀ ṗ_d, summed in the compiled example's order (rows 0, 1, 2)
    error = R[0] * offset[0] + R[1] * offset[1] + R[2] * offset[2]
    rate = nu[:3] - R[0] * v_d[0] - R[1] * v_d[1] - R[2] * v_d[2]
    attitude = eta[3:6]
    out[OUT_TAU : OUT_TAU + 3] = -kp * error - ki * state[:3] - kd * rate
    out[OUT_TAU + 3 : OUT_TAU + 6] = -kp_att * attitude - ki_att * state[3:] - kd_att * nu[3:]
    out[OUT_SLIDING : OUT_SLIDING + 3] = error
    out[OUT_SLIDING + 3 : OUT_SLIDING + 6] = attitude
    state[:3] += error * dt
    state[3:] += attitude * dt
    return KERNEL_OK


PID_PY = Controller(
    name="PID_py",
    description="the example PID in plain Python (examples/pid_controller_python.py)",
    gains=PIDGains,
    state_size=STATE_SIZE,
    tick=pid_tick,
)
"""The plug-in: ``--controller examples/pid_controller_python.py:PID_PY``."""

"""A plain PID controller on the body-frame pose error: a baseline the paper lacks.

A complete controller plug-in, written exactly as the built-in ones are (see the guide
``docs/how-to/controller.md``, "Write a controller"). Run it without installing anything::

    odin-sim run station-keeping --controller examples/pid_controller.py:PID
    odin-sim compare paper-constant --controller smc --controller examples/pid_controller.py:PID

Its law, per body degree of freedom i, with the pose error seen in the body frame,

.. math::

    e = \\begin{bmatrix} R^\\top (p - p_d) \\\\ \\Theta \\end{bmatrix}, \\qquad
    \\dot e = \\nu - \\begin{bmatrix} R^\\top \\dot p_d \\\\ 0 \\end{bmatrix}, \\qquad
    \\tau_i = -k_{p,i}\\, e_i - k_{i,i} \\int e_i\\,dt - k_{d,i}\\, \\dot e_i,

where Θ = (φ, θ, ψ) is the attitude (the desired attitude is level, heading 0), ν the measured
body velocity and R the body-to-world rotation. The derivative uses the measured velocity, not a
difference of errors, so it does not amplify noise by 1/dt. The integral has no anti-windup:
it is a baseline, not a tuned product.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import carray, njit

from odin_sim.common.validation import require_nonnegative, require_positive
from odin_sim.control.interface import (
    KERNEL_BAD_PARAMETERS,
    KERNEL_BAD_STATE,
    KERNEL_OK,
    OUT_SIZE,
    OUT_SLIDING,
    OUT_TAU,
    TICK_DT,
    TICK_ETA,
    TICK_NU,
    TICK_P_D,
    TICK_SIZE,
    TICK_V_D,
    Controller,
    controller_kernel,
)
from odin_sim.control.kinematics import rotation_matrix_into

STATE_SIZE = 6  # ∫e dt: position [m s], attitude [rad s]


@dataclass(frozen=True)
class PIDGains:
    """PID gains, translation and rotation (defaults: a damping ratio of about 0.5 on the
    vehicle's 195 kg of rigid-body plus added mass, our choice).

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
            require_positive("PID", name, getattr(self, name))
        for name in ("ki", "ki_att"):
            require_nonnegative("PID", name, getattr(self, name))


@njit(cache=True)
def pid_tick(parameters: np.ndarray, state: np.ndarray, tick: np.ndarray, out: np.ndarray) -> int:
    """τ (6,) [N, N m] into ``out``; the body-frame error e into the sliding slot (diagnostic).

    Parameters
    ----------
    parameters : ndarray, shape (6,)
        kp, ki, kd, kp_att, ki_att, kd_att (``PIDGains``' fields in order, their units).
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
    kp, ki, kd = parameters[0], parameters[1], parameters[2]
    kp_att, ki_att, kd_att = parameters[3], parameters[4], parameters[5]
    dt = tick[TICK_DT]
    eta = tick[TICK_ETA : TICK_ETA + 6]
    nu = tick[TICK_NU : TICK_NU + 6]
    p_d = tick[TICK_P_D : TICK_P_D + 3]
    v_d = tick[TICK_V_D : TICK_V_D + 3]
    R = np.empty((3, 3))
    rotation_matrix_into(eta[3], eta[4], eta[5], R)
    for i in range(3):
        error = 0.0
        rate = nu[i]
        for j in range(3):  # Rᵀ (p − p_d) and ν − Rᵀ ṗ_d
            error += R[j, i] * (eta[j] - p_d[j])
            rate -= R[j, i] * v_d[j]
        out[OUT_TAU + i] = -kp * error - ki * state[i] - kd * rate
        out[OUT_SLIDING + i] = error
        state[i] += error * dt
        attitude = eta[3 + i]
        out[OUT_TAU + 3 + i] = -kp_att * attitude - ki_att * state[3 + i] - kd_att * nu[3 + i]
        out[OUT_SLIDING + 3 + i] = attitude
        state[3 + i] += attitude * dt
    return KERNEL_OK


@controller_kernel
def pid_kernel(parameters, n_parameters, state, n_state, tick, out):
    """The compiled kernel of :func:`pid_tick` (C signature of ``control.interface``).

    Parameters
    ----------
    parameters, state, tick, out : float64 pointer
        The C arrays: the six gains; ∫e dt; the tick record; τ and e.
    n_parameters, n_state : int64
        The lengths of ``parameters`` and ``state`` (6 each).

    Returns
    -------
    int64
        :func:`pid_tick`'s status.
    """
    return pid_tick(
        carray(parameters, (n_parameters,)),
        carray(state, (n_state,)),
        carray(tick, (TICK_SIZE,)),
        carray(out, (OUT_SIZE,)),
    )


PID = Controller(
    name="PID",
    description="plain PID on the body-frame pose error (examples/pid_controller.py)",
    gains=PIDGains,
    state_size=STATE_SIZE,
    kernel=pid_kernel,
    tick=pid_tick,
)
"""The plug-in: ``--controller examples/pid_controller.py:PID``."""

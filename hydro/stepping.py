"""The plant's step loop: MuJoCo's physics steps, each with the hydrodynamic force of its step.

Written once (:func:`physics_steps`) and run three ways:

- by ``hydro.simulator.Simulator.step`` (compiled), the thrust commands held;
- by the closed loop after every control tick (``runs.loop.pipeline``: its last stage),
  compiled into the loop;
- by the reference path (``Simulator(compiled=False)``), as Python, with MuJoCo's Python
  ``mj_step`` and the hydrodynamic force taken out of the loop: MuJoCo's passive callback adds
  it at every force evaluation instead (:func:`reference_steps`), which any integrator (RK4)
  needs.

The loop is a lean kernel (``common.lean_kernel``): it does not allocate; the caller hands it
the (6,) work array of the force.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import NamedTuple

import mujoco
import numpy as np

from odin_sim.common.interpreted import rebound
from odin_sim.common.lean_kernel import lean_kernel
from odin_sim.common.mujoco_c import addresses, mj_step
from odin_sim.hydro.forces import hydro_generalized_force


class MuJoCoState(NamedTuple):
    """MuJoCo's model and data (C addresses) and the views of its arrays the loops use.

    Attributes
    ----------
    model_address, data_address : int
        The C addresses of ``mjModel`` and ``mjData``.
    qpos : np.ndarray
        (7,) position [m] and w-x-y-z quaternion.
    qvel : np.ndarray
        (6,) world-frame linear [m/s] and body-frame angular [rad/s] velocity.
    qfrc_applied : np.ndarray
        (6,) applied generalized force [N, N m].
    ctrl, act : np.ndarray
        (8,) actuator commands and realized (filtered) thrusts [N].
    """

    model_address: int
    data_address: int
    qpos: np.ndarray
    qvel: np.ndarray
    qfrc_applied: np.ndarray
    ctrl: np.ndarray
    act: np.ndarray


def mujoco_state(model: mujoco.MjModel, data: mujoco.MjData) -> MuJoCoState:
    """The addresses of ``model`` and ``data`` and the views of ``data``'s arrays.

    Parameters
    ----------
    model : mujoco.MjModel
        The vehicle's model.
    data : mujoco.MjData
        Its data.

    Returns
    -------
    MuJoCoState
        Views (no copy) of ``data``'s arrays.
    """
    model_address, data_address = addresses(model, data)
    return MuJoCoState(
        model_address, data_address, data.qpos, data.qvel, data.qfrc_applied, data.ctrl, data.act
    )


@lean_kernel
def physics_steps(
    mj: MuJoCoState,
    coefficients: np.ndarray,
    current_velocity: np.ndarray,
    current_acceleration: np.ndarray,
    first_step: int,
    n_steps: int,
    force: np.ndarray,
) -> None:
    """``n_steps`` MuJoCo steps from step ``first_step`` (the row of the current's (n, 3)
    arrays [m/s, m/s²] in W), each with the hydrodynamic force of its step (``hydro.forces``,
    ``coefficients`` packed by ``pack_coefficients``) in ``qfrc_applied``; ``force`` (6,) is
    the work array.

    Parameters
    ----------
    mj : MuJoCoState
        MuJoCo's addresses and arrays.
    coefficients : np.ndarray
        The packed hydrodynamic coefficients (SI).
    current_velocity, current_acceleration : np.ndarray
        (n, 3) the water's velocity [m/s] and its derivative [m/s²] in W, per step.
    first_step : int
        Their row of the first step.
    n_steps : int
        Physics steps.
    force : np.ndarray
        (6,) work array: the step's hydrodynamic force [N, N m].

    Returns
    -------
    None
    """
    for j in range(n_steps):
        hydro_generalized_force(
            mj.qpos, mj.qvel, current_velocity[first_step + j],
            current_acceleration[first_step + j], coefficients, force,
        )  # fmt: skip
        for i in range(6):
            mj.qfrc_applied[i] = force[i]
        mj_step(mj.model_address, mj.data_address)


def reference_steps(model: mujoco.MjModel, data: mujoco.MjData) -> Callable:
    """:func:`physics_steps` as Python for ``model`` and ``data``: MuJoCo's Python ``mj_step``,
    and no force in ``qfrc_applied`` (zero: the passive callback adds the force instead).

    Parameters
    ----------
    model : mujoco.MjModel
        The vehicle's model.
    data : mujoco.MjData
        Its data.

    Returns
    -------
    Callable
        A function of :func:`physics_steps`' arguments.
    """

    def no_force(qpos, qvel, current_velocity, current_acceleration, coefficients, force):
        force[:] = 0.0

    def step(model_address: int, data_address: int) -> None:
        mujoco.mj_step(model, data)

    return rebound(physics_steps, hydro_generalized_force=no_force, mj_step=step)

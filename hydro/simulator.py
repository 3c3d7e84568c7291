"""The ODIN simulator: MuJoCo steps the vehicle, the hydrodynamics are applied before every step.

Two interchangeable ways to apply the hydrodynamic forces (``hydro.forces``):

- compiled (default): the plant's step loop (``hydro.stepping.physics_steps``, compiled)
  computes the forces into ``qfrc_applied`` and calls MuJoCo's C ``mj_step`` directly
  (``common.mujoco_c``), a few microseconds per step;
- reference (``compiled=False``): the same step loop run as Python over MuJoCo's Python
  ``mj_step`` (``hydro.stepping.reference_steps``), the forces taken out of it: a Python
  ``mjcb_passive`` callback adds the same forces, in the same code run by the interpreter,
  to ``qfrc_passive`` at every force evaluation. It
  works with every integrator (RK4 included) and is what the tests compare the compiled path
  against. ``mujoco.set_mjcb_passive`` is one slot for the whole process: the callback is set
  for the duration of ``step`` and removed afterwards, so only one reference simulator steps
  at a time in a process.

With the default semi-implicit Euler integrator both paths evaluate the forces once per step,
at the step's initial state, and agree to rounding.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numba import typeof

from odin_sim.common import mujoco_log
from odin_sim.common import validation as check
from odin_sim.common.frames import euler_from_quat_wxyz, quat_to_rotation, quat_wxyz_from_euler
from odin_sim.common.interpreted import interpreted
from odin_sim.hydro.allocation import allocate, allocation_matrix
from odin_sim.hydro.currents import Current, CurrentSampler, NoCurrent, require_current
from odin_sim.hydro.forces import hydro_generalized_force, pack_coefficients
from odin_sim.hydro.model import ThrusterParams, VehicleModel, build_model
from odin_sim.hydro.params import HydroParams
from odin_sim.hydro.stepping import mujoco_state, physics_steps, reference_steps

INTEGRATORS = {
    "euler": mujoco.mjtIntegrator.mjINT_EULER,
    "rk4": mujoco.mjtIntegrator.mjINT_RK4,
    "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
}


class Simulator:
    """ODIN in water: set thrusts or a wrench, advance, read η, ν and the thrusters.

    Parameters
    ----------
    current : the water's motion (default still water)
    params : hydro parameters (default ``HydroParams()``)
    thrusters : thrust limit [N] and lag [s] overrides
    timestep : physics step [s] (default the MJCF's 1 ms)
    initial_eta : (6,) initial pose [m, rad] (default the origin, level)
    integrator : "euler" (default), "rk4" or "implicitfast"; RK4 needs ``compiled=False``
    compiled : use the compiled loop (True) or the Python reference callback (False)
    mujoco_sensors : compute the MJCF's MuJoCo sensors (IMU gyro, accelerometer and frame
        quaternion) at every step (True, the default); False sets ``mjDSBL_SENSOR``, so that
        ``data.sensordata`` stays zero. They never act on the motion: the trajectory is the
        same to the bit either way. The run loop passes False (``runs.loop.run``), as no run
        reads them (realistic sensing models its own instruments, ``hydro.sensing``); the
        accelerometer alone makes MuJoCo compute every body's acceleration and internal
        forces after each step, about 7 % of a step of this model.
    """

    def __init__(
        self,
        current: Current | None = None,
        params: HydroParams | None = None,
        thrusters: ThrusterParams | None = None,
        timestep: float | None = None,
        initial_eta: np.ndarray | None = None,
        integrator: str = "euler",
        compiled: bool = True,
        mujoco_sensors: bool = True,
    ) -> None:
        check.choice("integrator", integrator, INTEGRATORS)
        if compiled and integrator != "euler":
            raise ValueError(
                "integrator: the compiled path evaluates the forces once per step and supports "
                f"'euler' only; use compiled=False for {integrator!r}"
            )
        mujoco_log.install()  # MuJoCo's warnings: kept for the error, not printed or logged
        mujoco_log.take()  # forget those of an earlier simulator in this process
        self.vehicle: VehicleModel = build_model(params, thrusters, timestep)
        self.model = self.vehicle.model
        self.model.opt.integrator = INTEGRATORS[integrator]
        if not mujoco_sensors:
            self.model.opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_SENSOR
        if integrator == "rk4":
            # RK4 integrates the thruster lag u̇ = (u_cmd − u)/T with its own stages; MuJoCo's
            # filterexact would then apply the exact one-step factor to RK4's already-averaged
            # act_dot, a first-order error in the lag (measured: 1e-2 N at 2 ms, halving with
            # the step). The plain filter keeps RK4's order (1e-8 N).
            for k in range(self.model.nu):
                if self.model.actuator_dyntype[k] == mujoco.mjtDyn.mjDYN_FILTEREXACT:
                    self.model.actuator_dyntype[k] = mujoco.mjtDyn.mjDYN_FILTER
        self.data = mujoco.MjData(self.model)
        self._mujoco = mujoco_state(self.model, self.data)  # views: valid while data lives
        self._force = np.empty(6)  # the step loop's work array
        self.current: Current = (
            require_current("current", current) if current is not None else NoCurrent()
        )
        self.compiled = compiled
        self.coefficients = pack_coefficients(self.vehicle)
        self.allocation = allocation_matrix(self.vehicle.configuration_matrix)
        self._steps_taken = 0
        # The reference callback may be asked for the current at half steps (RK4 stages).
        self._current_subdivision = 1 if integrator == "euler" else 2
        self._current_velocity = np.zeros((0, 3))
        self._current_acceleration = np.zeros((0, 3))
        self._ensure_current(1024)
        self.reset(initial_eta)

    # -- state -------------------------------------------------------------------------------
    def reset(self, eta: np.ndarray | None = None, nu: np.ndarray | None = None) -> None:
        """Time 0, pose ``eta`` (6,) [m, rad], body velocity ``nu`` (6,) [m/s, rad/s], no thrust.

        Parameters
        ----------
        eta : np.ndarray or None
            (6,) pose [m, rad]; None: zero.
        nu : np.ndarray or None
            (6,) body velocity over ground [m/s, rad/s]; None: at rest.

        Returns
        -------
        None
        """
        eta = np.zeros(6) if eta is None else _finite_vector("initial_eta", eta, 6)
        nu = np.zeros(6) if nu is None else _finite_vector("nu", nu, 6)
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[0:3] = eta[0:3]
        self.data.qpos[3:7] = quat_wxyz_from_euler(*eta[3:6])
        rotation = _rotation(self.data.qpos[3:7])
        self.data.qvel[0:3] = rotation @ nu[0:3]
        self.data.qvel[3:6] = nu[3:6]
        self._steps_taken = 0
        mujoco.mj_forward(self.model, self.data)

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self.data.time)

    @property
    def timestep(self) -> float:
        """Physics step [s]."""
        return float(self.model.opt.timestep)

    @property
    def steps_taken(self) -> int:
        """Physics steps since the last reset."""
        return self._steps_taken

    @property
    def eta(self) -> np.ndarray:
        """η = [x, y, z (m, W); φ, θ, ψ (rad, ZYX)] of the body origin (the CB)."""
        return np.concatenate([self.data.qpos[0:3], euler_from_quat_wxyz(self.data.qpos[3:7])])

    @property
    def nu(self) -> np.ndarray:
        """ν = [u, v, w (m/s); p, q, r (rad/s)]: body-frame velocity of the origin, over ground."""
        rotation = _rotation(self.data.qpos[3:7])
        return np.concatenate([rotation.T @ self.data.qvel[0:3], self.data.qvel[3:6]])

    @property
    def current_velocity(self) -> np.ndarray:
        """V_c (3,) [m/s] in W at the present step."""
        return self._current_velocity[self._steps_taken * self._current_subdivision].copy()

    @property
    def nu_relative(self) -> np.ndarray:
        """ν_r = ν − [Rᵀ V_c; 0]: body velocity relative to the water [m/s, rad/s]."""
        rotation = _rotation(self.data.qpos[3:7])
        nu = self.nu
        nu[0:3] -= rotation.T @ self.current_velocity
        return nu

    @property
    def thrust_command(self) -> np.ndarray:
        """The eight commands [N] after the thrust limit."""
        return self.data.ctrl.copy()

    @property
    def thrust(self) -> np.ndarray:
        """The eight realized (lagged) thruster forces [N]."""
        return self.data.actuator_force.copy()

    @property
    def wrench_realized(self) -> np.ndarray:
        """Body wrench B·u of the realized thrusts [N, N m]."""
        return self.vehicle.configuration_matrix @ self.data.actuator_force

    # -- inputs ------------------------------------------------------------------------------
    def set_thrusts(self, thrusts: np.ndarray) -> None:
        """Command the eight thrusters [N]; values beyond the limit are clipped to it.

        Parameters
        ----------
        thrusts : np.ndarray
            (8,) thrust commands [N].

        Returns
        -------
        None
        """
        u = _finite_vector("thrusts", thrusts, 8)
        self.data.ctrl[:] = np.clip(u, -self.vehicle.max_thrust, self.vehicle.max_thrust)

    def set_wrench(self, wrench: np.ndarray) -> np.ndarray:
        """Allocate a body wrench (6,) [N, N m] to the thrusters; return the commanded B·u.

        The commanded wrench differs from the request when a thrust limit scales it down, and
        the realized wrench lags it by the thrusters' time constant.

        Parameters
        ----------
        wrench : np.ndarray
            (6,) requested body wrench [N, N m].

        Returns
        -------
        np.ndarray
            (6,) the commanded wrench B·u [N, N m].
        """
        tau = _finite_vector("wrench", wrench, 6)
        u = np.empty(8)
        allocate(tau, self.allocation, self.vehicle.max_thrust, u)
        self.data.ctrl[:] = u
        return self.vehicle.configuration_matrix @ u

    # -- time --------------------------------------------------------------------------------
    def step(self, n_steps: int = 1) -> None:
        """Advance ``n_steps`` physics steps with the present thrust commands (the one step
        loop, ``hydro.stepping.physics_steps``, compiled or as Python).

        Parameters
        ----------
        n_steps : int
            Physics steps (of :attr:`timestep` [s] each).

        Returns
        -------
        None
        """
        n_steps = check.integer("n_steps", n_steps, ge=0)
        self._ensure_current((self._steps_taken + n_steps + 1) * self._current_subdivision)
        if self.compiled:
            physics_steps(
                self._mujoco, self.coefficients, self._current_velocity,
                self._current_acceleration, self._steps_taken, n_steps, self._force,
            )  # fmt: skip
        else:
            self._step_reference(n_steps)
        self._steps_taken += n_steps

    def advance(self, duration: float) -> None:
        """Advance by ``duration`` [s], rounded to whole physics steps.

        Parameters
        ----------
        duration : float
            Simulated time [s], ≥ 0.

        Returns
        -------
        None
        """
        self.step(round(check.nonnegative("duration", duration) / self.timestep))

    # -- internals ---------------------------------------------------------------------------
    def _step_reference(self, n_steps: int) -> None:
        force_function = interpreted(hydro_generalized_force)
        model_pointer = self.model._address
        half = self.timestep / self._current_subdivision
        force = np.empty(6)

        def passive(model: mujoco.MjModel, data: mujoco.MjData) -> None:
            if model._address != model_pointer:
                return
            k = round(data.time / half)
            force_function(
                data.qpos,
                data.qvel,
                self._current_velocity[k],
                self._current_acceleration[k],
                self.coefficients,
                force,
            )
            data.qfrc_passive[0:6] += force

        self.data.qfrc_applied[:] = 0.0
        mujoco.set_mjcb_passive(passive)
        try:
            reference_steps(self.model, self.data)(
                self._mujoco, self.coefficients, self._current_velocity,
                self._current_acceleration, self._steps_taken, n_steps, np.empty(6),
            )  # fmt: skip
        finally:
            mujoco.set_mjcb_passive(None)

    def current_samples(self, n_steps: int) -> tuple[np.ndarray, np.ndarray]:
        """V_c and V̇_c (n_steps, 3) [m/s, m/s²] in W at the starts of steps 0 … n_steps − 1.

        The arrays ``step`` itself reads (one realization serves both), so a closed loop that
        applies the hydrodynamics itself sees the same current as the simulator would.

        Parameters
        ----------
        n_steps : int
            Physics steps.

        Returns
        -------
        tuple[np.ndarray, np.ndarray]
            V_c [m/s] and V̇_c [m/s²], (n_steps, 3) each, in W.

        Raises
        ------
        ValueError
            The integrator is not ``euler`` (the current is then sampled at half steps).
        """
        if self._current_subdivision != 1:
            raise ValueError("current_samples: the current is sampled per step with 'euler' only")
        self._ensure_current(n_steps)
        return self._current_velocity[:n_steps], self._current_acceleration[:n_steps]

    def current_sampler(self) -> CurrentSampler:
        """The current at the starts of steps 0, 1, … in pieces (``hydro.currents``): the
        values ``current_samples`` gives, for a loop that realizes its current chunk by chunk.

        Returns
        -------
        CurrentSampler
            A sampler at this simulator's time step [s].

        Raises
        ------
        ValueError
            The integrator is not ``euler``.
        """
        if self._current_subdivision != 1:
            raise ValueError("current_sampler: the current is sampled per step with 'euler' only")
        return self.current.sampler(self.timestep)

    def _ensure_current(self, n_samples: int) -> None:
        """Realize the current on the grid at least ``n_samples`` long (prefix-consistent)."""
        if n_samples <= self._current_velocity.shape[0]:
            return
        size = max(n_samples, 2 * self._current_velocity.shape[0])
        dt = self.timestep / self._current_subdivision
        velocity, acceleration = self.current.realize(dt, size)
        self._current_velocity = np.ascontiguousarray(velocity)
        self._current_acceleration = np.ascontiguousarray(acceleration)


def helper_argument_types() -> tuple[tuple, tuple]:
    """numba's argument types of the two kernels :meth:`Simulator.reset` calls from Python,
    ``quat_wxyz_from_euler`` (three angles) and ``quat_to_rotation`` (a slice of ``qpos``, R):
    what ``runs.loop.kernel_needs`` checks in numba's cache and compiles ahead of a run.

    Returns
    -------
    tuple[tuple, tuple]
        The numba types of the two kernels' arguments.
    """
    qpos, R = np.zeros(7), np.empty((3, 3))
    return tuple(typeof(angle) for angle in qpos[4:7]), (typeof(qpos[3:7]), typeof(R))


def _rotation(q: np.ndarray) -> np.ndarray:
    R = np.empty((3, 3))
    quat_to_rotation(np.asarray(q, dtype=float), R)
    return R


def _finite_vector(name: str, value: object, length: int) -> np.ndarray:
    """A writable copy of ``length`` finite numbers (the shared rule, common.validation)."""
    return check.vector(name, value, length).copy()

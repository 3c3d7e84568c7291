"""An independent integration of Fossen's equations for ODIN, to check the MuJoCo vehicle against.

Written from Fossen (2011), *Handbook of Marine Craft Hydrodynamics and Motion Control*, with
NumPy and SciPy only: it imports nothing from ``hydro`` (no force kernel, no simulator). It takes
the vehicle's parameters as plain numbers (``ReferenceParams.from_vehicle`` reads them off a
``hydro.model.VehicleModel`` by attribute), so the two models share numbers, not code.

State x = [p (3, world W, z up); q (4, w-x-y-z, body B to W); ν (6, body); u (8, thrusts)]:

    ṗ = R(q) v,   q̇ = ½ q ⊗ [0, ω]
    M_RB ν̇ + C_RB(ν) ν + M_A ν̇_r + C_A(ν_r) ν_r + D(ν_r) ν_r + g(η) = B u + τ_FK
    ν_r = ν − [Rᵀ V_c; 0],   ν̇_r = ν̇ − [−ω × Rᵀ V_c + Rᵀ V̇_c; 0]
    u̇ = (clip(u_cmd, ±u_max) − u) / T

- M_RB about the origin (the CB) with the CG offset r_g (Eq. 3.44); C_RB(ν) (Eq. 3.60);
- M_A = diag(a, a, a, A_p, A_q, A_r), C_A(ν_r) for a diagonal M_A (Eq. 6.43);
- D(ν_r) ν_r: linear D_l ν_r per axis; quadratic on the translation D_q ‖v_r‖ v_r, the drag
  of a sphere along the relative velocity v_r = ν_r[0:3] (or, for a non-spherical hull, per
  axis, D_q |v_r,i| v_r,i, Eq. 6.59); quadratic on the rotation per axis, D_q |ω_i| ω_i;
- g(η) = −[f_W + f_B; r_g × f_W + r_b × f_B], f_W = Rᵀ [0, 0, −m g], f_B = Rᵀ [0, 0, ρ g V]
  (Eq. 4.6 written for a z-up world frame);
- τ_FK = [ρ V Rᵀ V̇_c; 0], the Froude–Krylov force of an accelerating uniform current (Eq. 8.62
  with the added-mass part moved into M_A ν̇_r).

Thrust commands are held constant over a control period (a zero-order hold, as a controller
holds them, and as MuJoCo holds ``ctrl`` over a step): ``simulate`` restarts ``solve_ivp`` at
every control instant, so the reference and MuJoCo see exactly the same input signal whenever
the control period is a whole number of physics steps. The thruster lag is then linear with a
constant input, which MuJoCo's ``dyntype="filterexact"`` integrates exactly.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from scipy.integrate import solve_ivp

RTOL = 1e-10
ATOL = 1e-12


def skew(v: np.ndarray) -> np.ndarray:
    """S(v), with S(v) w = v × w (Fossen Eq. 2.10)."""
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _blocks(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The 6x6 matrix [[a, b], [c, d]] of four 3x3 blocks."""
    out = np.empty((6, 6))
    out[:3, :3] = a
    out[:3, 3:] = b
    out[3:, :3] = c
    out[3:, 3:] = d
    return out


def rotation_from_quat(q: np.ndarray) -> np.ndarray:
    """R (body to world) of a unit quaternion q = [w, x, y, z] (Fossen Eq. 2.72)."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def quat_from_euler_zyx(phi: float, theta: float, psi: float) -> np.ndarray:
    """q = [w, x, y, z] of R = Rz(ψ) Ry(θ) Rx(φ), as the product of the three axis rotations."""
    qx = np.array([math.cos(phi / 2), math.sin(phi / 2), 0.0, 0.0])
    qy = np.array([math.cos(theta / 2), 0.0, math.sin(theta / 2), 0.0])
    qz = np.array([math.cos(psi / 2), 0.0, 0.0, math.sin(psi / 2)])
    return quat_multiply(quat_multiply(qz, qy), qx)


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b of two 3-vectors (``np.cross`` is slow on tiny arrays)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a ⊗ b of w-x-y-z quaternions."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def attitude_error_deg(q_a: np.ndarray, q_b: np.ndarray) -> float:
    """Angle [deg] of the rotation q_a⁻¹ ⊗ q_b between two attitudes (w-x-y-z quaternions).

    2·atan2(|vector part|, |scalar part|): exact near zero, where acos(q_a · q_b) loses half the
    digits (a floor of about 2e-6 deg).
    """
    q_a = np.asarray(q_a, dtype=float) / np.linalg.norm(q_a)
    q_b = np.asarray(q_b, dtype=float) / np.linalg.norm(q_b)
    conj = np.array([q_a[0], -q_a[1], -q_a[2], -q_a[3]])
    d = quat_multiply(conj, q_b)
    return math.degrees(2.0 * math.atan2(float(np.linalg.norm(d[1:])), abs(float(d[0]))))


@dataclass(frozen=True)
class ReferenceParams:
    """Numbers of the vehicle (SI units, body frame, origin at the CB).

    mass m [kg]; r_g, r_b (3,) CG and CB [m]; inertia_origin (3, 3) rigid-body inertia about the
    origin [kg m^2]; added_mass a [kg]; added_inertia (3,) [kg m^2]; volume V [m^3]; density ρ
    [kg/m^3]; gravity g [m/s^2]; damping_linear, damping_quadratic (6,); B (6, 8) thruster
    configuration matrix; time_constant, max_thrust (8,) [s, N]; froude_krylov;
    isotropic_drag: the translational quadratic drag is D_q ‖v_r‖ v_r (True) or per axis.
    """

    mass: float
    r_g: np.ndarray
    r_b: np.ndarray
    inertia_origin: np.ndarray
    added_mass: float
    added_inertia: np.ndarray
    volume: float
    density: float
    gravity: float
    damping_linear: np.ndarray
    damping_quadratic: np.ndarray
    B: np.ndarray
    time_constant: np.ndarray
    max_thrust: np.ndarray
    froude_krylov: bool
    isotropic_drag: bool

    @classmethod
    def from_vehicle(cls, vehicle: object) -> ReferenceParams:
        """Copy the numbers off a ``hydro.model.VehicleModel`` (read by attribute)."""
        v = vehicle
        p = v.params  # type: ignore[attr-defined]
        return cls(
            mass=float(v.mass),  # type: ignore[attr-defined]
            r_g=np.array(v.center_of_gravity, dtype=float),  # type: ignore[attr-defined]
            r_b=np.array(v.center_of_buoyancy, dtype=float),  # type: ignore[attr-defined]
            inertia_origin=np.array(v.inertia_origin, dtype=float),  # type: ignore[attr-defined]
            added_mass=float(v.added_mass),  # type: ignore[attr-defined]
            added_inertia=np.array(v.added_inertia, dtype=float),  # type: ignore[attr-defined]
            volume=float(v.volume),  # type: ignore[attr-defined]
            density=float(p.water_density),
            gravity=float(v.gravity),  # type: ignore[attr-defined]
            damping_linear=np.array(p.damping_linear, dtype=float),
            damping_quadratic=np.array(p.damping_quadratic, dtype=float),
            B=np.array(v.configuration_matrix, dtype=float),  # type: ignore[attr-defined]
            time_constant=np.array(v.time_constant, dtype=float),  # type: ignore[attr-defined]
            max_thrust=np.array(v.max_thrust, dtype=float),  # type: ignore[attr-defined]
            froude_krylov=bool(p.froude_krylov),
            isotropic_drag={"isotropic": True, "per_axis": False}[p.quadratic_drag],
        )

    @property
    def weight(self) -> float:
        """W = m g [N]."""
        return self.mass * self.gravity

    @property
    def buoyancy(self) -> float:
        """B = ρ g V [N]."""
        return self.density * self.gravity * self.volume

    @cached_property
    def M_RB(self) -> np.ndarray:
        """Rigid-body mass matrix about the origin (Fossen Eq. 3.44)."""
        m, S = self.mass, skew(self.r_g)
        return _blocks(m * np.eye(3), -m * S, m * S, self.inertia_origin)

    @cached_property
    def M_A(self) -> np.ndarray:
        """Added mass matrix diag(a, a, a, A_p, A_q, A_r)."""
        return np.diag(np.concatenate([np.full(3, self.added_mass), self.added_inertia]))

    @cached_property
    def M_inv(self) -> np.ndarray:
        """(M_RB + M_A)⁻¹."""
        return np.linalg.inv(self.M_RB + self.M_A)


def C_RB(params: ReferenceParams, nu: np.ndarray) -> np.ndarray:
    """Rigid-body Coriolis–centripetal matrix, linear-velocity-independent form (Eq. 3.60)."""
    m, Sg = params.mass, skew(params.r_g)
    S_w = skew(nu[3:])
    return _blocks(m * S_w, -m * S_w @ Sg, m * Sg @ S_w, -skew(params.inertia_origin @ nu[3:]))


def C_A(params: ReferenceParams, nu_r: np.ndarray) -> np.ndarray:
    """Added-mass Coriolis–centripetal matrix of a diagonal M_A (Fossen Eq. 6.43)."""
    MA = params.M_A
    S1 = skew(MA[:3, :3] @ nu_r[:3])
    S2 = skew(MA[3:, 3:] @ nu_r[3:])
    return _blocks(np.zeros((3, 3)), -S1, -S1, -S2)


def damping(params: ReferenceParams, nu_r: np.ndarray) -> np.ndarray:
    """D(ν_r) ν_r [N, N m]: D_l ν_r + [D_q,1:3 ‖v_r‖ v_r; D_q,4:6 |ω| ω] for a sphere.

    Translation: a sphere's drag ½ ρ C_d A ‖v_r‖ v_r points along the relative velocity v_r,
    whatever the body axes; with ``isotropic_drag`` false it is Fossen's per-axis
    D_q,i |v_r,i| v_r,i (Eq. 6.59). Rotation: per axis in both.
    """
    nu_r = np.asarray(nu_r, dtype=float)
    quadratic = params.damping_quadratic * np.abs(nu_r) * nu_r
    if params.isotropic_drag:
        quadratic[:3] = params.damping_quadratic[:3] * math.hypot(*nu_r[:3]) * nu_r[:3]
    return params.damping_linear * nu_r + quadratic


def restoring(params: ReferenceParams, R: np.ndarray) -> np.ndarray:
    """g(η) = −[f_W + f_B; r_g × f_W + r_b × f_B] in B, z-up world (Fossen Eq. 4.6)."""
    f_W = R.T @ np.array([0.0, 0.0, -params.weight])
    f_B = R.T @ np.array([0.0, 0.0, params.buoyancy])
    return -np.concatenate([f_W + f_B, cross(params.r_g, f_W) + cross(params.r_b, f_B)])


@dataclass(frozen=True)
class ReferenceCurrent:
    """V_c(t) = mean + amplitude · sin(2π f t + phase) in W [m/s]; constant if amplitude is 0."""

    mean: tuple[float, float, float] = (0.0, 0.0, 0.0)
    amplitude: tuple[float, float, float] = (0.0, 0.0, 0.0)
    frequency_hz: float = 0.0
    phase_rad: float = 0.0

    def velocity(self, t: float) -> np.ndarray:
        w = 2.0 * math.pi * self.frequency_hz
        return np.asarray(self.mean) + math.sin(w * t + self.phase_rad) * np.asarray(self.amplitude)

    def acceleration(self, t: float) -> np.ndarray:
        w = 2.0 * math.pi * self.frequency_hz
        return w * math.cos(w * t + self.phase_rad) * np.asarray(self.amplitude)


def rhs(
    t: float,
    x: np.ndarray,
    params: ReferenceParams,
    current: ReferenceCurrent,
    u_cmd: np.ndarray,
) -> np.ndarray:
    """ẋ of the state x = [p, q, ν, u] (see the module docstring)."""
    q = x[3:7] / np.linalg.norm(x[3:7])
    nu = x[7:13]
    u = x[13:21]
    R = rotation_from_quat(q)
    omega = nu[3:]
    Vc_body = R.T @ current.velocity(t)
    dVc_body = R.T @ current.acceleration(t)
    nu_r = nu.copy()
    nu_r[:3] -= Vc_body
    # ν̇_r = ν̇ − [d/dt (Rᵀ V_c); 0], d/dt (Rᵀ V_c) = −ω × Rᵀ V_c + Rᵀ V̇_c (since Ṙ = R S(ω))
    current_rate = np.zeros(6)
    current_rate[:3] = dVc_body - cross(omega, Vc_body)
    tau = params.B @ u
    if params.froude_krylov:
        tau[:3] += params.density * params.volume * dVc_body
    rhs_nu = (
        tau
        - C_RB(params, nu) @ nu
        - C_A(params, nu_r) @ nu_r
        - damping(params, nu_r)
        - restoring(params, R)
        + params.M_A @ current_rate
    )
    u_target = np.clip(u_cmd, -params.max_thrust, params.max_thrust)
    x_dot = np.empty(21)
    x_dot[0:3] = R @ nu[:3]
    x_dot[3:7] = 0.5 * quat_multiply(q, np.array([0.0, omega[0], omega[1], omega[2]]))
    x_dot[7:13] = params.M_inv @ rhs_nu  # (M_RB + M_A) ν̇ = ...
    x_dot[13:21] = (u_target - u) / params.time_constant
    return x_dot


def initial_state(eta: np.ndarray, nu: np.ndarray, thrusts: np.ndarray | None = None) -> np.ndarray:
    """x0 from a pose η (6,) [m, rad, ZYX], a body velocity ν (6,) and thrusts u (8,) [N]."""
    u = np.zeros(8) if thrusts is None else np.asarray(thrusts, dtype=float)
    return np.concatenate(
        [np.asarray(eta[:3], float), quat_from_euler_zyx(*eta[3:]), np.asarray(nu, float), u]
    )


@dataclass(frozen=True)
class Trajectory:
    """States (n + 1, 21) at the control instants ``times`` (n + 1,) [s]."""

    times: np.ndarray
    states: np.ndarray

    @property
    def positions(self) -> np.ndarray:
        return self.states[:, 0:3]

    @property
    def quaternions(self) -> np.ndarray:
        return self.states[:, 3:7]


def simulate(
    params: ReferenceParams,
    command: Callable[[float], np.ndarray],
    current: ReferenceCurrent,
    x0: np.ndarray,
    control_period: float,
    n_periods: int,
) -> Trajectory:
    """Integrate with the thrust command ``command(t_k)`` held over each control period.

    ``solve_ivp`` (DOP853, rtol 1e-10, atol 1e-12) restarts at every t_k = k · control_period,
    where the quaternion is renormalized.
    """
    x = np.array(x0, dtype=float)
    states = np.empty((n_periods + 1, x.size))
    states[0] = x
    for k in range(n_periods):
        t0, t1 = k * control_period, (k + 1) * control_period
        u_cmd = np.asarray(command(t0), dtype=float)
        sol = solve_ivp(
            rhs,
            (t0, t1),
            x,
            method="DOP853",
            rtol=RTOL,
            atol=ATOL,
            args=(params, current, u_cmd),
        )
        if not sol.success:
            raise RuntimeError(f"reference integration failed at t = {t0} s: {sol.message}")
        x = sol.y[:, -1].copy()
        x[3:7] /= np.linalg.norm(x[3:7])
        states[k + 1] = x
    return Trajectory(np.arange(n_periods + 1) * control_period, states)


def mechanical_energy(
    params: ReferenceParams, p: np.ndarray, q: np.ndarray, nu: np.ndarray
) -> float:
    """½ νᵀ (M_RB + M_A) ν + m g z_G − ρ g V z_B [J], still water, z-up world."""
    R = rotation_from_quat(np.asarray(q, dtype=float))
    nu = np.asarray(nu, dtype=float)
    kinetic = 0.5 * nu @ (params.M_RB + params.M_A) @ nu
    z_g = p[2] + (R @ params.r_g)[2]
    z_b = p[2] + (R @ params.r_b)[2]
    return float(kinetic + params.weight * z_g - params.buoyancy * z_b)


# -- the scripted thrusts of the comparison ---------------------------------------------------

CONTROL_PERIOD_S = 0.02
"""Hold time of the scripted commands [s]: a whole number of steps at 2, 1 and 0.5 ms."""

# Per thruster k: u_k(t) = bias_k + Σ_j amp_kj sin(2π f_kj t + phase_kj) [N]. Horizontal
# thrusters 1–4 carry a surge bias (about 11 N forward) and sines that give sway and yaw;
# vertical ones 5–8 sines that give heave, roll and pitch of several degrees.
_BIAS = np.array([-4.0, -4.0, 4.0, 4.0, 0.0, 0.0, 0.0, 0.0])
_AMP = np.array(
    [
        [3.0, 1.5],
        [2.5, 2.0],
        [3.5, 1.0],
        [2.0, 2.5],
        [6.0, 3.0],
        [5.0, 4.0],
        [7.0, 2.0],
        [4.0, 5.0],
    ]
)
_FREQ_HZ = np.array(
    [
        [0.11, 0.37],
        [0.13, 0.29],
        [0.17, 0.41],
        [0.07, 0.23],
        [0.19, 0.31],
        [0.09, 0.43],
        [0.15, 0.27],
        [0.21, 0.33],
    ]
)
_PHASE = np.array(
    [
        [0.0, 1.0],
        [0.5, 2.0],
        [1.0, 0.3],
        [1.5, 2.5],
        [2.0, 0.7],
        [2.5, 1.9],
        [3.0, 0.1],
        [0.2, 1.2],
    ]
)


def scripted_thrusts(t: float) -> np.ndarray:
    """The eight scripted thrust commands [N] at time t [s] (smooth sums of sines)."""
    return _BIAS + np.sum(_AMP * np.sin(2.0 * np.pi * _FREQ_HZ * t + _PHASE), axis=1)


INITIAL_ETA = np.array([0.0, 1.0, 0.0, 0.04, -0.03, 0.3])
"""Initial pose [m, rad] of the comparison: the paper's start point, slightly tilted."""

INITIAL_NU = np.array([0.05, -0.02, 0.01, 0.02, -0.01, 0.05])
"""Initial body velocity [m/s, rad/s] of the comparison."""

CONSTANT_CURRENT = ReferenceCurrent(mean=(0.15, -0.1, 0.05))
"""Constant current of the comparison [m/s]."""

SINE_CURRENT = ReferenceCurrent(
    mean=(0.05, 0.0, 0.0), amplitude=(0.1, -0.08, 0.05), frequency_hz=0.2, phase_rad=0.4
)
"""Sinusoidal current of the comparison [m/s, Hz, rad]: V̇_c up to 0.13 m/s^2."""


def drive(sim: object, command: Callable[[float], np.ndarray], n_periods: int) -> np.ndarray:
    """Run a ``hydro.simulator.Simulator``-like object with the held commands.

    Returns the free-joint ``qpos`` (n_periods + 1, 7) at the control instants. The simulator's
    time step must divide ``CONTROL_PERIOD_S``.
    """
    dt = sim.timestep  # type: ignore[attr-defined]
    steps = round(CONTROL_PERIOD_S / dt)
    if abs(steps * dt - CONTROL_PERIOD_S) > 1e-12:
        raise ValueError(f"timestep {dt} s does not divide the control period")
    qpos = np.empty((n_periods + 1, 7))
    qpos[0] = sim.data.qpos[:7]  # type: ignore[attr-defined]
    for k in range(n_periods):
        sim.set_thrusts(command(k * CONTROL_PERIOD_S))  # type: ignore[attr-defined]
        sim.step(steps)  # type: ignore[attr-defined]
        qpos[k + 1] = sim.data.qpos[:7]  # type: ignore[attr-defined]
    return qpos


def trajectory_errors(qpos: np.ndarray, reference: Trajectory) -> tuple[np.ndarray, np.ndarray]:
    """Position error [m] and attitude error [deg] at each control instant."""
    position = np.linalg.norm(qpos[:, :3] - reference.positions, axis=1)
    attitude = np.array(
        [attitude_error_deg(a, b) for a, b in zip(qpos[:, 3:7], reference.quaternions, strict=True)]
    )
    return position, attitude

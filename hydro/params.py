"""Hydrodynamic and hydrostatic parameters of ODIN, in one typed, validated, frozen object.

The rigid-body facts (dry mass, inertia, centre of gravity, thruster geometry, limits and lag)
live in ``assets/odin.xml`` and are read from the compiled model; the water's effect on the
vehicle lives here. Every default is derived in ``assets/README.md`` or marked there as an
assumption; each number is defined once, in this file.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from odin_sim.common import validation as check

WATER_DENSITY_KG_M3 = 1025.0
"""Sea water density [kg/m^3] (standard value at 35 PSU, ~15 °C)."""

HULL_RADIUS_M = 0.315
"""Radius of the hydrodynamic hull [m]: half of the paper's 0.63 m horizontal diameter."""

SPHERE_DRAG_COEFFICIENT = 0.5
"""Drag coefficient of the hull with its pods [-] (assumption: smooth sphere 0.47 at
subcritical Reynolds number, rounded up for the pods)."""


HULL_QUADRATIC_DRAG = (
    0.5 * WATER_DENSITY_KG_M3 * SPHERE_DRAG_COEFFICIENT * math.pi * HULL_RADIUS_M**2
)
"""Translational quadratic damping ½ ρ C_d π r² = 79.9 [N s^2/m^2] at the default density."""

POD_QUADRATIC_ROTATIONAL_DRAG = 3.0
"""Rotational quadratic damping [N m s^2/rad^2] (assumption: eight pods of ~0.014 m^2 side
area, C_d ≈ 1, at 0.40 m: 8 · ½ ρ C_d A R^3 ≈ 3.7 about z, less about x and y)."""

QUADRATIC_DRAG_FORMS = ("isotropic", "per_axis")
"""Forms of the translational quadratic drag: "isotropic", −D_q ‖v_r‖ v_r (a sphere: along the
relative velocity), or "per_axis", −D_q |v_r,i| v_r,i on each body axis (Fossen's diagonal
form, for a hull whose drag depends on the direction)."""


@dataclass(frozen=True)
class HydroParams:
    """Water, hull and damping parameters (SI units).

    Attributes
    ----------
    water_density : ρ [kg/m^3]
    net_buoyancy : buoyancy minus weight [N]; 0 is neutral trim. The trim ballast is set so
        that this holds (see ``hydro.model.build_model``).
    added_mass_linear : translational added mass a [kg]; ``None`` derives it from potential flow
        around a sphere, a = ½ ρ V, with V the hull mesh's displaced volume.
    added_inertia_rotational : (3,) rotational added inertia [kg m^2] about the body axes
        (assumption: the thruster pods' added mass at their lever arm).
    damping_linear : (6,) linear damping D_l [N s/m, N m s/rad], acting on the velocity relative
        to the water (assumption: small skin-friction and appendage term).
    damping_quadratic : (6,) quadratic damping D_q [N s^2/m^2, N m s^2/rad^2]; translational
        default ½ ρ C_d π r² (sphere drag), rotational an assumption for the pods.
    quadratic_drag : form of the translational quadratic drag, one of ``QUADRATIC_DRAG_FORMS``:
        "isotropic" (default), F_i = −D_q,i ‖v_r‖ v_r,i, antiparallel to v_r when the three
        D_q,i are equal (a sphere); "per_axis", F_i = −D_q,i |v_r,i| v_r,i. The rotational
        quadratic damping is per axis in both.
    froude_krylov : include the Froude–Krylov force ρ V V̇_c of an accelerating current.
    """

    water_density: float = WATER_DENSITY_KG_M3
    net_buoyancy: float = 0.0
    added_mass_linear: float | None = None
    added_inertia_rotational: tuple[float, float, float] = (1.0, 1.0, 1.0)
    damping_linear: tuple[float, ...] = (5.0, 5.0, 5.0, 1.0, 1.0, 1.0)
    damping_quadratic: tuple[float, ...] = (
        *(HULL_QUADRATIC_DRAG,) * 3,
        *(POD_QUADRATIC_ROTATIONAL_DRAG,) * 3,
    )
    quadratic_drag: str = "isotropic"
    froude_krylov: bool = True

    def __post_init__(self) -> None:
        check.positive("water_density", self.water_density)
        check.real("net_buoyancy", self.net_buoyancy)
        if self.added_mass_linear is not None:
            check.nonnegative("added_mass_linear", self.added_mass_linear)
        check.vector("added_inertia_rotational", self.added_inertia_rotational, 3, ge=0.0)
        check.vector("damping_linear", self.damping_linear, 6, ge=0.0)
        check.vector("damping_quadratic", self.damping_quadratic, 6, ge=0.0)
        check.boolean("froude_krylov", self.froude_krylov)
        check.choice("quadratic_drag", self.quadratic_drag, QUADRATIC_DRAG_FORMS)

    def replace(self, **changes: object) -> HydroParams:
        """A copy with some fields changed (validated like a new object).

        Parameters
        ----------
        **changes : object
            New values by field name, in the fields' units (e.g. ``net_buoyancy=2.0`` [N]).

        Returns
        -------
        HydroParams
            The copy.

        Raises
        ------
        ValueError
            For an unknown field name, or a value its rule refuses.
        """
        values = {f.name: getattr(self, f.name) for f in fields(self)}
        unknown = set(changes) - set(values)
        if unknown:
            raise ValueError(f"unknown hydro parameter(s): {', '.join(sorted(unknown))}")
        values.update(changes)
        return HydroParams(**values)  # type: ignore[arg-type]

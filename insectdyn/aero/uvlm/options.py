"""Options of the UVLM (:class:`UVLMOptions`); the method is described in
:mod:`insectdyn.aero.uvlm`."""

from __future__ import annotations

import math
from dataclasses import dataclass

from insectdyn.errors import ParameterError
from insectdyn.validation import (
    require_bool,
    require_choice,
    require_finite_array,
    require_positive,
    require_range,
)

__all__ = ["CORE_PROFILES", "LOAD_METHODS", "UVLMOptions", "WAKE_PRECISIONS"]

#: Velocity profiles of a vortex core (:attr:`UVLMOptions.core_profile`).
CORE_PROFILES = ("vatistas2", "scully")
#: Load formulations (:attr:`UVLMOptions.load_method`).
LOAD_METHODS = ("bernoulli", "kutta_joukowski")
#: Floating-point precisions of the wake's self-convection (:attr:`UVLMOptions.wake_precision`).
WAKE_PRECISIONS = ("double", "single")


@dataclass
class UVLMOptions:
    """Options of the UVLM (SI units).

    Attributes:
        rho: air density (kg/m^3), > 0.
        nu: kinematic viscosity (m^2/s) for the core growth, > 0.
        free_wake: True: wake vertices move with the local flow; False: with
            ``freestream + prescribed_wake_velocity`` only.
        prescribed_wake_velocity: uniform extra wake velocity (m/s, inertial) used when
            ``free_wake`` is False (e.g. a momentum-theory downwash in hover).
        wake_core_fraction: initial wake core radius r0 / mean panel chord, in (0, 1].
        bound_core_fraction: bound-ring core / mean panel chord, in (0, wake_core_fraction];
            a numerical guard only (its effect on the influence matrix is < 1e-10).
        wake_smoothing_fraction: desingularisation of the wake's self-induced motion (Krasny
            1986): when the velocity is evaluated at wake vertices every segment's core is at
            least ``delta = wake_smoothing_fraction x mean chord`` (area / span), in [0, 2];
            the physical core above is kept for the wake's influence on the wing.  Without it
            a hovering wing's wake is chaotic (:mod:`insectdyn.aero.uvlm`).
        lamb_oseen_a: a_L of the Lamb--Oseen core growth r_c^2 = r0^2 + 4 a_L delta nu t.
        squire_a1: Squire's coefficient a_1 in delta = 1 + a_1 |Gamma| / nu, in [0, 1e-2].
        lev_suction: False: the leading-edge suction acts in the wing plane (attached flow);
            True: Polhamus' analogy, the suction rotated normal to the wing (see
            :func:`_panel_loads`).
        wake_max_age: drop wake rings older than this (s); None keeps the whole wake.  The
            far-wake treatment: with it the cost per step stays flat.
        shed_offset_fraction: the shedding line (trailing leg of the trailing-edge rings, where
            the newest wake row starts) lies ``f (V_inf - v_TE) dt`` behind the trailing edge,
            in [0, 1]; K&P sec. 13.8 place the latest shed vortex at 0.2-0.3 of the distance
            travelled in one step.  With f = 0.25 and a step of one panel chord this is the
            lattice's quarter-panel ring; unlike a fixed quarter panel it converges as dt -> 0.
        min_shed_ratio, max_shed_ratio: allowed range of the trailing-edge displacement per
            step in mean panel chords (:mod:`insectdyn.aero.uvlm`).
        max_induced_speed_ratio: a wake vertex faster than this times the fastest panel speed
            relative to the air so far in the run is a blow-up (a rejected step,
            :class:`~insectdyn.errors.StepRejected`).
        core_profile: velocity profile of every vortex core: "vatistas2" (default,
            ``h^2 / sqrt(h^4 + rc^4)``, Vatistas, Kozel & Mih 1991, close to Lamb--Oseen) or
            "scully" (``h^2 / (h^2 + rc^2)``, Vatistas n = 1, the profile of Ptera Software's
            kernel, Nguyen et al. 2016), ``h`` the distance from the vortex line.
        load_method: "bernoulli" (default): the pressure jump of the unsteady Bernoulli
            equation (K&P eq. 13.37) plus the leading-edge suction, :func:`_panel_loads`;
            "kutta_joukowski": the force on every bound vortex leg, ``rho Gamma_leg V x l``,
            plus the ``dGamma/dt`` term (Simpson, Palacios & Murua 2013; the form of Ptera
            Software), :func:`_leg_loads`.  Both give the same normal force; the leg form also
            gives in-plane forces (induced drag, suction, spanwise), see
            docs/validation/uvlm.md.  Requires ``lev_suction=False``.
        cross_core_fraction: core radius floor / mean panel chord (of the inducing lattice)
            for everything a lattice sees of *other* lattices and of the mirror images (their
            bound rings and wakes, first wake row included), in [0, 2]; 0 (default): seen like
            its own.  For wings whose kinematics make them pass through each other or through
            the symmetry plane (the hawkmoth's root lobe at the dorsal reversal), which the
            lattice cannot represent: without it the circulation spikes when a collocation
            point meets an image leg (docs/validation/uvlm.md, sec. 7).  Not for wings whose
            root lies on the symmetry plane: there the image root leg must cancel the own one.
        wake_precision: "double" (default) or "single": the velocity that convects the free
            wake (every sheet at every wake vertex, the solver's largest cost) summed leg by
            leg in float32 (the vertex positions, the sum over sheets and everything else in
            float64); 1.7x faster kernel, velocities within ~1e-6 relative
            (docs/validation/uvlm.md).  The wing's influence coefficients, its wake-induced
            normal-wash and the loads stay in double precision.
    """

    rho: float = 1.225
    nu: float = 1.5e-5
    free_wake: bool = True
    prescribed_wake_velocity: tuple[float, float, float] = (0.0, 0.0, 0.0)
    wake_core_fraction: float = 0.1
    bound_core_fraction: float = 1e-6
    wake_smoothing_fraction: float = 0.5
    lamb_oseen_a: float = 1.25643
    squire_a1: float = 1e-4
    lev_suction: bool = False
    wake_max_age: float | None = None
    shed_offset_fraction: float = 0.25
    min_shed_ratio: float = 0.02
    max_shed_ratio: float = 10.0
    max_induced_speed_ratio: float = 1e3
    core_profile: str = "vatistas2"
    load_method: str = "bernoulli"
    cross_core_fraction: float = 0.0
    wake_precision: str = "double"

    def __post_init__(self) -> None:
        def field(name: str) -> str:
            return f"UVLMOptions.{name}"

        require_positive(field("rho"), self.rho, "kg/m^3")
        require_positive(field("nu"), self.nu, "m^2/s")
        require_range(field("wake_core_fraction"), self.wake_core_fraction, 0.0, 1.0,
                      lo_open=True)
        require_range(field("bound_core_fraction"), self.bound_core_fraction, 0.0,
                      float(self.wake_core_fraction), lo_open=True)
        require_positive(field("lamb_oseen_a"), self.lamb_oseen_a)
        require_positive(field("min_shed_ratio"), self.min_shed_ratio)
        require_positive(field("max_shed_ratio"), self.max_shed_ratio)
        if self.min_shed_ratio >= self.max_shed_ratio:
            raise ParameterError(
                f"UVLMOptions.min_shed_ratio ({self.min_shed_ratio}) must be < max_shed_ratio "
                f"({self.max_shed_ratio})"
            )
        require_range(field("wake_smoothing_fraction"), self.wake_smoothing_fraction, 0.0, 2.0)
        require_range(field("shed_offset_fraction"), self.shed_offset_fraction, 0.0, 1.0)
        require_range(field("cross_core_fraction"), self.cross_core_fraction, 0.0, 2.0)
        require_range(field("squire_a1"), self.squire_a1, 0.0, 1e-2)
        require_range(field("max_induced_speed_ratio"), self.max_induced_speed_ratio, 1.0,
                      math.inf, lo_open=True)
        if self.wake_max_age is not None:
            require_positive(field("wake_max_age"), self.wake_max_age, "s")
        require_finite_array(field("prescribed_wake_velocity"), self.prescribed_wake_velocity,
                             (3,), "m/s")
        require_choice(field("core_profile"), self.core_profile, CORE_PROFILES)
        require_bool(field("free_wake"), self.free_wake)
        require_bool(field("lev_suction"), self.lev_suction)
        require_choice(field("load_method"), self.load_method, LOAD_METHODS)
        require_choice(field("wake_precision"), self.wake_precision, WAKE_PRECISIONS)
        if self.load_method == "kutta_joukowski" and self.lev_suction:
            raise ParameterError(
                "UVLMOptions.lev_suction must be False with load_method='kutta_joukowski': the "
                "leg forces already contain the leading-edge suction, in the wing plane, and "
                "do not isolate it for the suction analogy"
            )

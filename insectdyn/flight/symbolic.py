"""The longitudinal flight of the insect as CasADi functions (one owner of the symbolic graph).

Symmetric wings keep the motion in the x–z plane, so the state is planar, in Pinocchio's
conventions: ``s = (p_x, p_z, v_x, v_z, ω_y, ψ)``, the position in G followed by the fields of a
:class:`~insectdyn.dynamics.state.PlanarState` (body-local v_x, v_z, ω_y and ψ the rotation about
+y_G, nose-up pitch Θ = −ψ). The body's acceleration comes from the CasADi twin of the
Pinocchio tree (:class:`~insectdyn.dynamics.casadi_twin.CasadiTree`), the wings' loads from the
aerodynamic model's CasADi form (:meth:`~insectdyn.aero.base.AeroModel.casadi_wrenches`).
A model with a body added mass (:meth:`AeroModel.added_mass_b`, ``"qs+body"``) has M_A added
to the body's composite inertia, as :func:`~insectdyn.dynamics.multibody.hybrid_dynamics` does.

One wingbeat is integrated with classical RK4 over the phase τ ∈ [0, 1] (t = τ/f), so the
frequency f may be an unknown; a quadrature state accumulates ∫ψ dt for the mean pitch.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np

from insectdyn.aero.base import AeroModel
from insectdyn.dynamics.casadi_twin import CasadiTree
from insectdyn.dynamics.state import PlanarState
from insectdyn.errors import ParameterError
from insectdyn.kinematics.wing import WingKinematics
from insectdyn.model.urdf import InsectModel

PSI = 5  # index of ψ in the state s


def planar(s) -> PlanarState:
    """The :class:`PlanarState` part of a state ``s``."""
    return PlanarState(s[2], s[3], s[4], s[PSI])


def state(px, pz, x: PlanarState):
    """The state ``s`` from a position (x, z) in G and a :class:`PlanarState`."""
    return ca.vertcat(px, pz, *x)


def _full_state(model: InsectModel, kin: WingKinematics, t, s, params):
    """Full q, v and wing q̈ (CasADi) from the planar state and the trim parameters."""
    f, phi_mean, alpha_mean = params[0], params[1], params[2]
    motion = kin.evaluate(t, xp=ca, frequency=f, phi_mean=phi_mean, alpha_mean=alpha_mean)
    nj = model.pin_model.nv - 6
    qj, vj, aj = [0] * nj, [0] * nj, [0] * nj
    for key, iv in model.wing_v_index.items():
        qj[iv - 6], vj[iv - 6], aj[iv - 6] = motion.q[key], motion.qd[key], motion.qdd[key]
    x = planar(s)
    q = ca.vertcat(s[0], 0, s[1], *x.quaternion(ca), *qj)
    v = ca.vertcat(x.vx, 0, x.vz, 0, x.omega_y, 0, *vj)
    return q, v, ca.vertcat(*aj)


def body_wrench_terms(model: InsectModel, tree: CasadiTree, aero: AeroModel | None, q, v,
                      qdd_j):
    """External wrenches (njoints × 6) of the model's CasADi form, and the aero wrench on the body
    frame."""
    fext = ca.SX.zeros(model.pin_model.njoints, 6) if isinstance(q, ca.SX) else \
        ca.MX.zeros(model.pin_model.njoints, 6)
    body = ca.DM.zeros(6)
    if aero is None:
        return fext, body
    a = ca.vertcat(ca.DM.zeros(6), qdd_j)
    placements, vel, acc = tree.forward(q, v, a, gravity=False)
    for jid, (f, m) in aero.casadi_wrenches(vel, acc).items():
        fext[jid, 0:3] = f.T
        fext[jid, 3:6] = m.T
        fb, mb = tree.placement_in_body(placements, jid).act_force(f, m)
        body = body + ca.vertcat(fb, mb)
    return fext, body


@dataclass
class WingbeatMap:
    """CasADi functions of one wingbeat for a model, kinematics shape and aero model.

    - ``rhs(s, tau, p) -> ds/dt`` with p = (f, φ̄, ᾱ);
    - ``wingbeat(s0, p) -> s(T), ∫ψ dt`` (RK4, ``n_steps`` steps);
    - ``tethered(vel_g, omega_y, psi, p) -> mean body-frame aero wrench and mean hold wrench``
      over one wingbeat (body moving at constant ground velocity ``vel_g`` = (v_x, v_z), pitch rate
      ``omega_y``, attitude ψ), built at its first use (from ``tree`` and ``gravity``): a
      periodic trim or its implicit derivatives (:mod:`insectdyn.flight.sensitivity`, 15 maps a
      unit) never call it, and building it is a third to a half of building a map.
    """

    model: InsectModel
    kinematics: WingKinematics
    aero: AeroModel | None
    n_steps: int
    rhs: ca.Function
    wingbeat: ca.Function
    tree: CasadiTree = field(repr=False)
    gravity: bool = True

    @cached_property
    def tethered(self) -> ca.Function:
        return _tethered_function(self.model, self.kinematics, self.tree, self.aero,
                                  self.n_steps, self.gravity)


def build_wingbeat_map(model: InsectModel, kinematics: WingKinematics,
                       aero: AeroModel | None, n_steps: int = 80,
                       gravity: bool = True) -> WingbeatMap:
    """The CasADi functions of one wingbeat; ``aero`` must have a CasADi form (or be None)."""
    if aero is not None and not aero.has_casadi_form:
        raise ParameterError(f"aero: {aero.name!r} has no CasADi form (has_casadi_form False)")
    tree = CasadiTree(model.pin_model)
    s = ca.SX.sym("s", 6)
    tau = ca.SX.sym("tau")
    p = ca.SX.sym("p", 3)
    t = tau / p[0]
    q, v, qdd = _full_state(model, kinematics, t, s, p)
    fext, _ = body_wrench_terms(model, tree, aero, q, v, qdd)
    a_full = ca.vertcat(ca.DM.zeros(6), qdd)
    tau0 = tree.rnea(q, v, a_full, fext, gravity)
    M_A = aero.added_mass_b() if aero is not None else None  # −M_A V̇: on the inertia side
    M_bb = tree.base_inertia(q)
    a_b = -ca.solve(M_bb if M_A is None else M_bb + ca.DM(M_A), tau0[0:6])
    x = planar(s)
    ds = ca.vertcat(*x.ground_velocity(ca), a_b[0], a_b[2], a_b[4], x.omega_y)
    rhs = ca.Function("rhs", [s, tau, p], [ds])

    # One RK4 step in phase: dτ = 1/N, dt = dτ / f; state (s, ∫ψ dt).
    def f_ext(xx, tt):
        d = rhs(xx[0:6], tt, p)
        return ca.vertcat(d, xx[PSI]) / p[0]

    step = rk4_phase_step("step", f_ext, ca.SX.sym("x", 7), tau, p, n_steps)
    s0 = ca.MX.sym("s0", 6)
    pm = ca.MX.sym("p", 3)
    xk = phase_march(step, ca.vertcat(s0, 0), pm, n_steps)
    wingbeat = ca.Function("wingbeat", [s0, pm], [xk[0:6], xk[6]])
    return WingbeatMap(model, kinematics, aero, n_steps, rhs, wingbeat, tree, gravity)


def rk4_phase_step(name: str, f, x: ca.SX, tau: ca.SX, p: ca.SX, n_steps: int) -> ca.Function:
    """One classical RK4 step ``(x, τ, p) -> x(τ + dτ)`` of dx/dτ = f(x, τ), dτ = 1/n_steps (a
    wingbeat's phase), as a CasADi function: the step of the 3- and the 6-dof wingbeat maps."""
    dtau = 1.0 / n_steps
    k1 = f(x, tau)
    k2 = f(x + dtau / 2 * k1, tau + dtau / 2)
    k3 = f(x + dtau / 2 * k2, tau + dtau / 2)
    k4 = f(x + dtau * k3, tau + dtau)
    return ca.Function(name, [x, tau, p], [x + dtau / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])


def phase_march(step: ca.Function, x0: ca.MX, p: ca.MX, n_steps: int) -> ca.MX:
    """The state after ``n_steps`` calls ``x ← step(x, k dτ, p)``, k = 0 … n−1, dτ = 1/n (one
    wingbeat in phase), unrolled: the graph of the 3- and the 6-dof wingbeat maps.  (One
    ``mapaccum`` node instead gives the same numbers to the bit and is no faster: its Jacobian
    6-11 % slower to evaluate at 80 and 24 steps, benchmarks/README.md, "Twentieth session".)"""
    dtau = 1.0 / n_steps
    xk = x0
    for k in range(n_steps):
        xk = step(xk, k * dtau, p)
    return xk


def _tethered_function(model, kinematics, tree, aero, n_steps, gravity) -> ca.Function:
    vel_g = ca.SX.sym("vel_g", 2)
    omega_y = ca.SX.sym("omega_y")
    psi = ca.SX.sym("psi")
    p = ca.SX.sym("p", 3)
    tau = ca.SX.sym("tau")
    s = state(0, 0, PlanarState.from_ground_velocity(vel_g[0], vel_g[1], omega_y, psi, ca))
    q, v, qdd = _full_state(model, kinematics, tau / p[0], s, p)
    fext, body = body_wrench_terms(model, tree, aero, q, v, qdd)
    tau0 = tree.rnea(q, v, ca.vertcat(ca.DM.zeros(6), qdd), fext, gravity)
    inst = ca.Function("inst", [vel_g, omega_y, psi, p, tau], [body, -tau0[0:6]])
    # trapezoid on a periodic integrand = rectangle rule: spectrally accurate
    taus = np.arange(n_steps) / n_steps
    vg, om, ps, pm = ca.MX.sym("vg", 2), ca.MX.sym("om"), ca.MX.sym("ps"), ca.MX.sym("pm", 3)
    mapped = inst.map(n_steps)
    b, h = mapped(ca.repmat(vg, 1, n_steps), ca.repmat(om, 1, n_steps), ca.repmat(ps, 1, n_steps),
                  ca.repmat(pm, 1, n_steps), ca.DM(taus).T)
    return ca.Function("tethered", [vg, om, ps, pm],
                       [ca.sum2(b) / n_steps, ca.sum2(h) / n_steps])

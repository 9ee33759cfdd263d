"""CasADi twin of the Pinocchio tree: the same RNEA and hybrid dynamics as symbolic functions.

The PyPI ``pin`` wheel has no ``pinocchio.casadi``, so the recursive Newton–Euler algorithm
(Featherstone 2008, Table 5.1, in Pinocchio's local-frame form) is written here over CasADi
symbols, reading the tree (parents, joint placements, axes, inertias) from the Pinocchio model.
Spatial vectors are ordered (linear, angular) as in Pinocchio. Supported joints: the free-flyer
root and 1-dof revolute joints (aligned or unaligned), which is what an insect URDF has.

:func:`CasadiTree.hybrid` is :func:`insectdyn.dynamics.multibody.hybrid_dynamics` in symbols;
the test suite checks both (and the mass matrix and bias forces) against Pinocchio to 1e-10.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

from insectdyn.errors import ParameterError

_AXES = {"JointModelRX": (1.0, 0, 0), "JointModelRY": (0, 1.0, 0), "JointModelRZ": (0, 0, 1.0)}


def _skew(v):
    return ca.vertcat(ca.horzcat(0, -v[2], v[1]), ca.horzcat(v[2], 0, -v[0]),
                      ca.horzcat(-v[1], v[0], 0))


def quat_to_matrix(qt):
    """Rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = qt[0], qt[1], qt[2], qt[3]
    return ca.vertcat(
        ca.horzcat(1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)),
        ca.horzcat(2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)),
        ca.horzcat(2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)),
    )


def _axis_rotation(axis: np.ndarray, angle):
    """Rodrigues: exp(angle [axis]x) for a unit axis."""
    K = ca.DM(np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]],
                        [-axis[1], axis[0], 0]]))
    return ca.DM.eye(3) + ca.sin(angle) * K + (1 - ca.cos(angle)) * (K @ K)


@dataclass
class _Placement:
    R: object
    p: object

    def act_inv_motion(self, v, w):
        """Motion (v, ω) from the parent frame into this (child) frame."""
        return self.R.T @ (v - ca.cross(self.p, w)), self.R.T @ w

    def act_force(self, f, n):
        """Force (f, n) from this (child) frame into the parent frame."""
        Rf = self.R @ f
        return Rf, self.R @ n + ca.cross(self.p, Rf)

    def compose(self, other: _Placement) -> _Placement:
        return _Placement(self.R @ other.R, self.p + self.R @ other.p)


class CasadiTree:
    """Symbolic dynamics of a Pinocchio model with a free-flyer root and revolute joints."""

    def __init__(self, model: pin.Model):
        if model.joints[1].shortname() != "JointModelFreeFlyer":
            raise ParameterError("casadi twin: the root joint must be a free-flyer")
        self.model = model
        self.nq, self.nv, self.njoints = model.nq, model.nv, model.njoints
        self.axes: list[np.ndarray | None] = [None, None]
        for j in model.joints[2:]:
            name = j.shortname()
            if name in _AXES:
                self.axes.append(np.array(_AXES[name]))
            elif name == "JointModelRevoluteUnaligned":
                self.axes.append(np.array(j.extract().axis))
            else:
                raise ParameterError(f"casadi twin: joint type {name} not supported "
                                     "(free-flyer root and revolute joints only)")
        self.gravity = np.array(model.gravity.linear)

    # -- spatial algebra -----------------------------------------------------------------
    def _inertia_apply(self, i: int, v, w):
        I = self.model.inertias[i]
        m, c, Ic = I.mass, ca.DM(I.lever), ca.DM(I.inertia)
        f = m * (v - ca.cross(c, w))
        return f, Ic @ w + ca.cross(c, f)

    def _joint_placement(self, i: int, q) -> _Placement:
        M = self.model.jointPlacements[i]
        Mp = _Placement(ca.DM(M.rotation), ca.DM(M.translation))
        j = self.model.joints[i]
        if i == 1:
            return Mp.compose(_Placement(quat_to_matrix(q[3:7]), q[0:3]))
        return Mp.compose(_Placement(_axis_rotation(self.axes[i], q[j.idx_q]), ca.DM.zeros(3)))

    def _joint_motion(self, i: int, vec):
        """Motion subspace S times the joint's slice of a velocity-like vector."""
        j = self.model.joints[i]
        if i == 1:
            return vec[0:3], vec[3:6]
        return ca.DM.zeros(3), ca.DM(self.axes[i]) * vec[j.idx_v]

    # -- algorithms ----------------------------------------------------------------------
    def forward(self, q, v, a, gravity: bool = False):
        """Forward pass: per joint its placement in the parent, and its spatial velocity and
        acceleration in its local frame (``a₀ = −g`` when ``gravity``, as in Pinocchio)."""
        n = self.njoints
        g = ca.DM(self.gravity) if gravity else ca.DM.zeros(3)
        vel = [(ca.DM.zeros(3), ca.DM.zeros(3))] * n
        acc = [(-g, ca.DM.zeros(3))] + [None] * (n - 1)
        placements = [None] * n
        for i in range(1, n):
            parent = self.model.parents[i]
            M = self._joint_placement(i, q)
            placements[i] = M
            sv, sw = self._joint_motion(i, v)
            pv, pw = M.act_inv_motion(*vel[parent])
            vi, wi = pv + sv, pw + sw
            sa, saw = self._joint_motion(i, a)
            av, aw = M.act_inv_motion(*acc[parent])
            # a_i = X a_λ + S q̈ + v_i × (S q̇)
            av = av + sa + ca.cross(wi, sv) + ca.cross(vi, sw)
            aw = aw + saw + ca.cross(wi, sw)
            vel[i], acc[i] = (vi, wi), (av, aw)
        return placements, vel, acc

    def placement_in_body(self, placements, joint_id: int) -> _Placement:
        """Placement of joint ``joint_id``'s frame in the body (root joint) frame."""
        chain = []
        i = joint_id
        while i > 1:
            chain.append(placements[i])
            i = self.model.parents[i]
        M = _Placement(ca.DM.eye(3), ca.DM.zeros(3))
        for P in reversed(chain):
            M = M.compose(P)
        return M

    def rnea(self, q, v, a, fext=None, gravity: bool = True):
        """Joint forces τ = M a + h − Jᵀ f_ext (Pinocchio's ``rnea``); ``fext`` (njoints, 6)."""
        n = self.njoints
        placements, vel, acc = self.forward(q, v, a, gravity)
        forces = [None] * n
        for i in range(1, n):
            vi, wi = vel[i]
            fa, na = self._inertia_apply(i, *acc[i])
            hv, hw = self._inertia_apply(i, vi, wi)
            f = fa + ca.cross(wi, hv)
            nn = na + ca.cross(wi, hw) + ca.cross(vi, hv)
            if fext is not None:
                f, nn = f - fext[i, 0:3].T, nn - fext[i, 3:6].T
            forces[i] = (f, nn)
        tau = [None] * self.nv
        for i in range(n - 1, 0, -1):
            f, nn = forces[i]
            j = self.model.joints[i]
            if i == 1:
                for k in range(3):
                    tau[k], tau[3 + k] = f[k], nn[k]
            else:
                tau[j.idx_v] = ca.dot(ca.DM(self.axes[i]), nn)
            parent = self.model.parents[i]
            if parent > 0:
                pf, pn = placements[i].act_force(f, nn)
                forces[parent] = (forces[parent][0] + pf, forces[parent][1] + pn)
        return ca.vertcat(*tau)

    def mass_matrix(self, q):
        """M(q) column by column from RNEA (zero velocity, no gravity)."""
        zero = ca.DM.zeros(self.nv)
        cols = [self.rnea(q, zero, ca.DM(np.eye(self.nv)[:, k]), gravity=False)
                for k in range(self.nv)]
        return ca.horzcat(*cols)

    def bias(self, q, v):
        """Bias forces h(q, v) = C(q, v) v + g(q)."""
        return self.rnea(q, v, ca.DM.zeros(self.nv))

    def base_inertia(self, q):
        """Composite inertia M_bb of the whole tree in the body frame (6×6), the base block of
        the mass matrix: Σᵢ Xᵢᵀ Iᵢ Xᵢ over the bodies (Featherstone 2008, sec. 6.2, the
        composite-rigid-body algorithm's root inertia), each body's inertia moved to the body
        frame by its placement there: mass m, centre of mass c = p + R cᵢ and rotational
        inertia R Īᵢ Rᵀ about it give [[m 1, −m ĉ], [m ĉ, R Īᵢ Rᵀ − m ĉ ĉ]] about the body
        origin (linear, angular). It was six RNEA passes with unit base accelerations, the
        same matrix (to round-off, test) in a graph about six times larger, which the RK4
        wingbeat map evaluates at every stage."""
        n = self.njoints
        in_body: list[_Placement | None] = [None] * n
        in_body[1] = _Placement(ca.DM.eye(3), ca.DM.zeros(3))  # the body frame itself
        m_sum, mc_sum, rot_sum = 0.0, ca.DM.zeros(3), ca.DM.zeros(3, 3)
        for i in range(1, n):
            if i > 1:
                in_body[i] = in_body[self.model.parents[i]].compose(self._joint_placement(i, q))
            P, inertia = in_body[i], self.model.inertias[i]
            m = inertia.mass
            c = P.p + P.R @ ca.DM(inertia.lever)
            c_hat = _skew(c)
            m_sum += m
            mc_sum += m * c
            rot_sum += P.R @ ca.DM(inertia.inertia) @ P.R.T - m * (c_hat @ c_hat)
        mc_hat = _skew(mc_sum)
        return ca.vertcat(ca.horzcat(m_sum * ca.DM.eye(3), -mc_hat),
                          ca.horzcat(mc_hat, rot_sum))

    def hybrid(self, q, v, qdd_joints, fext=None, gravity: bool = True):
        """Body acceleration a_b (6) and wing joint torques, as in ``hybrid_dynamics``."""
        a = ca.vertcat(ca.DM.zeros(6), qdd_joints)
        tau0 = self.rnea(q, v, a, fext, gravity)
        M_bb = self.base_inertia(q)
        a_b = -ca.solve(M_bb, tau0[0:6])
        M_col = self.mass_matrix(q)[6:, 0:6]
        return a_b, tau0[6:] + M_col @ a_b

    def functions(self) -> dict[str, ca.Function]:
        """Compiled CasADi functions ``rnea``, ``mass_matrix``, ``bias``, ``hybrid``."""
        q = ca.SX.sym("q", self.nq)
        v = ca.SX.sym("v", self.nv)
        a = ca.SX.sym("a", self.nv)
        qdd = ca.SX.sym("qdd_j", self.nv - 6)
        fext = ca.SX.sym("fext", self.njoints, 6)
        a_b, tau_j = self.hybrid(q, v, qdd, fext)
        return {
            "rnea": ca.Function("rnea", [q, v, a, fext], [self.rnea(q, v, a, fext)]),
            "mass_matrix": ca.Function("mass_matrix", [q], [self.mass_matrix(q)]),
            "bias": ca.Function("bias", [q, v], [self.bias(q, v)]),
            "hybrid": ca.Function("hybrid", [q, v, qdd, fext], [a_b, tau_j]),
        }

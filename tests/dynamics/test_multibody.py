"""Hybrid dynamics against Pinocchio's ABA and CRBA; the CasADi twin against Pinocchio."""

import numpy as np
import pinocchio as pin
import pytest

from insectdyn.dynamics.casadi_twin import CasadiTree
from insectdyn.dynamics.multibody import base_inertia, forces_vector, hybrid_dynamics
from insectdyn.errors import ParameterError


def random_states(model, n, seed=0):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = pin.randomConfiguration(model, -np.ones(model.nq), np.ones(model.nq))
        v = rng.normal(size=model.nv) * np.r_[np.ones(6), 50 * np.ones(model.nv - 6)]
        a = rng.normal(size=model.nv) * np.r_[np.ones(6), 1e4 * np.ones(model.nv - 6)]
        f = rng.normal(size=(model.njoints, 6)) * 1e-3
        yield q, v, a, f


def test_hybrid_agrees_with_aba(hawkmoth):
    """ABA fed the hybrid's wing torques returns the prescribed wing accelerations and the
    hybrid's body acceleration (1e-9 relative).

    The stroke-plane joint and the three wing angles are four rotations about one point, so
    ABA (which inverts each joint's articulated inertia) is singular on the full tree; it is run
    on the tree with the stroke-plane joints locked at their angle, which is how they are used
    (constant over a wingbeat: their acceleration is zero in these states)."""
    model = hawkmoth.pin_model
    data = model.createData()
    locked = [hawkmoth.wing_joint_id[(s, "stroke_plane")] for s in ("left", "right")]
    for q, v, a, f in random_states(model, 10):
        for jid in locked:
            v[model.joints[jid].idx_v] = 0.0
            a[model.joints[jid].idx_v] = 0.0
            f[jid] = 0.0  # a locked joint's frame is merged into its parent's
        a_b, tau_j = hybrid_dynamics(model, data, q, v, a[6:], f)
        red = pin.buildReducedModel(model, locked, q)
        rdata = red.createData()
        keep = [i for i in range(model.njoints) if i not in locked]
        name_to_v = {model.names[i]: model.joints[i].idx_v for i in keep[2:]}
        rq = np.concatenate([q[:7], [q[model.joints[model.getJointId(n)].idx_q]
                                     for n in red.names[2:]]])
        rv = np.concatenate([v[:6], [v[name_to_v[n]] for n in red.names[2:]]])
        rtau = np.concatenate([np.zeros(6), [tau_j[name_to_v[n] - 6] for n in red.names[2:]]])
        rf = forces_vector(red, np.array([f[model.getJointId(n)] if n != "universe" else
                                          np.zeros(6) for n in red.names]))
        acc = pin.aba(red, rdata, rq, rv, rtau, rf)
        ra = np.concatenate([a_b, [a[name_to_v[n]] for n in red.names[2:]]])
        assert np.abs(acc - ra).max() <= 1e-9 * np.abs(ra).max()


def test_hybrid_satisfies_rnea(hawkmoth):
    """RNEA at the full acceleration gives zero base force and the wing torques."""
    model = hawkmoth.pin_model
    data = model.createData()
    for q, v, a, f in random_states(model, 5, seed=3):
        a_b, tau_j = hybrid_dynamics(model, data, q, v, a[6:], f)
        tau = pin.rnea(model, data, q, v, np.r_[a_b, a[6:]], forces_vector(model, f))
        scale = np.abs(tau).max()
        assert np.abs(tau[:6]).max() <= 1e-10 * scale
        assert np.abs(tau[6:] - tau_j).max() <= 1e-10 * scale


@pytest.fixture(scope="module")
def twin(hawkmoth):
    return CasadiTree(hawkmoth.pin_model).functions()


def test_casadi_twin_matches_pinocchio(hawkmoth, twin):
    model = hawkmoth.pin_model
    data = model.createData()
    for q, v, a, f in random_states(model, 5, seed=7):
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        assert np.abs(np.array(twin["mass_matrix"](q)) - M).max() <= 1e-10 * np.abs(M).max()
        h = pin.rnea(model, data, q, v, np.zeros(model.nv))
        h_tw = np.array(twin["bias"](q, v)).ravel()
        assert np.abs(h_tw - h).max() <= 1e-10 * np.abs(h).max()
        a_b, tau_j = hybrid_dynamics(model, data, q, v, a[6:], f)
        a_tw, tau_tw = twin["hybrid"](q, v, a[6:], f)
        assert np.abs(np.array(a_tw).ravel() - a_b).max() <= 1e-10 * np.abs(a_b).max()
        assert np.abs(np.array(tau_tw).ravel() - tau_j).max() <= 1e-10 * np.abs(tau_j).max()


def test_casadi_composite_inertia_is_pinocchios_base_block(hawkmoth):
    """The twin's M_bb by composite inertias (Σ Xᵢᵀ Iᵢ Xᵢ, CasadiTree.base_inertia) against
    Pinocchio's CRBA and against the twin's own mass matrix (RNEA column by column), an
    independent algorithm each: measured 6e-18 relative, asserted 1e-13."""
    import casadi as ca

    model = hawkmoth.pin_model
    data = model.createData()
    tree = CasadiTree(model)
    q_sym = ca.SX.sym("q", model.nq)
    base = ca.Function("M_bb", [q_sym], [tree.base_inertia(q_sym)])
    columns = ca.Function("M", [q_sym], [tree.mass_matrix(q_sym)])
    for q, _, _, _ in random_states(model, 5, seed=11):
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        M_bb = np.array(base(q))
        scale = np.abs(M[:6, :6]).max()
        assert np.abs(M_bb - M[:6, :6]).max() <= 1e-13 * scale
        assert np.abs(M_bb - np.array(columns(q))[:6, :6]).max() <= 1e-13 * scale


def test_wrench_vector_checked(hawkmoth):
    model = hawkmoth.pin_model
    with pytest.raises(ParameterError, match="njoints|shape"):
        forces_vector(model, np.zeros((3, 6)))
    bad = np.zeros((model.njoints, 6))
    bad[4, 2] = np.nan
    with pytest.raises(ParameterError, match="left_deviation"):
        forces_vector(model, bad)


def test_base_inertia_depends_on_the_wings_only(hawkmoth):
    """M_bb and M_bj (what the time step reuses at a repeated time, flight/simulate.py) are
    bit-for-bit the same at any body pose with the same wing angles, and hybrid_dynamics given
    them returns what it computes without them, to the bit."""
    model = hawkmoth.pin_model
    data = model.createData()
    added = np.diag(np.arange(1.0, 7.0)) * 1e-6
    for (q, v, a, f), (q2, *_) in zip(random_states(model, 5, 1), random_states(model, 5, 2),
                                      strict=True):
        q2[7:] = q[7:]  # another body pose, the same wings
        ref = base_inertia(model, data, q, added)
        other = base_inertia(model, data, q2, added)
        assert all(np.array_equal(x, y) for x, y in zip(ref, other, strict=True))
        plain = hybrid_dynamics(model, data, q, v, a[6:], f, added)
        given = hybrid_dynamics(model, data, q, v, a[6:], f, inertia=other)
        assert all(np.array_equal(x, y) for x, y in zip(plain, given, strict=True))


def test_an_inertia_and_an_added_mass_together_are_refused(hawkmoth):
    """The added mass belongs in base_inertia; given beside an inertia it would be ignored."""
    model = hawkmoth.pin_model
    data = model.createData()
    q, v, a, f = next(iter(random_states(model, 1, 3)))
    inertia = base_inertia(model, data, q)
    with pytest.raises(ParameterError, match="added mass"):
        hybrid_dynamics(model, data, q, v, a[6:], f, np.eye(6) * 1e-6, inertia=inertia)

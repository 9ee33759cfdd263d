"""Lie-group integrator order and the free-floating invariants of the flapping insect."""

import numpy as np
import pinocchio as pin
import pytest

from insectdyn.dynamics.integrators import integrate_adaptive, rkmk4_step
from insectdyn.flight.simulate import centroidal_momentum, simulate
from insectdyn.kinematics import kinematics_preset

INERTIA = pin.Inertia(1.0, np.array([0.1, 0.0, 0.0]), np.diag([1.0, 2.0, 3.0]))
Q0 = np.array([0, 0, 0, 0, 0, 0, 1.0])
V0 = np.array([0.3, 0.1, -0.2, 1.0, 0.5, -0.7])


def free_body(t, q, v):
    """Torque-free rigid body: I a + v x* (I v) = 0."""
    V = pin.Motion(v)
    return np.linalg.solve(INERTIA.matrix(), -V.cross(INERTIA * V).vector)


def run(n, T=2.0):
    q, v = Q0.copy(), V0.copy()
    for k in range(n):
        q, v = rkmk4_step(free_body, k * T / n, q, v, T / n)
    return q, v


def pose_error(qa, qb):
    return np.linalg.norm(pin.log6(pin.XYZQUATToSE3(qa).inverse() * pin.XYZQUATToSE3(qb)).vector)


def test_rkmk4_is_fourth_order_on_a_tumbling_body():
    q_ref, v_ref = run(2048)
    errs = [pose_error(run(n)[0], q_ref) for n in (32, 64, 128)]
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all(orders > 3.8), orders


def test_tumbling_body_conserves_energy_and_spatial_momentum():
    q, v = run(256)
    E0 = 0.5 * V0 @ INERTIA.matrix() @ V0
    assert 0.5 * v @ INERTIA.matrix() @ v == pytest.approx(E0, rel=1e-8)
    # spatial momentum in the world frame is constant
    h0 = (pin.XYZQUATToSE3(Q0).act(INERTIA * pin.Motion(V0))).vector
    h1 = (pin.XYZQUATToSE3(q).act(INERTIA * pin.Motion(v))).vector
    assert np.abs(h1 - h0).max() <= 1e-8 * np.abs(h0).max()


def test_adaptive_meets_tolerance():
    t, q, v = integrate_adaptive(free_body, Q0, V0, 0.0, 2.0, rtol=1e-10, dt0=0.1)
    q_ref, _ = run(2048)
    assert pose_error(q[-1], q_ref) < 1e-8
    assert len(t) < 2048


@pytest.fixture(scope="module")
def hover_kinematics(hawkmoth):
    return kinematics_preset(0.0, hawkmoth.geometry.planform.r2)


def drift_per_wingbeat(model, kin, n):
    traj = simulate(model, kin, aero=None, gravity=False, steps_per_cycle=n)
    com, h = centroidal_momentum(model, traj)
    m = model.mass
    com_pred = com[0] + np.outer(traj.t, h[0, :3] / m)  # free: CoM moves uniformly
    return np.abs(com - com_pred).max(), np.abs(h - h[0]).max(axis=0), np.abs(h[0]).max()


def test_free_floating_invariants_converge(hawkmoth, hover_kinematics):
    """Gravity and aerodynamics off, wings flapping: centroidal momentum (linear and angular)
    constant and the CoM moving uniformly, with a drift that falls at 4th order in dt."""
    results = [drift_per_wingbeat(hawkmoth, hover_kinematics, n) for n in (50, 100, 200)]
    h_drift = np.array([r[1].max() for r in results])
    com_drift = np.array([r[0] for r in results])
    scale = results[0][2]
    # measured at 200 steps per wingbeat: momentum 3.1e-8 relative, CoM 1e-12 m (of 1 mm moved)
    assert h_drift[-1] <= 1e-7 * scale
    assert com_drift[-1] <= 1e-10
    print("momentum drift per wingbeat (relative):", h_drift / scale, "CoM drift (m):", com_drift)
    orders = np.log2(h_drift[:-1] / h_drift[1:])
    assert np.all(orders > 3.5), orders

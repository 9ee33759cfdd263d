"""Half model with the mirror image (symmetry=True) against the explicit pair of wings."""

import numpy as np
import pytest

from insectdyn.aero.lattice import Lattice
from insectdyn.aero.uvlm import UVLMOptions, UVLMSolver, run_prescribed, steady_solve
from insectdyn.errors import ParameterError

M = np.diag([1.0, -1.0, 1.0])


def rot_y(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


SWEEP = np.radians(55.0)
ROTATION = np.radians(45.0)


def hover_pose(t, freq=26.0, sweep=SWEEP, rotation=ROTATION, hinge=(0.0, 0.002, 0.0)):
    """Left wing in hover: sweep phi = -sweep cos(wt) about the vertical (phi > 0 forward),
    feathering theta = 90 deg - rotation sin(wt) about the span (wing flip: 45 deg incidence
    at mid-downstroke, 135 deg at mid-upstroke, leading edge always leading)."""
    w = 2 * np.pi * freq
    phi, dphi = -sweep * np.cos(w * t), sweep * w * np.sin(w * t)
    th, dth = np.pi / 2 - rotation * np.sin(w * t), -rotation * w * np.cos(w * t)
    rz = rot_z(-phi)
    R = rz @ rot_y(-th)
    omega = -dphi * np.array([0.0, 0.0, 1.0]) - dth * (rz @ np.array([0.0, 1.0, 0.0]))
    return R, np.asarray(hinge, dtype=float), omega, np.zeros(3)


def mirror_pose(pose):
    """Mirror image in y = 0 of a pose (omega is a pseudovector)."""
    R, p, omega, v = pose
    return M @ R @ M, M @ p, -M @ omega, M @ v


def small_wing():
    return Lattice.from_planform([0.0, 0.04], [0.004, 0.003], [-0.014, -0.008], 4, 5)


def hover_half_and_pair(options=None, n=24):
    """The small wing in hover (16 steps per wingbeat; n = 24 is 1.5 wingbeats, through both
    stroke reversals) as a half model and as an explicit pair: (half, pair) UVLMResults."""
    lat = small_wing()
    dt = 1.0 / (26.0 * 16)
    half = run_prescribed([lat], lambda t: [hover_pose(t)], dt, n, symmetry=True,
                          options=options)
    pair = run_prescribed([lat, lat.mirrored()],
                          lambda t: [hover_pose(t), mirror_pose(hover_pose(t))], dt, n,
                          options=options)
    return half, pair


def test_half_model_equals_explicit_pair_in_hover_with_flip():
    half, pair = hover_half_and_pair()
    scale = np.abs(pair.force[:, 0]).max()
    # Same arithmetic up to the order of summation and the 2x2-block vs one-block solve:
    # round-off, amplified by the free wake's roll-up over 24 steps.
    assert np.abs(half.force[:, 0] - pair.force[:, 0]).max() < 1e-9 * scale
    mscale = np.abs(pair.moment[:, 0]).max()
    assert np.abs(half.moment[:, 0] - pair.moment[:, 0]).max() < 1e-9 * mscale
    gscale = np.abs(pair.circulation[:, 0]).max()
    assert np.abs(half.circulation[:, 0] - pair.circulation[:, 0]).max() < 1e-9 * gscale
    # The explicit right wing is the mirror image of the left one.
    assert np.abs(pair.force[:, 1] - pair.force[:, 0] @ M).max() < 1e-9 * scale
    assert np.abs(pair.moment[:, 1] + pair.moment[:, 0] @ M).max() < 1e-9 * mscale
    # And the wakes coincide: the half model's wake is the left half of the pair's.
    m_half = half.wake_segments.shape[0]
    assert np.abs(half.wake_segments - pair.wake_segments[:m_half]).max() < 1e-12


def test_pressure_and_wake_state_agree_step_by_step():
    lat = small_wing()
    dt = 1.0 / (26.0 * 16)
    half = UVLMSolver([lat], UVLMOptions(lev_suction=True), symmetry=True)
    pair = UVLMSolver([lat, lat.mirrored()], UVLMOptions(lev_suction=True))
    for k in range(10):
        t = k * dt
        lh = half.step(t, [hover_pose(t)], dt)
        lp = pair.step(t, [hover_pose(t), mirror_pose(hover_pose(t))], dt)
        dp = np.abs(lp.pressure_jump[0]).max()
        assert np.abs(lh.pressure_jump[0] - lp.pressure_jump[0]).max() < 1e-10 * dp
        assert np.abs(lp.pressure_jump[1] - lp.pressure_jump[0]).max() < 1e-10 * dp
    assert half.wake_size() * 2 == pair.wake_size()
    assert np.allclose(half.panel_vertices()[0], pair.panel_vertices()[0])


def test_steady_half_model_equals_explicit_pair():
    lat = Lattice.rectangle(2.0, 1.0, 4, 6, spacing="cosine", y0=0.1)
    a = np.radians(4.0)
    v = np.array([-np.cos(a), 0.0, np.sin(a)])
    fixed = (np.eye(3), np.zeros(3), np.zeros(3), np.zeros(3))
    half = steady_solve([lat], v, symmetry=True)
    pair = steady_solve([lat, lat.mirrored()], v, poses=[fixed, mirror_pose(fixed)])
    assert half.force[0] == pytest.approx(pair.force[0], rel=1e-11, abs=1e-14)
    assert half.moment[0] == pytest.approx(pair.moment[0], rel=1e-11, abs=1e-14)


def test_symmetry_requires_a_symmetric_freestream():
    solver = UVLMSolver([small_wing()], symmetry=True)
    with pytest.raises(ParameterError, match=r"freestream\[1\]"):
        solver.step(0.0, [hover_pose(0.0)], 1e-3, freestream=np.array([0.0, 0.5, 0.0]))


def test_cross_core_keeps_half_model_equal_to_explicit_pair():
    """The cross core (UVLMOptions.cross_core_fraction) treats the image like the other wing
    of an explicit pair, so the two set-ups stay equal; the wing of hover_pose crosses the
    symmetry plane at the reversals (by 2.6 mm), where the core changes the loads."""
    half, pair = hover_half_and_pair(UVLMOptions(cross_core_fraction=1.0))
    scale = np.abs(pair.force[:, 0]).max()
    assert np.abs(half.force[:, 0] - pair.force[:, 0]).max() < 1e-9 * scale
    plain, _ = hover_half_and_pair()
    assert np.abs(plain.force[:, 0] - half.force[:, 0]).max() > 1e-4 * scale


def test_cross_core_is_checked():
    with pytest.raises(ParameterError, match="cross_core_fraction"):
        UVLMOptions(cross_core_fraction=-0.1)

"""Difference derivatives check their own step convergence (:mod:`insectdyn.flight.differences`).

Two registered numeric models (no CasADi form, so ``stability`` differences them):

- ``linbody``: a body load linear in the body velocity, F_b = −c v_b, M_b = −k ω_b about the
  body origin. Isotropic, so in any axes F = −c v and M = −k ω: the exact derivatives are
  X_u = Z_w = Y_v = −c, M_q = L_p = N_r = −k and zero otherwise. Central differences of a
  linear mean are exact but for round-off, so the h and 2h values agree and every derivative is
  flagged converged.
- ``noisybody``: the same plus a deterministic rough term A sin(2π v_bx / λ) on F_bx with λ well
  below the difference step h: a wingbeat mean that is not smooth at the scale of h (the
  symptom of the UVLM's chaotic hover wake, docs/validation.md). The X and Z derivatives
  along u and w (the tilted body's v_bx moves with both) then differ between h and 2h by
  O(A/h) and are flagged; the q column and the moment are untouched and pass.
"""

import math

import numpy as np
import pinocchio as pin
import pytest

import insectdyn
from insectdyn.aero import AeroModel
from insectdyn.dynamics.state import BodyState
from insectdyn.flight.averaging import reference_scales
from insectdyn.flight.differences import ATOL, RTOL, DerivativeConvergence
from insectdyn.flight.results import TrimResult
from tests.helpers import registered

C_LIN = 6e-3  # kg/s; assumed: of the order of ρUS of the hawkmoth's wingbeat (X_u⁺ ≈ −1)
K_ROT = 1e-5  # kg m²/s; assumed: M_q⁺ of order one at the hover scales (−0.79)
NOISE = 1e-5  # N, 0.06 % of the weight; assumed: a small, rough wrench error
WAVELENGTH = 7.3e-6  # m/s, well below h = 1e-4 U = 2.7e-4 m/s (and not a divisor of it)
N_STEPS = 20


class LinearBody(AeroModel):
    """F_b = −c v_b, M_b = −k ω_b on the body (module docstring)."""

    name = "linbody"
    label = "linear body load"
    default_steps_per_wingbeat = N_STEPS

    def body_force(self, v: np.ndarray) -> np.ndarray:
        return -C_LIN * v[:3]

    def wrenches(self, t, q, v, a, data):
        out = np.zeros((self.model.pin_model.njoints, 6))
        out[1, :3], out[1, 3:] = self.body_force(v), -K_ROT * v[3:6]
        return out


class NoisyBody(LinearBody):
    """:class:`LinearBody` with a rough force error (module docstring)."""

    name = "noisybody"

    def body_force(self, v: np.ndarray) -> np.ndarray:
        f = super().body_force(v)
        f[0] += NOISE * math.sin(2 * math.pi * v[0] / WAVELENGTH)
        return f


@pytest.fixture(scope="module", autouse=True)
def registered_models():
    with registered({"linbody": LinearBody, "noisybody": NoisyBody}):
        yield


@pytest.fixture(scope="module")
def hover_point(hawkmoth):
    """A linearisation point at hover with the preset kinematics: the derivatives of a tethered
    mean need a state and kinematics, not a trim (the body loads here do not hold the weight)."""
    kin = insectdyn.kinematics_for_speed(0.0, hawkmoth)
    quat = pin.Quaternion(pin.utils.rpyToMatrix(0.0, -kin.body_angle, 0.0)).coeffs()
    return TrimResult(0.0, "linbody", "periodic", kin.frequency_hz, kin.phi_mean_deg,
                      kin.alpha_mean_deg, BodyState(np.r_[0.0, 0.0, 0.0, quat], np.zeros(6)),
                      0.0, True, 0, kin, n_steps=N_STEPS)


def test_linear_model_derivatives_are_exact_and_flagged_converged(hawkmoth, hover_point):
    st = insectdyn.stability(hawkmoth, hover_point, aero="linbody")
    assert st.method == "fd" and isinstance(st.convergence, DerivativeConvergence)
    D = st.derivatives.as_matrix()
    ref = np.diag([-C_LIN, -C_LIN, -K_ROT])
    # exact but for round-off: measured 3e-16 relative to the largest entry of its row
    assert np.all(np.abs(D - ref) <= 1e-8 * np.abs(ref).max(axis=1, keepdims=True))
    conv = st.convergence
    assert conv.converged.all() and conv.not_converged == []
    assert st.derivative_warning is None
    assert conv.error.max() < 1e-6  # nondimensional; the tolerance is 5 % + 0.01
    d = st.to_dict()
    assert d["derivative_warning"] is None and all(d["derivative_convergence"]["converged"]
                                                   .values())


def test_noisy_wrench_is_flagged_not_converged(hawkmoth, hover_point):
    st = insectdyn.stability(hawkmoth, hover_point, aero="noisybody")
    conv = st.convergence
    sc = reference_scales(hawkmoth, hover_point.kinematics)
    # the rough term moves X_u by at most 2A/2h = A/h (nondimensional A/(h ρ U S), 6.0 here),
    # and differently at h and 2h (measured: X_u⁺ = −3.98 at h, |D⁺(h) − D⁺(2h)| = 0.89
    # against the tolerance 0.21; exact −0.94)
    per_velocity = sc.rho * sc.U * sc.S
    h = conv.step * sc.U
    assert abs(conv.d_h[0, 0] + C_LIN / per_velocity) <= NOISE / (h * per_velocity)
    assert "X_u" in conv.not_converged
    assert conv.error[0, 0] > RTOL * abs(conv.d_h[0, 0]) + ATOL
    # the q column does not see the term (a rate does not move the body origin), nor does the
    # moment: still exact and converged (the tilted body's v_bx moves with w too, so the w
    # column of X and Z is rough as well)
    ok = dict(zip(conv.names, conv.converged.ravel(), strict=True))
    assert all(ok[n] for n in ("X_q", "Z_q", "M_q", "M_u", "M_w"))
    assert not ok["Z_u"] and not ok["X_w"]
    assert st.derivative_warning is not None and "X_u" in st.derivative_warning
    assert st.to_dict()["derivative_warning"] == st.derivative_warning


def test_six_dof_linear_model_is_exact_and_converged(hawkmoth, hover_point):
    st = insectdyn.stability(hawkmoth, hover_point, aero="linbody", dof=6)
    ref = np.diag([-C_LIN] * 3 + [-K_ROT] * 3)
    assert np.all(np.abs(st.derivatives - ref)
                  <= 1e-8 * np.abs(ref).max(axis=1, keepdims=True))
    assert st.convergence.converged.all() and st.derivative_warning is None
    assert len(st.convergence.names) == 36 and st.convergence.names[7] == "Y_v"
    noisy = insectdyn.stability(hawkmoth, hover_point, aero="noisybody", dof=6)
    assert "X_u" in noisy.convergence.not_converged
    assert "Y_v" not in noisy.convergence.not_converged
    assert noisy.to_dict()["derivative_warning"] == noisy.derivative_warning


def test_developed_wake_restart_continues_the_base_run(hawkmoth, hover_point):
    """A run restarted from the base run's wake after two wingbeats, unperturbed, repeats the
    base's third wingbeat: its mean equals the three-wingbeat run from rest (the default
    path's base) to round-off (measured: bitwise), so the developed-wake derivatives difference
    the same base (UVLM 2 × 4, 16 steps)."""
    from insectdyn.aero.uvlm_model import UVLMAero
    from insectdyn.flight.averaging import develop_wake, tethered_average_6dof
    from insectdyn.flight.lateral import trim_quaternion

    kin = hover_point.kinematics
    aero = UVLMAero(nc=2, ns=4).bind(hawkmoth)
    quat = trim_quaternion(kin.body_angle)
    vel, rate = np.array([0.3, 0.0, 0.0]), np.zeros(3)
    base, wake = develop_wake(hawkmoth, kin, aero, vel, rate, quat, 16, 2)
    rest = tethered_average_6dof(hawkmoth, kin, aero, vel, rate, quat, 16, 3)
    again = tethered_average_6dof(hawkmoth, kin, aero, vel, rate, quat, 16, 1, start=wake)
    scale = np.abs(rest).max()
    assert np.abs(base - rest).max() <= 1e-12 * scale
    assert np.abs(again - rest).max() <= 1e-12 * scale
    assert wake.k0 == 32 and np.allclose(wake.position, vel * 2 * kin.period, rtol=1e-12)


def test_fd_wake_is_checked_and_does_not_change_a_stateless_model(hawkmoth, hover_point):
    with pytest.raises(insectdyn.ParameterError, match="fd_wake"):
        insectdyn.stability(hawkmoth, hover_point, aero="linbody", fd_wake="frozen")
    a = insectdyn.stability(hawkmoth, hover_point, aero="linbody")
    b = insectdyn.stability(hawkmoth, hover_point, aero="linbody", fd_wake="developed")
    assert np.array_equal(a.derivatives.as_matrix(), b.derivatives.as_matrix())


def test_runs_evaluated_elsewhere_give_the_same_derivatives(hawkmoth, hover_point):
    """``runs`` (how the 12 runs of the differences are evaluated, e.g. as Dask tasks,
    tests/study/test_dask.py): given a map that evaluates the points in reverse order, the noisy
    model's derivatives and their convergence are those of the runs one after the other, to
    the bit (the order and place of the runs do not enter the numbers)."""
    calls = []

    def reversed_runs(f, points):
        calls.append(len(points))
        return [f(p) for p in points[::-1]][::-1]

    here = insectdyn.stability(hawkmoth, hover_point, aero="noisybody")
    there = insectdyn.stability(hawkmoth, hover_point, aero="noisybody", runs=reversed_runs)
    assert calls == [12]
    assert np.array_equal(here.derivatives.as_matrix(), there.derivatives.as_matrix())
    assert here.to_dict() == there.to_dict()

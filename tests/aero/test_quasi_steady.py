"""Quasi-steady model: Dickinson coefficients, analytic plate cases, numpy = CasADi."""

import math

import casadi as ca
import numpy as np
import pytest

from insectdyn.aero.base import resolve_aero
from insectdyn.aero.quasi_steady import (
    COEFFICIENTS,
    SMOOTHING_SPEED,
    BladeStrips,
    QuasiSteady,
    strip_wrench,
)
from insectdyn.errors import ParameterError

RHO = 1.225
D99 = COEFFICIENTS["dickinson1999"]


def plate(c=0.02, span=0.05, n=50):
    """Rectangular plate, leading edge at x = c/2 (mid-chord on the hinge line)."""
    edges = np.linspace(0, span, n + 1)
    y = 0.5 * (edges[1:] + edges[:-1])
    return BladeStrips(y=y, x_le=np.full(n, c / 2), chord=np.full(n, c), width=np.diff(edges))


def test_dickinson_formula_values():
    for a_deg in (0, 20, 45, 70, 90):
        a = math.radians(a_deg)
        assert D99.lift(a) == pytest.approx(0.225 + 1.58 * math.sin(math.radians(2.13 * a_deg
                                                                               - 7.20)))
        assert D99.drag(a) == pytest.approx(1.92 - 1.55 * math.cos(math.radians(2.04 * a_deg
                                                                               - 9.82)))


@pytest.mark.parametrize("alpha_deg", [10.0, 35.0, 60.0])
def test_translating_plate_forces_analytic(alpha_deg):
    """A plate translating at speed U and incidence α: L = ½ρU²S C_L, D = ½ρU²S C_D."""
    st = plate()
    U, a = 3.0, math.radians(alpha_deg)
    v = np.array([U * math.cos(a), 0.0, -U * math.sin(a)])  # moving LE first and down
    f, _ = strip_wrench(st, v, np.zeros(3), np.zeros(3), np.zeros(3), RHO, D99)
    S = float(np.sum(st.chord * st.width))
    q = 0.5 * RHO * U**2 * S
    e_d = -v / U
    e_l = np.array([math.sin(a), 0.0, math.cos(a)])
    # the sign smoothing perturbs the result by O(δ²/u_z²) = 1.5e-3 at 10°
    tol = 1.5 * (SMOOTHING_SPEED / (U * math.sin(a))) ** 2
    assert f @ e_d == pytest.approx(q * D99.drag(a), rel=tol)
    assert f @ e_l == pytest.approx(q * D99.lift(a), rel=tol)


def test_flipped_plate_lifts_the_same_way():
    """Moving trailing edge first with the same incidence (the upstroke of a flipped wing)
    gives the same lift direction (opposite to the normal velocity)."""
    st = plate()
    v1 = np.array([3.0, 0.0, -1.0])
    v2 = np.array([-3.0, 0.0, -1.0])
    f1, _ = strip_wrench(st, v1, np.zeros(3), np.zeros(3), np.zeros(3), RHO, D99)
    f2, _ = strip_wrench(st, v2, np.zeros(3), np.zeros(3), np.zeros(3), RHO, D99)
    assert f1[2] > 0 and f2[2] > 0
    assert f1[2] == pytest.approx(f2[2], rel=1e-9)


def test_added_mass_analytic():
    """Plate at rest accelerating normal to itself: F = −ρπc²/4 · span · a (mid-chord)."""
    st = plate()
    a = np.array([0.0, 0.0, 50.0])
    f, m = strip_wrench(st, np.zeros(3), np.zeros(3), a, np.zeros(3), RHO, D99)
    span = float(np.sum(st.width))
    assert f[2] == pytest.approx(-RHO * math.pi * 0.02**2 / 4 * span * 50.0, rel=1e-12)
    # acting at mid-chord (x = 0 here): no pitching moment about the origin
    assert m[1] == pytest.approx(0.0, abs=1e-18)


def test_rotational_force_sane_dickinson():
    """Translating LE first at U and pitching up at Ω about x₀ (from the LE, in chords):
    F_rot = π(¾ − x̂₀) ρ U Ω c² per unit span (Sane & Dickinson 2002). Translational
    coefficients set to zero to isolate the term; the frame moves in a straight line, so its
    spatial acceleration is −ω × v (zero classical acceleration, no added-mass force)."""
    from insectdyn.aero.quasi_steady import Coefficients

    none = Coefficients("none", (0, 0, 0, 0), (0, 0, 0, 0), "test")
    st = plate()  # hinge line at mid-chord: x̂₀ = 0.5
    U, Om = 3.0, 40.0
    v = np.array([U, 0.0, 0.0])
    w = np.array([0.0, -Om, 0.0])  # pitch-up = rotation about −y
    f, _ = strip_wrench(st, v, w, -np.cross(w, v), np.zeros(3), RHO, none)
    span = float(np.sum(st.width))
    expected = math.pi * (0.75 - 0.5) * RHO * U * Om * 0.02**2 * span
    assert f[2] == pytest.approx(expected, rel=1e-4)  # δ²/U² smoothing


def test_numpy_and_casadi_agree():
    st = plate()
    rng = np.random.default_rng(2)
    v, w, a, al = (rng.normal(size=3) for _ in range(4))
    f, m = strip_wrench(st, v, w, a, al, RHO, D99)
    sym = [ca.SX.sym(n, 3) for n in "vwab"]
    F = ca.Function("qs", sym, list(strip_wrench(st, *sym, RHO, D99, xp=ca)))
    fc, mc = F(v, w, a, al)
    assert np.allclose(np.array(fc).ravel(), f, rtol=1e-13, atol=1e-18)
    assert np.allclose(np.array(mc).ravel(), m, rtol=1e-13, atol=1e-18)


def test_bad_options(hawkmoth):
    with pytest.raises(ParameterError, match="aero"):
        resolve_aero("navier-stokes", hawkmoth)
    with pytest.raises(ParameterError, match="coefficients"):
        QuasiSteady(coefficients="nope")
    with pytest.raises(ParameterError, match="n_strips"):
        QuasiSteady(n_strips=1).bind(hawkmoth)

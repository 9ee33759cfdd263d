"""Six-degree-of-freedom stability (issue 12): decoupling, a linear problem with known lateral
modes, AD against central differences, control derivatives, Floquet, half model against pair."""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from insectdyn.aero.base import AeroModel, resolve_aero
from insectdyn.dynamics.multibody import full_state
from insectdyn.errors import ParameterError
from insectdyn.flight import floquet, stability, trim
from insectdyn.flight.control import DIFFERENTIAL_INPUTS, SYMMETRIC_INPUTS, control
from insectdyn.flight.floquet6 import monodromy_fd
from insectdyn.flight.lateral import (
    LATERAL,
    LONGITUDINAL,
    control_derivatives_fd,
    derivatives_ad,
    derivatives_fd,
    trim_frame,
)
from tests.helpers import registered

LON = list(LONGITUDINAL)
LAT = list(LATERAL)
SYM = [0, 2, 4]  # (u, w, q) columns, (X, Z, M) rows of the 6×6 derivatives


@pytest.fixture(scope="module")
def trims(hawkmoth):
    return {u: trim(hawkmoth, u) for u in (0.0, 1.0, 3.0)}


def test_symmetric_hover_decouples_and_matches_4dof(hawkmoth, trims):
    """Symmetric hover: cross-derivatives zero to round-off (asserted ≤ 1e-9 relative; measured
    exactly 0 — the mirror-symmetric wing loads cancel term by term); the longitudinal block of
    the 8×8 A⁺ is the 4-dof A⁺ (measured 2e-16) with the same eigenvalues."""
    for u in (0.0, 1.0):
        st6 = stability(hawkmoth, trims[u], dof=6)
        st4 = stability(hawkmoth, trims[u])
        assert st6.cross_derivatives()["relative"] <= 1e-9
        assert np.abs(st6.a_plus[np.ix_(LON, LAT)]).max() <= 1e-9 * np.abs(st6.a_plus).max()
        assert np.abs(st6.a_plus[np.ix_(LAT, LON)]).max() <= 1e-9 * np.abs(st6.a_plus).max()
        assert np.abs(st6.longitudinal_block - st4.a_plus).max() <= 1e-12 * np.abs(st4.a_plus).max()
        assert np.abs(st6.derivatives[np.ix_(SYM, SYM)] - st4.derivatives.as_matrix()).max() \
            <= 1e-12 * np.abs(st4.derivatives.as_matrix()).max()
        lam4 = np.sort_complex(st4.eigenvalues)
        lam6_lon = np.sort_complex(np.linalg.eigvals(st6.longitudinal_block))
        assert np.abs(lam4 - lam6_lon).max() <= 1e-10
        assert len(st6.eigenvalues) == 8
        assert st6.eigenvectors.shape == (8, 8)
        lateral = [md for md in st6.modes if md.normalised_by in ("dv+", "dp+", "dr+", "dPhi")]
        assert len([md for md in st6.modes]) == len(st6.modes)
        assert sum(2 if md.conjugate_pair else 1 for md in lateral) == 4


def test_dof_is_checked(hawkmoth, trims):
    with pytest.raises(ParameterError, match="dof"):
        stability(hawkmoth, trims[0.0], dof=5)
    with pytest.raises(ParameterError, match="dof"):
        floquet(hawkmoth, trims[0.0], dof=3)


# ---------------------------------------------------------------------------------------------
# a linear test problem: a body load linear in (u..r), known derivatives, textbook equations
# ---------------------------------------------------------------------------------------------

# prescribed derivatives in F axes (rows X, Y, Z, L, M, N; columns u, v, w, p, q, r), SI; the
# lateral ones chosen to give a roll subsidence, a yaw mode and a sideslip–bank coupling
D_LINEAR = np.zeros((6, 6))
D_LINEAR[np.ix_(SYM, SYM)] = [[-4e-3, 0.0, 0.0], [0.0, -5e-3, 0.0], [0.0, 0.0, -2e-6]]
D_LINEAR[np.ix_([1, 3, 5], [1, 3, 5])] = [[-3e-3, 2e-5, -1e-5],
                                          [-5e-5, -3e-6, 4e-7],
                                          [2e-5, -6e-7, -2e-6]]


class LinearBody(AeroModel):
    """Wrench on the body joint W_F = D (V_F − V_trim, ω_F), F axes of ``body_angle``."""

    name = "linear-body"

    def __init__(self, body_angle: float = 0.0, speed: float = 0.0):
        super().__init__()
        self.C, self.speed = trim_frame(body_angle), speed

    def wrenches(self, t, q, v, a, data):
        x = np.r_[self.C @ v[0:3] - [self.speed, 0, 0], self.C @ v[3:6]]
        W = D_LINEAR @ x
        out = np.zeros((self.model.pin_model.njoints, 6))
        out[1] = np.r_[self.C.T @ W[:3], self.C.T @ W[3:]]
        return out


def _inertia_by_links(model, kin):
    """Whole-insect inertia about its centre of mass in F axes, summed link by link from the
    forward kinematics (not the composite-inertia recursion the library uses), 64 phases."""
    m, d = model.pin_model, model.pin_model.createData()
    acc = np.zeros((3, 3))
    for tau in np.arange(64) / 64:
        q, _, _ = full_state(model, pin.neutral(m)[:7], np.zeros(6), kin.evaluate(tau * kin.period))
        pin.forwardKinematics(m, d, q)
        total = pin.Inertia.Zero()
        for i in range(1, m.njoints):
            total += d.oMi[i].act(m.inertias[i])
        acc += total.inertia
    C = trim_frame(kin.body_angle)
    return C @ (acc / 64) @ C.T


def test_linear_problem_recovers_known_lateral_modes(hawkmoth, trims):
    """Through the same pipeline (tethered means, central differences, 8×8 system): the
    derivatives come back to 1e-8 relative (the load is linear: only round-off), and the
    lateral eigenvalues equal those of the textbook lateral equations (Etkin & Reid §4.9:
    v̇ = Y_v v/m + Y_p p/m + (Y_r/m − u_e) r + gΦ, I (ṗ, ṙ) = (L, N), Φ̇ = p) built here by hand
    with an independently summed inertia (agreement 1e-8 relative)."""
    tr = trims[1.0]
    with registered({"linear-body": LinearBody}):
        aero = LinearBody(tr.kinematics.body_angle, tr.speed)
        st = stability(hawkmoth, tr, aero=aero, dof=6)
    assert st.method == "fd"
    assert np.abs(st.derivatives - D_LINEAR).max() <= 1e-8 * np.abs(D_LINEAR).max()
    m, g, u_e = hawkmoth.mass, hawkmoth.params.gravity, tr.speed
    I = _inertia_by_links(hawkmoth, tr.kinematics)
    assert np.abs(I - st.inertia).max() <= 1e-10 * np.abs(I).max()
    Y, L, N = D_LINEAR[1], D_LINEAR[3], D_LINEAR[5]
    Ixz = np.array([[I[0, 0], I[0, 2]], [I[2, 0], I[2, 2]]])
    LN = np.linalg.solve(Ixz, np.array([[L[1], L[3], L[5]], [N[1], N[3], N[5]]]))
    A = np.array([[Y[1] / m, Y[3] / m, Y[5] / m - u_e, g],
                  [*LN[0], 0.0],
                  [*LN[1], 0.0],
                  [0.0, 1.0, 0.0, 0.0]])  # states (v, p, r, Φ)
    expected = np.sort_complex(np.linalg.eigvals(A) * st.scales.T)
    got = np.sort_complex(np.linalg.eigvals(st.lateral_block))
    assert np.abs(got - expected).max() <= 1e-8 * np.abs(expected).max()
    lam_all = np.sort_complex(st.eigenvalues)
    assert all(np.min(np.abs(lam_all - e)) <= 1e-8 * np.abs(expected).max() for e in expected)
    assert st.cross_derivatives()["relative"] == 0.0


# ---------------------------------------------------------------------------------------------
# AD against central differences
# ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("aero_name", ["qs", "qs+body"])
def test_ad_and_fd_agree_lateral_and_control(hawkmoth, trims, aero_name):
    """CasADi AD and central differences of the numpy wingbeat mean (h = 1e-4 U, 1e-4·2πf, 1e-4
    rad): O(h²) truncation; measured 3e-7 (state) and 5e-9 to 2e-8 (controls) relative;
    asserted 1e-5 and 1e-6."""
    aero = resolve_aero(aero_name, hawkmoth)
    for u in (0.0, 3.0):
        tr = trims[u]
        D_ad, G_ad = derivatives_ad(hawkmoth, tr, aero)
        D_fd = derivatives_fd(hawkmoth, tr, aero)[0]
        G_fd = control_derivatives_fd(hawkmoth, tr, aero)
        assert np.abs(D_ad - D_fd).max() <= 1e-5 * np.abs(D_ad).max()
        lat = [1, 3, 5]
        assert np.abs(D_ad[np.ix_(lat, lat)] - D_fd[np.ix_(lat, lat)]).max() \
            <= 1e-5 * np.abs(D_ad[np.ix_(lat, lat)]).max()
        assert np.abs(G_ad - G_fd).max() <= 1e-6 * np.abs(G_ad).max()


def test_control_structure_and_controllability(hawkmoth, trims):
    """Kim & Han 2013's structure: symmetric inputs move only X, Z, M, differential ones only
    Y, L, N (to 1e-12 relative); the symmetric inputs control the longitudinal modes alone
    and the differential inputs the lateral ones (PBH test per mode; Kalman rank 4 each, 8
    together)."""
    c = control(hawkmoth, trims[0.0])
    G = c.control_derivatives
    scale = np.abs(G).max()
    assert np.abs(G[np.ix_([1, 3, 5], list(SYMMETRIC_INPUTS))]).max() <= 1e-12 * scale
    assert np.abs(G[np.ix_([0, 2, 4], list(DIFFERENTIAL_INPUTS))]).max() <= 1e-12 * scale
    assert c.rank == {"all": 8, "symmetric": 4, "differential": 4}
    for md in c.modal:
        lateral = md["name"].split()[0] in ("Dutch-roll-like", "roll", "yaw", "spiral")
        assert md["controllable"]["differential"] == lateral
        assert md["controllable"]["symmetric"] == (not lateral)
        meas = np.array(list(md["measure"].values()))
        assert np.all((meas >= 0) & (meas <= 1 + 1e-12))
    cf = control(hawkmoth, trims[0.0], method="fd")
    assert np.abs(cf.b_plus - c.b_plus).max() <= 1e-6 * np.abs(c.b_plus).max()


# ---------------------------------------------------------------------------------------------
# Floquet in six degrees of freedom
# ---------------------------------------------------------------------------------------------


def test_floquet6_ad_fd_and_split(hawkmoth, trims):
    """The 8×8 monodromy: CasADi AD of the 6-dof RK4 map against central differences of
    simulate() (Pinocchio, numpy QS, RKMK4 on SE(3), both wings): measured 1.9e-9 relative,
    asserted 1e-7 (both 4th order at the trim's 80 steps); its longitudinal block is the 4-dof
    monodromy (measured 4e-12, asserted 1e-9 relative); the symmetric/antisymmetric coupling
    blocks vanish (≤ 1e-9 relative)."""
    tr = trims[0.0]
    st6 = stability(hawkmoth, tr, dof=6)
    f6 = floquet(hawkmoth, tr, averaged=st6, dof=6)
    f4 = floquet(hawkmoth, tr)
    scale = np.abs(f6.monodromy).max()
    assert np.abs(f6.monodromy[np.ix_(LON, LON)] - f4.monodromy).max() <= 1e-9 * scale
    assert f6.coupling <= 1e-9
    fd = monodromy_fd(hawkmoth, tr, resolve_aero("qs", hawkmoth))
    assert np.abs(fd - f6.monodromy).max() <= 1e-7 * scale
    mu = np.sort_complex(np.r_[f6.symmetric.multipliers, f6.antisymmetric.multipliers])
    assert np.abs(mu - np.sort_complex(f6.modes.multipliers)).max() <= 1e-9
    assert len(f6.comparison.pairs) == 8


# ---------------------------------------------------------------------------------------------
# half model against the pair (UVLM)
# ---------------------------------------------------------------------------------------------


def test_uvlm_pair_gives_the_half_model_longitudinal_numbers(hawkmoth, trims):
    """UVLMAero(half_model=False) through dof=6 against the half model through dof=4 at the QS
    trim kinematics of 1 m/s (a coarse lattice, 20 steps per wingbeat, 3-wingbeat wakes):
    every longitudinal derivative and the longitudinal eigenvalues agree to 1e-6 relative
    (the image wing and the explicit pair are the same lattice up to round-off), and the
    pair's cross-derivatives vanish."""
    from insectdyn.aero.uvlm_model import UVLMAero

    tr = dataclasses.replace(trims[1.0], n_steps=20)
    st4 = stability(hawkmoth, tr, aero=UVLMAero(nc=2, ns=4))
    st6 = stability(hawkmoth, tr, aero=UVLMAero(nc=2, ns=4, half_model=False), dof=6)
    D4 = st4.derivatives.as_matrix()
    assert np.abs(st6.derivatives[np.ix_(SYM, SYM)] - D4).max() <= 1e-6 * np.abs(D4).max()
    lam4 = np.sort_complex(st4.eigenvalues)
    lam6 = np.sort_complex(np.linalg.eigvals(st6.longitudinal_block))
    assert np.abs(lam4 - lam6).max() <= 1e-6 * np.abs(lam4).max()
    assert st6.cross_derivatives()["relative"] <= 1e-6
    with pytest.raises(ParameterError, match="half_model"):
        stability(hawkmoth, tr, aero=UVLMAero(nc=2, ns=4), dof=6)


def test_coupled_pair_dof6_decouples(hawkmoth):
    """dof=6 works with every model, the body panel method included: ``uvlm+body`` as the
    explicit pair (both wings, whole body; coarse 2 x 4 lattice, 12 x 8 body, 16 steps) at the
    QS trim kinematics of 2 m/s. The trim is symmetric, so the longitudinal-lateral
    cross-derivatives vanish (measured 1.9e-11 of the largest; asserted 1e-9) and all eight
    eigenvalues are finite."""
    from insectdyn.aero.coupled import CoupledUVLMBody

    tr = trim(hawkmoth, 2.0, n_steps=16)
    aero = CoupledUVLMBody(nc=2, ns=4, n_axial=12, n_circ=8, half_model=False)
    st = stability(hawkmoth, tr, aero=aero, dof=6)
    assert st.cross_derivatives()["relative"] <= 1e-9
    assert len(st.eigenvalues) == 8 and np.isfinite(st.eigenvalues).all()


def test_cli_stability_dof6_prints_lateral_modes(capsys):
    from insectdyn.cli import main

    assert main(["stability", "--dof", "6", "--speed", "0"]) == 0
    out = capsys.readouterr().out
    assert "roll subsidence" in out and "Dutch-roll-like oscillation" in out
    assert "controllability rank (all/symmetric/differential): 8/4/4" in out


def test_lateral_figure(hawkmoth, trims, tmp_path):
    from insectdyn.viz.lateral_figures import lateral_eigenvalue_figures, lateral_eigenvalues

    st = stability(hawkmoth, trims[0.0], dof=6)
    lam = lateral_eigenvalues(st)
    assert np.abs(np.sort_complex(lam) - np.sort_complex(np.linalg.eigvals(st.lateral_block))
                  ).max() <= 1e-12
    assert np.array_equal(lateral_eigenvalues(st.to_dict()), lam)
    paths = lateral_eigenvalue_figures([{"u_e": 0.0, "without_body": st,
                                         "with_body": st.to_dict()}], tmp_path)
    assert paths[0].is_file() and paths[0].stat().st_size > 1000


def test_floquet_control_gamma_against_simulation(hawkmoth, trims):
    """Γ = ∂z(T)/∂u of the one-wingbeat map by CasADi AD against central differences of
    simulate() with the per-side kinematics (both 4th order at 80 steps; h = 1e-5 in P):
    measured 4e-11 relative, asserted 1e-8 (the orbit returns to 3e-12, asserted 1e-10); at
    hover the unstable lateral Floquet mode is controllable by the differential inputs only
    (PBH)."""
    from insectdyn.dynamics.state import BodyState
    from insectdyn.flight.control import input_map
    from insectdyn.flight.floquet6 import _z0, floquet_control, state_maps
    from insectdyn.flight.simulate import simulate
    from insectdyn.flight.symbolic6 import per_side_kinematics, trim_controls

    tr = trims[0.0]
    fc = floquet_control(hawkmoth, tr)
    sc = stability(hawkmoth, tr).scales
    _, to_z = state_maps(tr.kinematics.body_angle, sc.U, sc.T)
    P0, E, h = trim_controls(tr.kinematics), input_map(tr.frequency_hz), 1e-5
    x0 = BodyState(tr.x0.q_base, tr.x0.v_base)

    def z_end(P):
        kin = per_side_kinematics(tr.kinematics, P)
        traj = simulate(hawkmoth, kin, "qs", t_end=kin.period, x0=x0, steps_per_cycle=tr.n_steps)
        return np.array(to_z(np.r_[traj.q[-1, 3:7], traj.v[-1, :6]])).ravel()

    cols = [(z_end(P0 + h * E[:, j]) - z_end(P0 - h * E[:, j])) / (2 * h) for j in range(7)]
    assert np.abs(np.column_stack(cols) - fc.gamma).max() <= 1e-8 * np.abs(fc.gamma).max()
    assert np.abs(_z0(x0, to_z) - z_end(P0)).max() <= 1e-10  # the orbit is periodic
    unstable_lat = [md for md in fc.modal if not md["stable"] and md["lateral_fraction"] > 0.5]
    assert len(unstable_lat) == 1
    assert unstable_lat[0]["controllable"] == {"all": True, "symmetric": False,
                                               "differential": True}


def test_mode_motion_follows_the_eigenvector(hawkmoth, trims):
    """``insectdyn view --mode``: the played body state, read back through the heading-free
    state map, is z_e + ε Re(v e^{λ⁺t⁺}) (to 1e-10), its largest angle the requested 15°, and
    its positions the trapezoidal integral of its ground velocities R v_b (with the heading
    applied: 1e-12)."""
    from insectdyn.flight.floquet6 import state_maps
    from insectdyn.viz.mode_motion import mode_trajectory

    tr = trims[0.0]
    st = stability(hawkmoth, tr, dof=6)
    traj = mode_trajectory(hawkmoth, tr, st, "Dutch-roll-like oscillation")
    md = next(m for m in st.modes if m.name == "Dutch-roll-like oscillation")
    _, to_z = state_maps(tr.kinematics.body_angle, st.scales.U, st.scales.T)
    z = np.array([np.array(to_z(np.r_[q[3:7], v[:6]])).ravel() for q, v in
                  zip(traj.q, traj.v, strict=True)])
    tp = traj.t / st.scales.T
    shape = np.real(np.asarray(md.eigenvector)[None, :] * np.exp(md.eigenvalue * tp)[:, None])
    scale = np.abs(shape[:, [0, 1, 3, 4, 7]]).max()
    ze = np.r_[0, 0, 0, tr.kinematics.body_angle, 0, 0, 0, 0]
    expected = ze + shape * np.radians(15.0) / scale
    assert np.abs(z - expected).max() <= 1e-10
    assert np.abs(z[:, [0, 1, 3, 4, 7]] - ze[[0, 1, 3, 4, 7]]).max() == pytest.approx(
        np.radians(15.0), rel=1e-12)
    R = [pin.Quaternion(q[3:7]).toRotationMatrix() for q in traj.q]
    vel = np.array([Rk @ v[:3] for Rk, v in zip(R, traj.v, strict=True)])
    dpos = np.diff(traj.q[:, :3], axis=0) / np.diff(traj.t)[:, None]
    mid = 0.5 * (vel[1:] + vel[:-1])
    assert np.abs(dpos - mid).max() <= 1e-12 * max(1.0, np.abs(vel).max())


def test_uvlm_pair_floquet_longitudinal_block_and_tumbling_orbit(hawkmoth, trims):
    """The 8×8 monodromy by differences of simulate() with the UVLM pair (coarse lattice, 20
    steps, from the wake developed over one wingbeat, at the QS hover trim state) against the
    4-dof one of the half model (floquet_numeric): the longitudinal block agrees to 1.8e-11
    relative (asserted 1e-9; the same differences, h = 1e-5, of the same lattice) and the
    coupling blocks vanish (1.8e-11, asserted 1e-9). At the QS trim of 1 m/s the UVLM body
    pitches up by ~100° in two wingbeats: not a trimmed orbit, which is an error, not a
    monodromy."""
    from insectdyn.aero.uvlm_model import UVLMAero
    from insectdyn.errors import ConvergenceError
    from insectdyn.flight.trim_numeric import floquet_numeric

    tr = dataclasses.replace(trims[0.0], n_steps=20)
    f4 = floquet_numeric(hawkmoth, tr, UVLMAero(nc=2, ns=4))
    P = monodromy_fd(hawkmoth, tr, UVLMAero(nc=2, ns=4, half_model=False))
    assert np.abs(P[np.ix_(LON, LON)] - f4.monodromy).max() <= 1e-9 * np.abs(f4.monodromy).max()
    assert max(np.abs(P[np.ix_(LON, LAT)]).max(), np.abs(P[np.ix_(LAT, LON)]).max()) \
        <= 1e-9 * np.abs(P).max()
    with pytest.raises(ConvergenceError, match="not periodic"):
        monodromy_fd(hawkmoth, dataclasses.replace(trims[1.0], n_steps=20),
                     UVLMAero(nc=2, ns=4, half_model=False))


@pytest.mark.slow
def test_uvlm_pair_floquet_at_the_uvlm_hover_orbit(hawkmoth):
    """The 8×8 Floquet analysis of the UVLM's own periodic hover trim (default lattice 4 × 8,
    40 steps; ~35 s of CPU): the monodromy by differences of simulate() converges with the step
    (h = 1e-5 against 1e-6: 2.9e-7 relative, asserted 1e-5), its longitudinal block is the half
    model's 4-dof monodromy at that orbit (asserted 1e-9) and the coupling blocks vanish
    (8e-11, asserted 1e-9)."""
    from insectdyn.aero.uvlm_model import UVLMAero
    from insectdyn.flight.trim_numeric import floquet_numeric

    tr = trim(hawkmoth, 0.0, aero=UVLMAero().bind(hawkmoth))
    assert tr.converged and tr.method == "periodic"
    fl = floquet(hawkmoth, tr, aero=UVLMAero(half_model=False).bind(hawkmoth), dof=6)
    P = fl.monodromy
    P6 = monodromy_fd(hawkmoth, tr, UVLMAero(half_model=False).bind(hawkmoth), rel_step=1e-6)
    assert np.abs(P6 - P).max() <= 1e-5 * np.abs(P).max()
    f4 = floquet_numeric(hawkmoth, tr, UVLMAero().bind(hawkmoth))
    assert np.abs(P[np.ix_(LON, LON)] - f4.monodromy).max() <= 1e-9 * np.abs(f4.monodromy).max()
    assert fl.coupling <= 1e-9

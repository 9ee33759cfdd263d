"""Six-degree-of-freedom cycle-averaged stability: the lateral-directional modes beside the
paper's longitudinal ones (``insectdyn.stability(..., dof=6)``).

Axes. The linearisation frame F is the paper's: flight-mechanics axes (x forward, y right,
z down) fixed to the body but aligned with the ground at trim, i.e. the body frame turned by
the trim body angle χ about y (Θ_e = 0, Φ_e = 0 in F; the flight velocity u_e along x_F). From
Pinocchio's body frame b (x forward, y left, z up) a vector goes to F by C = S R_y(ψ_e), with
S = diag(1, −1, −1) and ψ_e = −χ (:func:`trim_frame`).

Cycle-average linearisation (the 3-D form of the longitudinal one of the paper's §2.3.3): the
body is held at the trim attitude and moves over one wingbeat with the constant velocity
(u_e + δu, δv, δw) in F and the constant body angular velocity (δp, δq, δr) (F components),
the wings following the trim kinematics; the derivatives are those of the wingbeat-mean wrench
(X, Y, Z, L, M, N) in F about the body origin. Holding the attitude while rotating is the usual
cycle-average model of a rotation rate (the aerodynamic load sees the rate, the attitude change
over one beat is second order); gravity enters only through the attitude (Φ, Θ).

The linear equations about a symmetric trim (Θ_e = Φ_e = 0, w_e = 0), state
x = (δu, δw, δq, δΘ, δv, δp, δr, δΦ), are the rigid-body equations m(V̇ + ω×V) = F + mg,
I ω̇ + ω×Iω = M, linearised (Etkin & Reid, Dynamics of Flight, 1996, §4.9):

    δu̇ = δX/m − g δΘ,       δẇ = δZ/m + u_e δq,       δv̇ = δY/m − u_e δr + g δΦ,
    (δṗ, δq̇, δṙ) = I⁻¹ (δL, δM, δN),        δΘ̇ = δq,   δΦ̇ = δp,

with δX = Σ_j X_j δx_j over all six velocities (so the longitudinal–lateral cross-derivatives,
zero for a symmetric trim, are kept and reported), I the wingbeat-mean inertia tensor of the
whole insect about its centre of mass in F (I_x, I_z and the product I_xz ≠ 0 of the tilted
body; the yy entry is the paper's I_y of :func:`~insectdyn.flight.averaging.reference_scales`).
The heading ψ and the position are neutral and left out. As for A⁺, the body's added-mass
acceleration (``qs+body``) is not in m and I.

Nondimensional form (eq. 17 extended): t⁺ = t/T, δu⁺, δv⁺, δw⁺ = δ(u, v, w)/U, δp⁺, δq⁺, δr⁺
= δ(p, q, r) T, angles as they are; A⁺ = T D A D⁻¹ with D = diag(1/U, 1/U, T, 1, 1/U, T, T, 1),
whose longitudinal block is the paper's eq. 19. Nondimensional derivatives: forces by ρU²S
(per velocity ρUS, per rate ρU²ST), the pitching moment by ρU²S c̄ (the paper), the rolling and
yawing moments by ρU²S R with R the wing length: the lever arm of the wing forces about the roll
and yaw axes is spanwise (r₂ ≈ 0.5 R), not chordwise, so R keeps L⁺, N⁺ of order one (the
eigenvalues do not depend on the choice; the inertias are scaled by the same length,
I_x⁺ = I_x/(ρU²S R T²)).

Modes are named by eigenvector content (:func:`name_modes`): a mode whose nondimensional
eigenvector lies mostly in (δv⁺, δp⁺, δr⁺, δΦ) is lateral, and a lateral mode is a
'Dutch-roll-like oscillation' (complex pair), a 'roll' or 'yaw' subsidence/divergence (real, the
rates p or r dominate the angle Φ) or 'spiral' (real, the bank angle dominates: slow).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
import pinocchio as pin

from insectdyn.aero.base import AeroModel, resolve_aero
from insectdyn.dynamics.multibody import full_state
from insectdyn.errors import ParameterError
from insectdyn.flight.averaging import (
    DevelopedWake,
    develop_wake,
    reference_scales,
    tethered_average_6dof,
)
from insectdyn.flight.casadi_trim import casadi_model
from insectdyn.flight.differences import DerivativeConvergence, central_differences
from insectdyn.flight.modes import Mode, ReferenceScales, _kind, _make_mode, _names_for
from insectdyn.flight.results import (
    WAKE_WINGBEATS,
    Progress,
    TrimResult,
    check_fd_wake,
    derivative_method,
    no_progress,
)
from insectdyn.flight.symbolic6 import (
    CONTROL_NAMES,
    build_wingbeat_map6,
    per_side_kinematics,
    trim_controls,
)
from insectdyn.model.urdf import InsectModel

STATE_NAMES_6 = ("du+", "dw+", "dq+", "dTheta", "dv+", "dp+", "dr+", "dPhi")
"""State order of the 8×8 system: the paper's longitudinal four, then the lateral four."""
LONGITUDINAL = (0, 1, 2, 3)
LATERAL = (4, 5, 6, 7)
VELOCITY_NAMES = ("u", "v", "w", "p", "q", "r")
WRENCH_NAMES = ("X", "Y", "Z", "L", "M", "N")
DERIVATIVE_NAMES_6 = [f"{w}_{v}" for w in WRENCH_NAMES for v in VELOCITY_NAMES]
"""Names of the 36 entries of D (row-major: rows X..N, columns u..r)."""
_SYM_VEL, _ANTI_VEL = (0, 2, 4), (1, 3, 5)  # (u, w, q) and (v, p, r) in VELOCITY_NAMES order
_SYM_W, _ANTI_W = (0, 2, 4), (1, 3, 5)  # (X, Z, M) and (Y, L, N)
S_FLIP = np.diag([1.0, -1.0, -1.0])


def trim_frame(body_angle: float) -> np.ndarray:
    """C (3×3): body-frame (Pinocchio) components → F components at the trim body angle χ."""
    psi = -body_angle
    c, s = math.cos(psi), math.sin(psi)
    return S_FLIP @ np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def trim_quaternion(body_angle: float) -> np.ndarray:
    """The trim attitude (xyzw): the rotation ψ_e = −χ about +y_G."""
    return np.array([0.0, math.sin(-body_angle / 2), 0.0, math.cos(-body_angle / 2)])


def mean_inertia_f(model: InsectModel, tr_kin, n: int = 32) -> np.ndarray:
    """Wingbeat-mean rotational inertia (3×3) of the whole insect about its centre of mass, in
    F axes (as :func:`reference_scales` samples its I_y: 32 phases)."""
    m = model.pin_model
    d = m.createData()
    acc = np.zeros((3, 3))
    for tau in np.arange(n) / n:
        q, _, _ = full_state(model, pin.neutral(m)[:7], np.zeros(6),
                             tr_kin.evaluate(tau * tr_kin.period))
        pin.crba(m, d, q)
        acc += d.Ycrb[1].inertia
    C = trim_frame(tr_kin.body_angle)
    return C @ (acc / n) @ C.T


def _check_pair(aero: str | AeroModel, model: InsectModel) -> AeroModel:
    """Both wings: a half (mirror-image) model cannot see an asymmetric perturbation. A name
    whose default is a half model (``uvlm``) gets its explicit pair."""
    resolved = resolve_aero(aero, model)
    if getattr(resolved, "half_model", False):
        if isinstance(aero, str):
            return type(resolved)(half_model=False).bind(model)
        raise ParameterError(f"aero: {resolved.name} with half_model=True sees only symmetric "
                             "motion; dof=6 needs both wings (half_model=False)")
    return resolved


# --------------------------------------------------------------------------------------------
# derivatives
# --------------------------------------------------------------------------------------------


def _wrench_f(C, W, xp=np):
    if xp is np:
        return np.r_[C @ W[:3], C @ W[3:]]
    return ca.vertcat(ca.DM(C) @ W[0:3], ca.DM(C) @ W[3:6])


def derivatives_ad(model: InsectModel, tr: TrimResult, aero: AeroModel
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(D, G): ∂(X, Y, Z, L, M, N)/∂(u, v, w, p, q, r) (6×6, SI, F axes) and the control
    derivatives ∂(X..N)/∂P (6×7, P of :data:`CONTROL_NAMES`), by CasADi AD of the wingbeat
    mean."""
    kin = tr.kinematics
    wm = build_wingbeat_map6(model, kin, casadi_model(aero, model), n_steps=tr.n_steps)
    C = trim_frame(kin.body_angle)
    d, P = ca.MX.sym("d", 6), ca.MX.sym("P", 7)
    vel_g = ca.DM(S_FLIP) @ ca.vertcat(tr.speed + d[0], d[1], d[2])
    W = wm.tethered(vel_g, ca.DM(C.T) @ d[3:6], ca.DM(trim_quaternion(kin.body_angle)), P)
    WF = _wrench_f(C, W, ca)
    J = ca.Function("J6", [d, P], [ca.jacobian(WF, d), ca.jacobian(WF, P)])
    D, G = J(np.zeros(6), trim_controls(kin))
    return np.array(D), np.array(G)


def _mean_f(model, tr, kin, aero, x6, start: DevelopedWake | None = None) -> np.ndarray:
    C = trim_frame(tr.kinematics.body_angle)
    vel_g = S_FLIP @ np.array([tr.speed + x6[0], x6[1], x6[2]])
    n_cycles = 1 if (start is not None or not aero.stateful) else WAKE_WINGBEATS
    W = tethered_average_6dof(model, kin, aero, vel_g, C.T @ x6[3:6],
                              trim_quaternion(tr.kinematics.body_angle), tr.n_steps,
                              n_cycles, start)
    return _wrench_f(C, W)


def derivatives_fd(model: InsectModel, tr: TrimResult, aero: AeroModel, step: float = 1e-4,
                   progress: Progress = no_progress, fd_wake: str = "rest"
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(D(h), D(2h)) (6×6, as :func:`derivatives_ad`) by central differences of the numpy
    wingbeat mean (:func:`~insectdyn.flight.differences.central_differences`); relative step
    ``step`` of U (velocities) and of 2πf (rates), and ``fd_wake``, as the 4-dof path
    (:func:`insectdyn.flight.stability.stability`)."""
    scales = reference_scales(model, tr.kinematics)
    h = step * np.array([scales.U] * 3 + [2 * math.pi * tr.frequency_hz] * 3)
    start = None
    if aero.stateful and check_fd_wake(fd_wake) == "developed":
        progress(f"stability: base wake over {WAKE_WINGBEATS} wingbeats")
        start = develop_wake(model, tr.kinematics, aero, S_FLIP @ np.array([tr.speed, 0, 0]),
                             np.zeros(3), trim_quaternion(tr.kinematics.body_angle),
                             tr.n_steps, WAKE_WINGBEATS - 1)[1]
    return central_differences(lambda e: _mean_f(model, tr, tr.kinematics, aero, e, start), h,
                               [f"d{n}" for n in VELOCITY_NAMES], progress)


def control_derivatives_fd(model: InsectModel, tr: TrimResult, aero: AeroModel,
                           step: float = 1e-4, progress: Progress = no_progress) -> np.ndarray:
    """G (6×7, as :func:`derivatives_ad`) by central differences of the numpy wingbeat mean
    with the per-side kinematics (steps: ``step``·f for f, ``step`` rad for the angles and
    ``step`` for the amplitude factors)."""
    P0 = trim_controls(tr.kinematics)
    h = step * np.array([tr.frequency_hz, 1, 1, 1, 1, 1, 1])
    cols = []
    for j in range(7):
        progress(f"control column {j + 1}/7 ({CONTROL_NAMES[j]}, central differences)")
        e = np.zeros(7)
        e[j] = h[j]
        vals = [_mean_f(model, tr, per_side_kinematics(tr.kinematics, P0 + s * e), aero,
                        np.zeros(6)) for s in (1, -1)]
        cols.append((vals[0] - vals[1]) / (2 * h[j]))
    return np.array(cols).T


# --------------------------------------------------------------------------------------------
# the 8×8 system
# --------------------------------------------------------------------------------------------

_VEL_ROW = {0: 0, 1: 4, 2: 1}  # F velocity component -> state index (u, v, w)
_RATE_ROW = {0: 5, 1: 2, 2: 6}  # (p, q, r)
_VEL_STATE = (0, 4, 1, 5, 2, 6)  # state index of (u, v, w, p, q, r)


def system_matrix(D: np.ndarray, m: float, inertia: np.ndarray, g: float, u_e: float
                  ) -> np.ndarray:
    """Dimensional A (8×8) of ẋ = A x, x = (δu, δw, δq, δΘ, δv, δp, δr, δΦ) (module docstring)
    from the derivatives D (6×6, rows X..N, columns u..r), the mass, the F-axes inertia tensor
    about the centre of mass, gravity and the trim speed u_e."""
    A = np.zeros((8, 8))
    Iinv = np.linalg.inv(inertia)
    mom = Iinv @ D[3:6]
    for j, col in enumerate(_VEL_STATE):
        for k in range(3):
            A[_VEL_ROW[k], col] = D[k, j] / m
            A[_RATE_ROW[k], col] = mom[k, j]
    A[0, 3] -= g  # δu̇: −g δΘ
    A[1, 2] += u_e  # δẇ: +u_e δq
    A[4, 6] -= u_e  # δv̇: −u_e δr
    A[4, 7] += g  # δv̇: +g δΦ
    A[3, 2] = 1.0  # δΘ̇ = δq
    A[7, 5] = 1.0  # δΦ̇ = δp
    return A


def state_scale(scales: ReferenceScales) -> np.ndarray:
    """diag of D, x⁺ = D x: (1/U, 1/U, T, 1, 1/U, T, T, 1)."""
    U, T = scales.U, scales.T
    return np.array([1 / U, 1 / U, T, 1.0, 1 / U, T, T, 1.0])


def nondimensional_derivatives(D: np.ndarray, scales: ReferenceScales, R: float) -> np.ndarray:
    """D⁺ (module docstring): forces by ρU²S, M by ρU²S c̄, L and N by ρU²S R; per velocity
    U, per rate 1/T."""
    q = scales.rho * scales.U**2 * scales.S
    row = np.array([q, q, q, q * R, q * scales.c_bar, q * R])
    col = np.array([scales.U] * 3 + [1 / scales.T] * 3)
    return D / row[:, None] * col[None, :]


# --------------------------------------------------------------------------------------------
# modes
# --------------------------------------------------------------------------------------------


def lateral_fraction(vec: np.ndarray) -> float:
    """Share of the (nondimensional) eigenvector in the lateral states (δv⁺, δp⁺, δr⁺, δΦ)."""
    a = np.abs(np.asarray(vec)) ** 2
    return float(a[list(LATERAL)].sum() / a.sum())


def _lateral_name(lam: complex, vec: np.ndarray) -> str:
    if lam.imag != 0.0:
        return "Dutch-roll-like oscillation"
    kind = "subsidence" if lam.real < 0 else "divergence"
    v, p, r, phi = np.abs(vec[list(LATERAL)])
    if max(p, r) <= phi:
        return f"spiral {kind}"
    return f"{'roll' if p >= r else 'yaw'} {kind}"


def name_modes(A_plus: np.ndarray, scales: ReferenceScales | None = None) -> list[Mode]:
    """The modes of the 8×8 A⁺, named by eigenvector content (module docstring): longitudinal
    ones as :func:`~insectdyn.flight.modes.analyse_modes` names them (normalised by δΘ),
    lateral ones roll/yaw/spiral/Dutch-roll-like (normalised by δΦ, else the largest entry)."""
    lam, V = np.linalg.eig(A_plus)
    tol = 1e-12 * max(1.0, float(np.max(np.abs(A_plus))))
    groups: dict[tuple[str, str], list[int]] = {}
    for k in range(8):
        if lam[k].imag < 0:
            continue
        lat = lateral_fraction(V[:, k]) > 0.5
        if lat:
            key = ("lateral", _lateral_name(complex(lam[k]), V[:, k]))
        else:
            re, im = lam[k].real, lam[k].imag
            kind = ("neutral" if im == 0 else "oscillatory") if abs(re) <= tol else (
                "oscillatory" if im != 0 else ("subsidence" if re < 0 else "divergence"))
            key = ("longitudinal", kind)
        groups.setdefault(key, []).append(k)
    modes = []
    for (family, base), idx in sorted(groups.items(), key=_group_order):
        idx = sorted(idx, key=lambda k: -abs(lam[k]))
        if family == "longitudinal":
            names = _names_for(base, len(idx))
        else:
            names = [base] if len(idx) == 1 else [f"{base} {j + 1}" for j in range(len(idx))]
        for name, k in zip(names, idx, strict=True):
            kind = _kind(complex(lam[k]), tol)
            modes.append(_make_mode(name, kind, complex(lam[k]), V[:, k], STATE_NAMES_6,
                                    7 if family == "lateral" else 3, tol, scales))
    return modes


def _group_order(item) -> tuple:
    (family, base), _ = item
    if family == "longitudinal":  # as analyse_modes orders them
        return (0, ("subsidence", "oscillatory", "divergence", "neutral").index(base), "")
    return (1, 0, base)


# --------------------------------------------------------------------------------------------
# result and front door
# --------------------------------------------------------------------------------------------


@dataclass
class StabilityResult6:
    """Six-degree-of-freedom cycle-averaged stability at one trim (module docstring).

    ``derivatives``: D (6×6, SI, rows X, Y, Z, L, M, N, columns u, v, w, p, q, r, F axes);
    ``derivatives_nd``: D⁺; ``a_plus``: the 8×8 A⁺ in :data:`STATE_NAMES_6` order;
    ``inertia``: the F-axes inertia tensor about the centre of mass; ``control_derivatives``:
    ∂(X..N)/∂P (6×7, SI per unit of P) when computed (AD gives them with the derivatives);
    ``convergence``: the step convergence of difference derivatives (None for AD).
    """

    speed: float
    aero: str
    method: str
    derivatives: np.ndarray
    derivatives_nd: np.ndarray
    a_plus: np.ndarray
    modes: list
    scales: ReferenceScales
    inertia: np.ndarray
    wing_length: float
    control_derivatives: np.ndarray | None = None
    convergence: DerivativeConvergence | None = None

    @property
    def derivative_warning(self) -> str | None:
        """None, or a warning naming the difference derivatives that do not converge in the
        step (then A⁺ and its eigenvalues are not to be trusted)."""
        return None if self.convergence is None else self.convergence.warning

    @property
    def eigenvalues(self) -> np.ndarray:
        """All eight eigenvalues of A⁺ (per wingbeat, t⁺ = t/T)."""
        return np.linalg.eigvals(self.a_plus)

    @property
    def eigenvectors(self) -> np.ndarray:
        """Right eigenvectors (columns) of A⁺, in the order of :attr:`eigenvalues`."""
        return np.linalg.eig(self.a_plus)[1]

    @property
    def longitudinal_block(self) -> np.ndarray:
        return self.a_plus[np.ix_(LONGITUDINAL, LONGITUDINAL)]

    @property
    def lateral_block(self) -> np.ndarray:
        return self.a_plus[np.ix_(LATERAL, LATERAL)]

    def cross_derivatives(self) -> dict[str, float]:
        """The longitudinal–lateral cross-derivatives, nondimensional: each of ∂(X, Z, M)/∂(v,
        p, r) and ∂(Y, L, N)/∂(u, w, q) by name, and ``relative``: their largest magnitude over
        the largest derivative (zero to round-off for a symmetric trim)."""
        Dn = self.derivatives_nd
        out = {}
        for rows, cols in ((_SYM_W, _ANTI_VEL), (_ANTI_W, _SYM_VEL)):
            for i in rows:
                for j in cols:
                    out[f"{WRENCH_NAMES[i]}_{VELOCITY_NAMES[j]}"] = float(Dn[i, j])
        out["relative"] = max(abs(v) for v in out.values()) / float(np.abs(Dn).max())
        return out

    def to_dict(self) -> dict[str, Any]:
        from insectdyn.flight.modes import modes_to_dict

        def named(M):
            return {f"{WRENCH_NAMES[i]}_{VELOCITY_NAMES[j]}": float(M[i, j])
                    for i in range(6) for j in range(6)}

        return {"speed": self.speed, "aero": self.aero, "method": self.method, "dof": 6,
                "state_names": list(STATE_NAMES_6),
                "derivatives_SI": named(self.derivatives),
                "derivatives_nd": named(self.derivatives_nd),
                "cross_derivatives": self.cross_derivatives(),
                "a_plus": self.a_plus.tolist(),
                "eigenvalues": [[float(z.real), float(z.imag)] for z in self.eigenvalues],
                "modes": modes_to_dict(self.modes), "scales": self.scales.to_dict(),
                "inertia_F": self.inertia.tolist(), "wing_length": self.wing_length,
                "control_derivatives": None if self.control_derivatives is None
                else self.control_derivatives.tolist(),
                "derivative_convergence": None if self.convergence is None
                else self.convergence.to_dict(),
                "derivative_warning": self.derivative_warning}


def stability6(model: InsectModel, trim_result: TrimResult, aero: str | AeroModel = "qs",
               method: str | None = None, step: float = 1e-4,
               progress: Progress = no_progress, fd_wake: str = "rest") -> StabilityResult6:
    """Six-degree-of-freedom cycle-averaged stability at a (symmetric) trim; the front door is
    ``insectdyn.stability(..., dof=6)``. ``method``: ``"ad"`` (CasADi, models with a CasADi
    form, the default for them) or ``"fd"`` (central differences, relative step ``step``, each
    column also at 2h: ``convergence`` and ``derivative_warning`` of the result, and
    ``fd_wake``, as for ``dof=4``)."""
    check_fd_wake(fd_wake)
    resolved = _check_pair(aero, model)
    method = derivative_method(resolved.has_casadi_form, method, step)
    G = D2 = None
    if method == "ad":
        progress("stability columns, 6 dof (AD)")
        D, G = derivatives_ad(model, trim_result, resolved)
    else:
        D, D2 = derivatives_fd(model, trim_result, resolved, step, progress, fd_wake)
    scales = reference_scales(model, trim_result.kinematics)
    R = model.geometry.planform.span
    conv = None if D2 is None else DerivativeConvergence(
        step, DERIVATIVE_NAMES_6, nondimensional_derivatives(D, scales, R),
        nondimensional_derivatives(D2, scales, R))
    inertia = mean_inertia_f(model, trim_result.kinematics)
    A = system_matrix(D, scales.m, inertia, scales.g, trim_result.speed)
    Ds = state_scale(scales)
    A_plus = scales.T * (Ds[:, None] * A / Ds[None, :])
    return StabilityResult6(trim_result.speed, resolved.name, method, D,
                            nondimensional_derivatives(D, scales, R), A_plus,
                            name_modes(A_plus, scales), scales, inertia, R, G, conv)

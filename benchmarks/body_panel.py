"""Body panel method cost against one wing-only UVLM time step (issue 10, Performance).

Times, for the hawkmoth body meshed with about 1000 panels (``body_mesh(model, 40, 24)``):

- the influence matrices and LU factorisation (once per run: the body is rigid),
- one steady solve (σ, then μ by the stored LU) and the surface velocity / pressure / loads,
- one unsteady step (:meth:`PanelBodyState.step`: solve + eq. 11 with ∂Φ/∂t),
- the body's sources and doublets on the wing collocation points (body-on-wing),
- the wings' bound rings and wakes on the body's collocation points (wing-and-wake-on-body),

and prints each as a ratio to the baseline measured in the same run: one UVLM time step of the
hawkmoth wing pair at the study's resolution (``UVLMModel`` default 4 x 8 panels a wing,
40 steps a wingbeat, free wake after one wingbeat), hover kinematics of
``benchmarks/uvlm_scaling.py``.  Not timed here (they belong to the coupled model): the wake's
potential on the body (eq. 10) and a joint wing-body solve.

Then (``--coupled``) the coupled model ``aero="uvlm+body"`` (:mod:`insectdyn.aero.coupled`)
against ``aero="uvlm"``, both the half model at the study's resolution (4 x 8 panels a wing,
40 steps a wingbeat), tethered at 4 m/s with the quasi-steady trim kinematics, marched in
lockstep (a step of each in turn, so that the shared machine's slow moments fall on both): the
median of the per-step time ratios in the third wingbeat for several body meshes, with the
breakdown of the body's share
(body-on-wing, wing-and-wake-on-body incl. the wake potential of eq. 10, the joint solve, the
pressure of eq. 11), and the body loads' convergence with the panel count (wingbeat means of
the third wingbeat).  ``--means``: the tethered wingbeat means at 2 and 4 m/s, uvlm against
uvlm+body (wing force and moment, the body's own force and pitching moment).

Usage::

    NUMBA_NUM_THREADS=1 .venv/bin/python benchmarks/body_panel.py [--coupled] [--means]
    ... --coupled --mesh 32x20 --mesh 24x16:line --mesh 32x20:0.25   (only these rows;
        a number after the colon: the wake multipole's opening criterion wake_theta)
    ... --cpu   (process CPU time instead of wall clock, for a loaded shared machine)

Wall-clock medians; numba compilation is excluded by a warm-up call of everything.
"""

from __future__ import annotations

import os
import sys
import time

# one BLAS thread: on a shared 2-core machine a threaded OpenBLAS matvec of 960 x 960 took
# 20 ms instead of 0.9 ms (measured); the UVLM baseline uses its own numba LU anyway
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np

from insectdyn.aero import kernels
from insectdyn.aero.lattice import Lattice
from insectdyn.aero.mesh import body_mesh
from insectdyn.aero.panel import PanelBody
from insectdyn.aero.uvlm import UVLMSolver
from insectdyn.model import WingPlanform, load_model

FREQ = 26.0
NPER = 40
M = np.diag([1.0, -1.0, 1.0])
RHO = 1.225  # assumed: ISA sea level, as the parameter file


def _rot(axis: int, a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    r = np.eye(3)
    r[i, i], r[i, j], r[j, i], r[j, j] = c, -s, s, c
    return r


def hover_pair(t: float, hinge: np.ndarray):
    """Hover kinematics of benchmarks/uvlm_scaling.py (sweep ±55°, rotation 45°), both wings,
    hinges at the model's hinge points."""
    w = 2 * np.pi * FREQ
    sw, ro = np.radians(55.0), np.radians(45.0)
    phi, dphi = -sw * np.cos(w * t), sw * w * np.sin(w * t)
    th, dth = np.pi / 2 - ro * np.sin(w * t), -ro * w * np.cos(w * t)
    rz = _rot(2, -phi)
    om = -dphi * np.array([0.0, 0.0, 1.0]) - dth * (rz @ np.array([0.0, 1.0, 0.0]))
    left = (rz @ _rot(1, -th), hinge, om, np.zeros(3))
    right = (M @ left[0] @ M, M @ hinge, -M @ om, np.zeros(3))
    return [left, right]


def median_time(fn, n: int) -> float:
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def ring_segments(solver: UVLMSolver):
    """Bound vortex rings of all wings as segments (start, end, circulation)."""
    quads = np.concatenate(solver.panel_vertices())
    gam = np.concatenate([g.ravel() for g in solver.circulation])
    start = quads.reshape(-1, 3)
    end = np.roll(quads, -1, axis=1).reshape(-1, 3)
    return start, end, np.repeat(gam, 4)


def main() -> None:
    model = load_model()
    pf = WingPlanform.from_parameters(model.params.wing)
    keep = pf.chord > 0
    lat = Lattice.from_planform(pf.y[keep], pf.x_le[keep], pf.x_te[keep], 4, 8)
    lats = [lat, lat.mirrored()]
    hinge = model.hinge_b("left")
    dt = 1.0 / (FREQ * NPER)

    # baseline: wing-only UVLM step with one wingbeat of free wake
    solver = UVLMSolver(lats)
    for k in range(NPER):
        solver.step(k * dt, hover_pair(k * dt, hinge), dt)
    k0 = NPER
    step_times = []
    for k in range(k0, k0 + 10):
        t0 = time.perf_counter()
        solver.step(k * dt, hover_pair(k * dt, hinge), dt)
        step_times.append(time.perf_counter() - t0)
    t_uvlm = float(np.median(step_times))
    wake_seg, wake_gam = solver.wake_segments()
    s0, s1, sg = ring_segments(solver)
    seg_a = np.concatenate([wake_seg[:, 0], s0])
    seg_b = np.concatenate([wake_seg[:, 1], s1])
    seg_g = np.concatenate([wake_gam, sg])
    core2 = np.full(len(seg_g), (0.05 * pf.mean_chord) ** 2)  # assumed: a small core
    wing_pts = np.concatenate(solver.panel_vertices()).mean(axis=1)

    mesh = body_mesh(model, 40, 24)
    PanelBody(mesh)  # warm-up (compiles the kernels)
    t_build = median_time(lambda: PanelBody(mesh), 3)
    body = PanelBody(mesh)
    w = np.array([-2.0, 0.0, 0.3])
    res = body.steady(w, rho=RHO)
    vb = body.body_velocity(-w, np.zeros(3))

    def solve():
        sigma = mesh.normals @ -w
        return sigma, body.solve_mu(sigma)

    t_solve = median_time(solve, 20)
    zero = np.zeros_like(res.mu)
    t_press = median_time(lambda: body._result(res.sigma, res.mu, vb, zero, RHO), 20)
    state = body.unsteady(rho=RHO)
    clock = iter(np.arange(1000) * dt)
    state.step(next(clock), -w)
    t_step = median_time(lambda: state.step(next(clock), -w), 20)
    body.induced_velocity(wing_pts, res.sigma, res.mu)
    t_b2w = median_time(lambda: body.induced_velocity(wing_pts, res.sigma, res.mu), 20)
    cen = np.ascontiguousarray(mesh.centroids)
    kernels.induced_velocity(cen, seg_a, seg_b, seg_g, core2)
    t_w2b = median_time(lambda: kernels.induced_velocity(cen, seg_a, seg_b, seg_g, core2), 10)

    print(f"baseline: UVLM wing pair 4x8, wake {solver.wake_size()} rings "
          f"({len(seg_g)} segments incl. bound rings): {t_uvlm * 1e3:.2f} ms/step")
    print(f"body: {mesh.n_panels} panels ({int((mesh.panels[:, 3] < 0).sum())} triangles)")
    rows = [
        ("influence matrices + LU (once per run)", t_build),
        ("steady solve (sigma, mu by LU)", t_solve),
        ("surface velocity + pressure + loads", t_press),
        ("unsteady step (solve + eq. 11 + loads)", t_step),
        (f"body on {len(wing_pts)} wing collocation points", t_b2w),
        (f"wings + wake on {mesh.n_panels} body points", t_w2b),
    ]
    for label, t in rows:
        print(f"  {label:<44} {t * 1e3:9.3f} ms  = {t / t_uvlm:7.3f} x UVLM step")
    per_step = t_step + t_b2w + t_w2b
    print(f"  {'per-step body cost (step + both couplings)':<44} {per_step * 1e3:9.3f} ms  = "
          f"{per_step / t_uvlm:7.3f} x UVLM step (target <= 0.5)")


def tethered(model, kin, aero, speed: float, n_per: int, n_cycles: int):
    """Tethered march (attitude of the trim, speed ``speed``): per-step wall times and the mean
    over the last wingbeat of the wings' wrench and the body's (body frame, about the body
    origin; joint 1 carries the body's)."""
    times, means = lockstep(model, kin, [aero], speed, n_per, n_cycles)
    return times[0], *means[0]


def lockstep(model, kin, aeros, speed: float, n_per: int, n_cycles: int):
    """:func:`tethered` for several models marched side by side, one step of each in turn, so
    that a slow moment of the shared machine falls on all of them alike: times ``(k, steps)``
    and per model (wings' wrench, body's wrench), last-wingbeat means."""
    import pinocchio as pin

    from insectdyn.dynamics.multibody import full_state

    m, d = model.pin_model, model.pin_model.createData()
    R = pin.utils.rpyToMatrix(0.0, -kin.body_angle, 0.0)
    quat = pin.Quaternion(R).coeffs()
    vel = np.array([speed, 0.0, 0.0])
    v_b = np.r_[R.T @ vel, np.zeros(3)]
    dt = kin.period / n_per
    for aero in aeros:
        aero.reset(dt)
    times = np.zeros((len(aeros), n_per * n_cycles))
    wing, body = np.zeros((len(aeros), 6)), np.zeros((len(aeros), 6))
    for k in range(n_per * n_cycles):
        t = k * dt
        q, v, _ = full_state(model, np.r_[vel * t, quat], v_b, kin.evaluate(t))
        last = k >= n_per * (n_cycles - 1)
        if last:
            pin.forwardKinematics(m, d, q)
        for i, aero in enumerate(aeros):
            if k == n_per * (n_cycles - 1) and hasattr(aero, "coupling"):
                aero.coupling.timings.clear()  # the breakdown of the last wingbeat
            t0 = time.perf_counter()
            aero.commit(t, q, v)
            times[i, k] = time.perf_counter() - t0
            w = aero.wrenches(t, q, v, None, d)
            if last:
                body[i] += w[1]
                for jid in range(2, m.njoints):
                    if np.any(w[jid]):
                        wing[i] += d.oMi[1].actInv(d.oMi[jid]).act(pin.Force(w[jid])).vector
    return times, [(wing[i] / n_per, body[i] / n_per) for i in range(len(aeros))]


_MESHES = ((12, 8, "doublet"), (24, 16, "doublet"), (32, 20, "doublet"), (40, 24, "doublet"),
           (24, 16, "line"), (32, 20, "0.25"))


def coupled(meshes=_MESHES) -> None:
    import insectdyn
    from insectdyn.aero.coupled import CoupledUVLMBody
    from insectdyn.aero.uvlm_model import UVLMAero

    model = load_model()
    kin = insectdyn.trim(model, 4.0, aero="qs").kinematics
    last = slice(2 * NPER, 3 * NPER)
    uv = UVLMAero().bind(model)
    tethered(model, kin, uv, 4.0, NPER, 1)  # warm-up
    print("uvlm half model 4x8, 3rd wingbeat, marched in lockstep with each row (one step of "
          "each in turn: the machine is shared); ratio = median of the per-step ratios")
    print("uvlm+body                       uvlm ms  ms/step  ratio  body-on-wing  "
          "wing+wake-on-body  solve  pressure  body-on-wake  push-out  | body F_x, F_z (mN), "
          "M_y (uN m), 3rd wingbeat mean")
    for na, nc, wp in meshes:
        theta = None if wp in ("doublet", "line") else float(wp)  # a number: wake_theta
        kw = {} if theta is None else {"wake_theta": theta, "wake_potential": "doublet"}
        cb = CoupledUVLMBody(n_axial=na, n_circ=nc, **{"wake_potential": wp, **kw}).bind(model)
        tethered(model, kin, cb, 4.0, 10, 1)  # warm-up
        times, means = lockstep(model, kin, [uv, cb], 4.0, NPER, 3)
        tu, tc = times[0, last], times[1, last]
        wb = means[1][1]
        tm = {k: v / NPER * 1e3 for k, v in cb.coupling.timings.items()}
        print(f"  {na:>2}x{nc:<2} {cb.panel_body.mesh.n_panels:>4} panels, {wp:<7}: "
              f"{np.median(tu) * 1e3:7.2f}  {np.median(tc) * 1e3:7.2f}  "
              f"{np.median(tc / tu):5.2f}  {tm['body-on-wing']:8.2f}  "
              f"{tm['wing-and-wake-on-body']:12.2f}  {tm['solve']:9.2f}  {tm['pressure']:6.2f}"
              f"  {tm.get('body-on-wake', 0.0):9.2f}  {tm.get('push-out', 0.0):8.2f}"
              f"   | {wb[0] * 1e3:8.4f} {wb[2] * 1e3:8.4f} {wb[4] * 1e6:9.3f}"
              f"   (pushes {cb.coupling.n_pushed}, clipped {cb.coupling.n_clipped})")
    print(f"  (breakdown: mean ms per step over the 3rd wingbeat; 0.25: wake_theta=0.25; "
          f"uvlm wake {uv.solver.wake_size()} rings)")


def means() -> None:
    import insectdyn
    from insectdyn.aero.coupled import CoupledUVLMBody
    from insectdyn.aero.uvlm_model import UVLMAero

    model = load_model()
    mg = model.params.total_mass * 9.81 if hasattr(model.params, "total_mass") else None
    for speed in (2.0, 4.0):
        kin = insectdyn.trim(model, speed, aero="qs").kinematics
        _, wu, _ = tethered(model, kin, UVLMAero().bind(model), speed, NPER, 3)
        cb = CoupledUVLMBody().bind(model)
        _, wc, wb = tethered(model, kin, cb, speed, NPER, 3)
        print(f"{speed} m/s (3rd wingbeat mean, body frame, about the body origin; mN, uN m)")
        for label, w in (("wings, uvlm", wu), ("wings, uvlm+body", wc), ("body, uvlm+body", wb),
                         ("total, uvlm+body", wc + wb)):
            print(f"  {label:<18} F = ({w[0] * 1e3:8.4f}, {w[1] * 1e3:8.4f}, {w[2] * 1e3:8.4f})"
                  f"  M_y = {w[4] * 1e6:9.3f}")
        print(f"  pushes {cb.coupling.n_pushed}, clipped panels at the end "
              f"{[int(c.sum()) for c in cb.coupling.clipped]}, weight {mg}")


if __name__ == "__main__":
    if "--cpu" in sys.argv:  # process CPU time for every timer (less inflated by other load)
        time.perf_counter = time.process_time
    if "--coupled" in sys.argv:
        # --mesh 32x20 (repeatable; "32x20:line" for the line integral): only those body meshes
        sel = [b.split(":") for a, b in zip(sys.argv, sys.argv[1:], strict=False)
               if a == "--mesh"]
        coupled(tuple((*map(int, m[0].split("x")), m[1] if len(m) > 1 else "doublet")
                      for m in sel) or _MESHES)
    elif "--means" in sys.argv:
        means()
    else:
        main()

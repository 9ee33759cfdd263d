"""Side-by-side benchmark: insectdyn's UVLM against the peer, Ptera Software 5.1.0.

One invocation runs BOTH codes on the same case (benchmarks/README.md, "The peer case"):
Ptera in a subprocess of its own virtualenv (benchmarks/peer/setup_ptera_venv.sh; it is not a
dependency of insectdyn), insectdyn in this process after a separate, reported numba warm-up.
It prints a table (wall time, per step, per cycle, the Ptera / insectdyn ratio, last-cycle mean
thrust and lift of each and their relative difference) and records the run in
benchmarks/results/uvlm_vs_ptera.json under a key naming the case and mode.

The case: a flat-plate wing, root leading edge 0.005 m from the symmetry plane, root chord
0.022 m, tip chord 0.014 m at 0.05 m further out, tip leading edge 0.004 m behind the root's.
Motion about the root leading edge, intrinsic x-y'-z'' order: flap
phi = 60 deg sin(2 pi 25 t), then pitch theta = 20 deg sin(2 pi 25 t + 90 deg) (nose up
positive) about the flapped span axis. Freestream 1.5 m/s at alpha = 25 deg, rho = 1.225,
nu = 1.5e-5, 3 cycles x 40 steps, free wake.

Axes (see benchmarks/README.md): insectdyn's ground/body frame is x forward, y left, z up;
Ptera's geometry axes are x aft, y right, z up, so x_ours = -x_P, y_ours = -y_P, z_ours = z_P
(a half turn about z). Ptera's wing is its right wing; insectdyn's lattices are [left, right]
and are matched to Ptera's wings by side.

Usage (repository root):
    .venv/bin/python benchmarks/uvlm_vs_ptera.py                       # pair 8x12, 3 cycles
    .venv/bin/python benchmarks/uvlm_vs_ptera.py --case one
    .venv/bin/python benchmarks/uvlm_vs_ptera.py --cycles 10 --truncate  # 1-cycle wake
"""

from __future__ import annotations

import argparse
import datetime as dt
import json
import os
import platform
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numba
import numpy as np

REPO = Path(__file__).resolve().parents[1]
PTERA_CASE = REPO / "benchmarks" / "peer" / "ptera_case.py"
RESULTS = REPO / "benchmarks" / "results" / "uvlm_vs_ptera.json"
DEFAULT_PTERA_VENV = str(
    Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "insectdyn" / "ptera-venv")

FLAP_FREQUENCY_HZ = 25.0
FLAP_AMPLITUDE = np.deg2rad(60.0)
PITCH_AMPLITUDE = np.deg2rad(20.0)
PITCH_PHASE = np.deg2rad(90.0)
FREESTREAM_SPEED = 1.5
ALPHA = np.deg2rad(25.0)
RHO = 1.225
NU = 1.5e-5
ROOT_OFFSET = 0.005
ROOT_CHORD = 0.022
TIP_CHORD = 0.014
SPAN = 0.05
TIP_SWEEP_BACK = 0.004
MEAN_CHORD = 0.5 * (ROOT_CHORD + TIP_CHORD)

# Ptera 5.1.0's vortex core (pterasoftware/_aerodynamics_functions.py, module constants
# _lamb and _squire; r_c0 = 0.03 * Wing.standard_mean_chord in
# unsteady_ring_vortex_lattice_method.py, _collapse_geometry):
#   rc^2 = r_c0^2 + 4 * LAMB * (nu + SQUIRE * |Gamma_ring|) * age,
# regularising the segment kernel by h^2 / (h^2 + rc^2) (Scully / Vatistas n = 1).
PTERA_LAMB = 1.25643
PTERA_SQUIRE = 1.0e-4
PTERA_CORE_FRACTION_OF_MEAN_CHORD = 0.03

TARGET_SPEEDUP = 30.0  # issue 13: at least 30x Ptera Software on the 8 x 12 pair, 2 threads
TARGET_FORCE_DIFFERENCE = 0.03


@dataclass(frozen=True)
class Case:
    """Panel counts and whether the mirror wing flaps too (same names as ptera_case.py)."""

    name: str
    num_chordwise: int
    num_spanwise: int
    pair: bool


CASES = {
    "one": Case("one", 8, 12, pair=False),
    "pair8x12": Case("pair8x12", 8, 12, pair=True),
    "pair12x18": Case("pair12x18", 12, 18, pair=True),
}


# ----------------------------------------------------------------------------- kinematics
def rot_x(angle: float) -> np.ndarray:
    """Active rotation about x by ``angle`` (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle: float) -> np.ndarray:
    """Active rotation about y by ``angle`` (rad)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def flap_pitch(t: float) -> tuple[float, float, float, float]:
    """phi, phi_dot, theta, theta_dot (rad, rad/s) of the benchmark at time t."""
    w = 2.0 * np.pi * FLAP_FREQUENCY_HZ
    phi = FLAP_AMPLITUDE * np.sin(w * t)
    theta = PITCH_AMPLITUDE * np.sin(w * t + PITCH_PHASE)
    return (
        phi,
        FLAP_AMPLITUDE * w * np.cos(w * t),
        theta,
        PITCH_AMPLITUDE * w * np.cos(w * t + PITCH_PHASE),
    )


def wing_pose(t: float, side: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(R local->inertial, hinge p, omega inertial, hinge velocity) of one wing.

    side = +1: left wing (+y, lattice as built); side = -1: right wing (the y -> -y mirrored
    lattice). Intrinsic x-y'-z'': R = Rx(phi_s) Ry(theta_s), omega = phi_s' e_x +
    theta_s' Rx(phi_s) e_y (the exact angular velocity of the sequence). With the lattice
    x toward the leading edge, nose-up pitch about the left wing's +y axis is a negative
    rotation, so theta_s = -theta; the mirror image (R -> M R M, M = diag(1, -1, 1)) flips
    the flap sign on the right wing: phi_s = side * phi.
    """
    phi, phi_dot, theta, theta_dot = flap_pitch(t)
    phi_s, phi_s_dot = side * phi, side * phi_dot
    theta_s, theta_s_dot = -theta, -theta_dot
    r_flap = rot_x(phi_s)
    rotation = r_flap @ rot_y(theta_s)
    omega = phi_s_dot * np.array([1.0, 0.0, 0.0]) + theta_s_dot * r_flap[:, 1]
    hinge = np.array([0.0, side * ROOT_OFFSET, 0.0])
    return rotation, hinge, omega, np.zeros(3)


def wing_sides(case: Case) -> list[int]:
    """Lattice order: [left] for one wing (its forces equal Ptera's right wing's by
    symmetry), [left, right] for a pair."""
    return [1, -1] if case.pair else [1]


def freestream() -> np.ndarray:
    """Air velocity (inertial, x forward, z up) at alpha: from ahead and below."""
    return FREESTREAM_SPEED * np.array([-np.cos(ALPHA), 0.0, np.sin(ALPHA)])


def thrust_lift_axes() -> tuple[np.ndarray, np.ndarray]:
    """Thrust = force against the air velocity; lift perpendicular to it, upward."""
    v_hat = freestream() / FREESTREAM_SPEED
    lift_hat = np.array([np.sin(ALPHA), 0.0, np.cos(ALPHA)])
    return -v_hat, lift_hat


def planform_local() -> dict[str, np.ndarray]:
    """Planform corners in the lattice frame (x toward the LE, y spanwise, origin = hinge)."""
    return {
        "root_le": np.array([0.0, 0.0, 0.0]),
        "root_te": np.array([-ROOT_CHORD, 0.0, 0.0]),
        "tip_le": np.array([-TIP_SWEEP_BACK, SPAN, 0.0]),
        "tip_te": np.array([-TIP_SWEEP_BACK - TIP_CHORD, SPAN, 0.0]),
    }


PTERA_TO_OURS = np.diag([-1.0, -1.0, 1.0])


def check_kinematics(ptera: dict, case: Case) -> float:
    """Largest distance (m) between Ptera's planform corners (mapped to our axes) and the
    same corners placed by ``wing_pose`` at the checkpoint steps: proves the axis mapping,
    the rotation order and the pitch sign."""
    worst = 0.0
    dt_s = ptera["delta_time_s"]
    corners = planform_local()
    for step, ptera_wings in ptera["planform_corners_g"].items():
        t = int(step) * dt_s
        mapped = [{k: PTERA_TO_OURS @ np.asarray(v) for k, v in w.items()} for w in ptera_wings]
        for side in wing_sides(case):
            rotation, hinge, _, _ = wing_pose(t, side)
            mirror = np.diag([1.0, float(side), 1.0])
            ours = {k: hinge + rotation @ (mirror @ v) for k, v in corners.items()}
            # One-wing case: Ptera flies its right wing, we fly the left: compare mirrored.
            flip = np.diag([1.0, -1.0, 1.0]) if not case.pair else np.eye(3)
            match = min(
                mapped,
                key=lambda w, o=ours, f=flip: abs((f @ w["root_le"])[1] - o["root_le"][1]),
            )
            for key, point in ours.items():
                worst = max(worst, float(np.linalg.norm(flip @ match[key] - point)))
    return worst


def check_angular_velocity(case: Case, steps_per_cycle: int) -> float:
    """Largest |omega - vee(dR/dt R^T)| (rad/s) over one cycle, dR/dt by central
    differences (h = 1e-6 s; truncation ~ h^2 |d3R/dt3| ~ 1e-6 rad/s, rounding ~ 1e-10 / h):
    proves omega is the angular velocity of the x-y'-z'' sequence."""
    worst, h = 0.0, 1e-6
    for k in range(steps_per_cycle):
        t = k / FLAP_FREQUENCY_HZ / steps_per_cycle
        for side in wing_sides(case):
            r_dot = (wing_pose(t + h, side)[0] - wing_pose(t - h, side)[0]) / (2.0 * h)
            skew = r_dot @ wing_pose(t, side)[0].T
            omega_fd = np.array([skew[2, 1], skew[0, 2], skew[1, 0]])
            worst = max(worst, float(np.linalg.norm(omega_fd - wing_pose(t, side)[2])))
    return worst


# ------------------------------------------------------------------------------ Ptera side
def run_ptera(
    case: Case, cycles: int, steps_per_cycle: int, max_wake_cycles: int | None, venv: str
) -> dict:
    """Run benchmarks/peer/ptera_case.py in the Ptera virtualenv and return its JSON."""
    python = Path(venv) / "bin" / "python"
    if not python.exists():
        raise SystemExit(
            f"Ptera venv not found at {venv}: run bash benchmarks/peer/setup_ptera_venv.sh "
            "(or set PTERA_VENV)"
        )
    cmd = [
        str(python),
        str(PTERA_CASE),
        "--case",
        case.name,
        "--cycles",
        str(cycles),
        "--steps-per-cycle",
        str(steps_per_cycle),
    ]
    if max_wake_cycles is not None:
        cmd += ["--max-wake-cycles", str(max_wake_cycles)]
    load_before = os.getloadavg()[0]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False, cwd=REPO)
    if proc.returncode != 0:
        raise SystemExit(f"Ptera run failed ({proc.returncode}):\n{proc.stderr[-4000:]}")
    result = json.loads(proc.stdout)
    result["subprocess_wall_s"] = time.perf_counter() - t0
    result["load_average_1min_before_after"] = [load_before, os.getloadavg()[0]]
    return result


# -------------------------------------------------------------------------- insectdyn side
def build_lattices(case: Case) -> list:
    """insectdyn lattices of the benchmark wing: [left] or [left, right (mirrored)]."""
    from insectdyn.aero.lattice import Lattice

    y = np.array([0.0, SPAN])
    x_le = np.array([0.0, -TIP_SWEEP_BACK])
    x_te = x_le - np.array([ROOT_CHORD, TIP_CHORD])
    left = Lattice.from_planform(
        y, x_le, x_te, case.num_chordwise, case.num_spanwise, spacing="uniform"
    )
    return [left, left.mirrored()] if case.pair else [left]


def make_motion(case: Case):
    """motion(t) -> per lattice (R, p, omega, v), in the order of ``build_lattices``."""
    sides = wing_sides(case)

    def motion(t: float):
        return [wing_pose(t, side) for side in sides]

    return motion


def ptera_core_fraction(lattice) -> float:
    """Ptera's initial core r_c0 = 0.03 x standard mean chord, in insectdyn's unit (the
    lattice's mean panel chord = area / (span nc))."""
    return PTERA_CORE_FRACTION_OF_MEAN_CHORD * MEAN_CHORD / lattice.mean_panel_chord


def uvlm_options(core: str, wake_max_age: float | None, lattice, loads: str = "bernoulli",
                 wake_precision: str = "double"):
    """UVLMOptions with Ptera's core constants (core='ptera') or insectdyn's defaults, the
    load method ``loads`` ("bernoulli" or "kutta_joukowski", Ptera's leg forces) and the
    precision of the wake's convection (``wake_precision``, "double" or "single").

    'ptera': Scully core profile, initial wake core radius r_c0 = 5.4e-4 m, growth
    rc^2 = r_c0^2 + 4 a_L (nu + a_1 |Gamma|) age with a_L = 1.25643, a_1 = 1e-4; bound rings
    keep insectdyn's guard core (see the comment below).  What insectdyn cannot (yet) be told
    is reported by
    :func:`core_model_gaps`.
    """
    from insectdyn.aero.uvlm import UVLMOptions

    kwargs: dict = {"rho": RHO, "nu": NU, "free_wake": True, "wake_max_age": wake_max_age,
                    "load_method": loads}
    if wake_precision != "double":
        kwargs["wake_precision"] = wake_precision
    if core == "ptera":
        fraction = ptera_core_fraction(lattice)
        # Bound rings keep insectdyn's guard core (not Ptera's r_c0): Ptera's 5.4e-4 m is
        # 0.24 / 0.36 / 0.48 panel chords at 8x12 / 12x18 / 16x24 and inflates the first
        # ring's circulation, from which insectdyn estimates the leading-edge suction (~G0^2):
        # with it insectdyn's thrust does not converge (18.0 / 19.4 / 22.7 mN), without it it
        # does (17.6 / 17.4 / 17.3 mN), as Ptera's (18.05 / 17.87); docs/validation/uvlm.md.
        kwargs.update(
            wake_core_fraction=fraction,
            lamb_oseen_a=PTERA_LAMB,
            squire_a1=PTERA_SQUIRE,
        )
        if "core_profile" in UVLMOptions.__dataclass_fields__:
            kwargs["core_profile"] = "scully"  # Ptera's h^2 / (h^2 + rc^2)
        # Ptera's trailing-edge ring ends 0.25 (V_inf - v_TE) dt behind the trailing edge
        # (unsteady_ring_vortex_lattice_method.py, _initialize_panel_vortices_at).
        if "shed_offset_fraction" in UVLMOptions.__dataclass_fields__:
            kwargs["shed_offset_fraction"] = 0.25
        # Ptera convects its wake with the same cored kernel (no extra Krasny smoothing).
        if "wake_smoothing_fraction" in UVLMOptions.__dataclass_fields__:
            kwargs["wake_smoothing_fraction"] = 0.0
        # The leg forces need no leading-edge suction estimate from the first ring, so with
        # them the bound rings take Ptera's core too: the whole core model is Ptera's.
        if loads == "kutta_joukowski":
            kwargs["bound_core_fraction"] = fraction
    return UVLMOptions(**kwargs)


def core_model_gaps() -> list[str]:
    """Differences between insectdyn's core model and Ptera's that no option removes (read
    from insectdyn's source so that the list shrinks when options appear)."""
    import inspect

    from insectdyn.aero import kernels, uvlm

    gaps = []
    fields = set(uvlm.UVLMOptions.__dataclass_fields__)
    if not fields & {"core_profile", "core_model", "vatistas_n"}:
        kernel_doc = inspect.getdoc(kernels) or ""
        profile = "Vatistas n = 2, h^2/sqrt(h^4 + rc^4)" if "n = 2" in kernel_doc else "?"
        gaps.append(
            f"core profile: insectdyn {profile}; Ptera Scully / Vatistas n = 1, h^2/(h^2 + rc^2)"
        )
    if "Gamma_leg" in (inspect.getdoc(kernels.pack_sheet_segments) or ""):
        gaps.append(
            "core growth uses the net leg circulation |Gamma_leg| (insectdyn) vs the ring "
            "circulation |Gamma_ring| (Ptera)"
        )
    return gaps


def run_insectdyn(
    case: Case,
    cycles: int,
    steps_per_cycle: int,
    wake_cycles: int | None,
    core: str,
    threads: int | None,
    symmetry: bool = False,
    repeat: int = 3,
    loads: str = "bernoulli",
    wake_precision: str = "double",
) -> dict:
    """Warm numba up (timed apart), then time ``repeat`` insectdyn runs of the case; the
    median is reported (the machine is shared: the minimum and all times are kept too).

    ``symmetry``: for a pair, model the left wing and let insectdyn add the mirror image
    (half the unknowns); the right wing's loads are then the mirror of the left's."""
    from insectdyn.aero.uvlm import run_prescribed

    if threads is not None:
        numba.set_num_threads(threads)
    period = 1.0 / FLAP_FREQUENCY_HZ
    dt_s = period / steps_per_cycle
    n_steps = cycles * steps_per_cycle
    use_symmetry = symmetry and case.pair
    lattices = build_lattices(case)[:1] if use_symmetry else build_lattices(case)
    sides = [1] if use_symmetry else wing_sides(case)

    def motion(t: float):
        return [wing_pose(t, side) for side in sides]

    # Keep rings whose older edge is at most wake_cycles periods old: wake_cycles x
    # steps_per_cycle rows, as Ptera's max_wake_rows (half a step of slack for rounding).
    wake_max_age = None if wake_cycles is None else (wake_cycles * steps_per_cycle + 0.5) * dt_s
    options = uvlm_options(core, wake_max_age, lattices[0], loads, wake_precision)
    kwargs = {"freestream": tuple(freestream()), "options": options, "symmetry": use_symmetry}

    t0 = time.perf_counter()
    run_prescribed(lattices, motion, dt_s, 3, **kwargs)
    warmup_s = time.perf_counter() - t0

    times, cpu_times = [], []
    load_before = os.getloadavg()[0]
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        result = run_prescribed(lattices, motion, dt_s, n_steps, **kwargs)
        times.append(time.perf_counter() - t0)
        cpu_times.append(time.process_time() - c0)
    run_s = float(np.median(times))

    force = np.asarray(result.force, dtype=float)  # (n, n_lattices, 3), inertial
    if use_symmetry:
        force = np.concatenate([force, force * np.array([1.0, -1.0, 1.0])], axis=1)
    thrust_hat, lift_hat = thrust_lift_axes()
    thrust = force @ thrust_hat
    lift = force @ lift_hat
    last = slice(n_steps - steps_per_cycle, n_steps)
    return {
        "code": "insectdyn",
        "case": case.name,
        "core": core,
        "loads": loads,
        "wake_precision": wake_precision,
        "symmetry": use_symmetry,
        "options": repr(options),
        "core_model_gaps": core_model_gaps() if core == "ptera" else [],
        "threads": int(numba.get_num_threads()),
        "num_steps": n_steps,
        "delta_time_s": dt_s,
        "warmup_s": warmup_s,
        "run_s": run_s,
        "run_s_min": min(times),
        "run_s_all": times,
        "run_cpu_s": float(np.median(cpu_times)),
        "load_average_1min_before_after": [load_before, os.getloadavg()[0]],
        "per_step_s": run_s / n_steps,
        "per_cycle_s": run_s / cycles,
        "wake_rings_end": _wake_ring_count(result, lattices[0].ns, len(lattices))
        * (2 if use_symmetry else 1),
        "t_s": np.asarray(result.t, dtype=float).tolist(),
        "thrust_per_wing_N": thrust.tolist(),
        "lift_per_wing_N": lift.tolist(),
        "mean_last_cycle": {
            "thrust_N": float(thrust[last].sum(axis=1).mean()),
            "lift_N": float(lift[last].sum(axis=1).mean()),
            "thrust_per_wing_N": thrust[last].mean(axis=0).tolist(),
            "lift_per_wing_N": lift[last].mean(axis=0).tolist(),
        },
    }


def _wake_ring_count(result, ns: int, n_lattices: int) -> int:
    """Wake rings at the end from the final net wake segments: a sheet of R x ns rings has
    (R + 1) ns + R (ns + 1) merged segments (kernels.sheet_segment_count)."""
    m = int(np.asarray(result.wake_segments).shape[0])
    rows = (m - n_lattices * ns) / (2 * ns + 1)
    return int(round(rows * ns))


# ------------------------------------------------------------------------------ reporting
def relative(a: float, b: float) -> float:
    """(a - b) / |b|."""
    return (a - b) / abs(b)


def history_rms_difference(ptera: dict, ours: dict, steps_per_cycle: int) -> dict:
    """RMS over the last cycle of the per-step total thrust / lift difference, relative to
    the RMS of Ptera's signal (both codes sample the same instants t = k dt)."""
    out = {}
    for key in ("thrust_per_wing_N", "lift_per_wing_N"):
        p = np.asarray(ptera[key]).sum(axis=1)[-steps_per_cycle:]
        o = np.asarray(ours[key]).sum(axis=1)[-steps_per_cycle:]
        out[key.split("_")[0]] = float(np.sqrt(np.mean((o - p) ** 2) / np.mean(p**2)))
    return out


def insectdyn_source_digest() -> dict:
    """SHA-1 (first 12 hex digits) of the UVLM source files, to tie a record to the code."""
    import hashlib

    aero = REPO / "insectdyn" / "aero"
    names = ["kernels.py", "lattice.py"] + sorted(
        str(p.relative_to(aero)) for p in (aero / "uvlm").glob("*.py")
    )
    return {
        name: hashlib.sha1((aero / name).read_bytes()).hexdigest()[:12]
        for name in names
        if (aero / name).exists()
    }


def summarise(case: Case, args, ptera: dict, runs: list[dict], kin_error: float) -> dict:
    """The record written to the results file and printed as a table."""
    p_mean = ptera["mean_last_cycle"]
    comparisons = []
    for ours in runs:
        o_mean = ours["mean_last_cycle"]
        comparisons.append(
            {
                "insectdyn_threads": ours["threads"],
                "insectdyn_symmetry": ours["symmetry"],
                "ratio_wall": ptera["run_s"] / ours["run_s"],
                "ratio_per_step": ptera["per_step_s"] / ours["per_step_s"],
                "ratio_cpu": ptera["run_cpu_s"] / ours["run_cpu_s"],
                "thrust_rel_diff": relative(o_mean["thrust_N"], p_mean["thrust_N"]),
                "lift_rel_diff": relative(o_mean["lift_N"], p_mean["lift_N"]),
                "thrust_rel_diff_per_wing": [
                    relative(o, p)
                    for o, p in zip(
                        o_mean["thrust_per_wing_N"],
                        _ptera_per_wing(ptera, case, "thrust"),
                        strict=True,
                    )
                ],
                "lift_rel_diff_per_wing": [
                    relative(o, p)
                    for o, p in zip(
                        o_mean["lift_per_wing_N"], _ptera_per_wing(ptera, case, "lift"), strict=True
                    )
                ],
                "history_rms_rel_diff": history_rms_difference(ptera, ours, args.steps_per_cycle),
            }
        )
    strip = ("t_s", "force_per_wing_g_N", "thrust_per_wing_N", "lift_per_wing_N")
    return {
        "date": dt.datetime.now(dt.UTC).isoformat(timespec="seconds"),
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "platform": platform.platform(),
        },
        "case": case.name,
        "cycles": args.cycles,
        "steps_per_cycle": args.steps_per_cycle,
        "wake": f"free, truncated to {args.truncate_cycles} cycle(s)"
        if args.truncate
        else "free, no truncation",
        "core": args.core,
        "loads": args.loads,
        "wake_precision": args.wake_precision,
        "kinematics_max_corner_error_m": kin_error,
        "angular_velocity_max_error_rad_s": check_angular_velocity(case, args.steps_per_cycle),
        "insectdyn_source_sha1": insectdyn_source_digest(),
        "ptera": {k: v for k, v in ptera.items() if k not in strip},
        "insectdyn": [{k: v for k, v in r.items() if k not in strip} for r in runs],
        "comparison": comparisons,
        "targets": {"speedup_min": TARGET_SPEEDUP, "force_rel_diff_max": TARGET_FORCE_DIFFERENCE},
        "histories": {
            "t_s": ptera["t_s"],
            "ptera_thrust_N": np.asarray(ptera["thrust_per_wing_N"]).sum(axis=1).tolist(),
            "ptera_lift_N": np.asarray(ptera["lift_per_wing_N"]).sum(axis=1).tolist(),
            "insectdyn_thrust_N": np.asarray(runs[0]["thrust_per_wing_N"]).sum(axis=1).tolist(),
            "insectdyn_lift_N": np.asarray(runs[0]["lift_per_wing_N"]).sum(axis=1).tolist(),
        },
    }


def _ptera_per_wing(ptera: dict, case: Case, what: str) -> list[float]:
    """Ptera's per-wing means re-ordered to insectdyn's [left, right] lattice order.

    Ptera's wing 0 is its right wing (+y_P, which is -y ours), wing 1 the reflected left."""
    values = ptera["mean_last_cycle"][f"{what}_per_wing_N"]
    return [values[1], values[0]] if case.pair else values


def print_table(record: dict) -> None:
    """Human-readable side-by-side table."""
    p = record["ptera"]
    print()
    print(
        f"case {record['case']}: {record['cycles']} cycles x {record['steps_per_cycle']} "
        f"steps, wake {record['wake']}, insectdyn core = {record['core']}, "
        f"loads = {record['loads']}, wake convection in {record['wake_precision']} precision"
    )
    print(
        "machine shared with other jobs: 1-min load average around the Ptera run "
        f"{p['load_average_1min_before_after']}, around the first insectdyn runs "
        f"{record['insectdyn'][0]['load_average_1min_before_after']} (2 cores)"
    )
    print(
        f"kinematics check: max planform-corner distance to Ptera "
        f"{record['kinematics_max_corner_error_m']:.2e} m"
    )
    for ours, cmp in zip(record["insectdyn"], record["comparison"], strict=True):
        print(
            f"\n  insectdyn on {ours['threads']} thread(s)"
            + (", pair as one wing + symmetry image" if ours["symmetry"] else "")
            + f" (Ptera: numba kernels capped at {p['numba_kernel_thread_ceiling']} thread(s))"
        )
        print(f"  {'':22s}{'Ptera 5.1.0':>14s}{'insectdyn':>14s}{'Ptera/insectdyn':>18s}")
        for label, key, scale, unit in (
            ("wall (run, median)", "run_s", 1.0, "s"),
            ("per step", "per_step_s", 1e3, "ms"),
            ("per cycle", "per_cycle_s", 1.0, "s"),
            ("CPU time (run)", "run_cpu_s", 1.0, "s"),
        ):
            print(
                f"  {label + ' [' + unit + ']':22s}{p[key] * scale:14.3f}"
                f"{ours[key] * scale:14.4f}{p[key] / ours[key]:17.1f}x"
            )
        pm, om = p["mean_last_cycle"], ours["mean_last_cycle"]
        print(f"  {'':22s}{'Ptera 5.1.0':>14s}{'insectdyn':>14s}{'difference':>18s}")
        for label, key, diff in (
            ("thrust [mN]", "thrust_N", cmp["thrust_rel_diff"]),
            ("lift [mN]", "lift_N", cmp["lift_rel_diff"]),
        ):
            print(f"  {label:22s}{pm[key] * 1e3:14.3f}{om[key] * 1e3:14.3f}{diff * 100:17.2f}%")
        print(
            f"  last-cycle history RMS difference: thrust "
            f"{cmp['history_rms_rel_diff']['thrust'] * 100:.2f} %, lift "
            f"{cmp['history_rms_rel_diff']['lift'] * 100:.2f} %"
        )
        print(
            f"  warm-up (numba compile or cache load): insectdyn {ours['warmup_s']:.2f} s, "
            f"Ptera {p['warmup_s']:.2f} s; wake rings at end: Ptera {p['wake_rings_end']}, "
            f"insectdyn {ours['wake_rings_end']}"
        )
    pn, pm = p["mean_last_cycle_normal_part"], p["mean_last_cycle"]
    print(
        f"\n  Ptera's panel-normal force part: thrust {pn['thrust_N'] * 1e3:.3f} mN, lift "
        f"{pn['lift_N'] * 1e3:.3f} mN; the in-plane rest (leading-edge suction of its "
        f"Kutta-Joukowski leg forces) is {1 - pn['thrust_N'] / pm['thrust_N']:.0%} of its thrust"
    )
    gaps = record["insectdyn"][0]["core_model_gaps"]
    if gaps:
        print("\n  core-model differences no insectdyn option removes:")
        for gap in gaps:
            print(f"    - {gap}")
    print(
        f"\n  targets: >= {TARGET_SPEEDUP:.0f}x faster (wall), mean thrust and lift within "
        f"{TARGET_FORCE_DIFFERENCE:.0%}:"
    )
    for ours, cmp in zip(record["insectdyn"], record["comparison"], strict=True):
        label = f"{ours['threads']} thread(s)" + (", symmetry image" if ours["symmetry"] else "")
        ok_speed = cmp["ratio_wall"] >= TARGET_SPEEDUP
        ok_force = (
            max(abs(cmp["thrust_rel_diff"]), abs(cmp["lift_rel_diff"])) <= TARGET_FORCE_DIFFERENCE
        )
        print(
            f"    insectdyn {label:28s} {cmp['ratio_wall']:6.1f}x "
            f"{'met' if ok_speed else 'NOT met':8s} forces {'met' if ok_force else 'NOT met'}"
        )


def save(record: dict, key: str) -> None:
    """Merge this run into benchmarks/results/uvlm_vs_ptera.json under ``key``."""
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    data = json.loads(RESULTS.read_text()) if RESULTS.exists() else {}
    data.setdefault("description", __doc__.splitlines()[0])
    data.setdefault("runs", {})[key] = record
    RESULTS.write_text(json.dumps(data, indent=1) + "\n")
    print(f"\nrecorded as '{key}' in {RESULTS.relative_to(REPO)}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", choices=sorted(CASES), default="pair8x12")
    parser.add_argument("--cycles", type=int, default=3)
    parser.add_argument("--steps-per-cycle", type=int, default=40)
    parser.add_argument(
        "--truncate",
        action="store_true",
        help="truncate both codes' wakes to --truncate-cycles cycles",
    )
    parser.add_argument("--truncate-cycles", type=int, default=1)
    parser.add_argument(
        "--core",
        choices=("ptera", "default"),
        default="ptera",
        help="insectdyn vortex core: Ptera's model, or insectdyn's defaults",
    )
    parser.add_argument(
        "--loads",
        choices=("bernoulli", "kutta_joukowski"),
        default="bernoulli",
        help="insectdyn load method: unsteady Bernoulli + leading-edge suction (default), or "
        "Kutta-Joukowski forces on every vortex leg (Ptera's method)",
    )
    parser.add_argument(
        "--wake-precision",
        choices=("double", "single"),
        default="double",
        help="precision of insectdyn's free-wake convection (UVLMOptions.wake_precision)",
    )
    parser.add_argument(
        "--threads",
        type=int,
        default=None,
        help="insectdyn numba threads (default: numba's); a 1-thread run is "
        "added when this is more than 1",
    )
    parser.add_argument("--ptera-venv", default=os.environ.get("PTERA_VENV", DEFAULT_PTERA_VENV))
    parser.add_argument(
        "--no-symmetry-run",
        action="store_true",
        help="skip the extra insectdyn run of a pair as one wing plus its symmetry image",
    )
    parser.add_argument(
        "--repeat", type=int, default=3, help="timed insectdyn runs per variant (median used)"
    )
    parser.add_argument("--no-save", action="store_true")
    args = parser.parse_args(argv)
    if min(args.cycles, args.truncate_cycles, args.repeat) < 1 or args.steps_per_cycle < 4:
        parser.error("--cycles, --truncate-cycles, --repeat must be >= 1, --steps-per-cycle >= 4")

    case = CASES[args.case]
    wake_cycles = args.truncate_cycles if args.truncate else None
    common = (case, args.cycles, args.steps_per_cycle, wake_cycles, args.core)
    # Headline: both wings as lattices, numba's threads.  Then one thread (Ptera's kernels
    # run on one on this machine), then the symmetry image instead of the second lattice.
    more = {"repeat": args.repeat, "loads": args.loads, "wake_precision": args.wake_precision}
    runs = [run_insectdyn(*common, args.threads, **more)]
    if runs[0]["threads"] > 1:
        runs.append(run_insectdyn(*common, 1, **more))
        numba.set_num_threads(runs[0]["threads"])
    if case.pair and not args.no_symmetry_run:
        runs.append(run_insectdyn(*common, args.threads, symmetry=True, **more))
    ptera = run_ptera(case, args.cycles, args.steps_per_cycle, wake_cycles, args.ptera_venv)
    kin_error = check_kinematics(ptera, case)
    record = summarise(case, args, ptera, runs, kin_error)
    print_table(record)
    if not args.no_save:
        key = (
            f"{case.name}_c{args.cycles}_s{args.steps_per_cycle}_"
            + (f"trunc{wake_cycles}" if wake_cycles else "full")
            + f"_core-{args.core}"
            + ("_loads-kj" if args.loads == "kutta_joukowski" else "")
            + ("_wake-single" if args.wake_precision == "single" else "")
        )
        save(record, key)
    return 0


if __name__ == "__main__":
    sys.exit(main())

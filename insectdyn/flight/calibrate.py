"""A kinematics preset fitted to the paper's Table 1 (``insectdyn calibrate``).

At each speed, at most three per-speed kinematic inputs θ (default: body angle χ, stroke-plane
angle β, sweep amplitude Φ) are fitted so that the wings-only periodic trim equals the paper's
no-body row: T(θ) = (f, φ̄, ᾱ)_paper, solved as the bounded least-squares problem

    min ‖T(θ) − T_paper‖²  over θ inside its literature range (``range`` in the preset file),

by a trust-region reflective method (``scipy.optimize.least_squares``) with the Jacobian dT/dθ
of :func:`insectdyn.flight.sensitivity.trim_sensitivity`. Why these three: they are the
per-speed inputs of the preset with the least certain values (recalled trends of Willmott &
Ellington 1997a, not tabulated numbers), and between them they move all three trim outputs
(Φ mostly f, χ and β mostly φ̄ and ᾱ; their Jacobian is well conditioned at every speed). The
mid-downstroke incidence is measured (30–40°, Willmott & Ellington 1997b) and moves ᾱ only; the
deviation is a guess of a few degrees that moves f and ᾱ like Φ does.

For a model without a CasADi form (``"uvlm"``) a Jacobian of re-trims costs three trims of
minutes each per iterate, so :func:`fit_broyden` solves the same problem with one trim per
iterate: the initial Jacobian J₀ is the quasi-steady implicit one at the same inputs (cheap;
the two wing models agree on χ and Φ within about 15 %, not on β — docs/validation.md), and
each re-trim updates it by Broyden's rank-one formula (Broyden 1965, Math. Comp. 19:577, the
"good" update)

    J ← J + (ΔT − J Δθ) Δθᵀ / (Δθᵀ Δθ),

so that J Δθ = ΔT holds for the last step. The step is the bounded linear least-squares
solution min ‖J Δθ + r‖ over θ + Δθ inside the ranges and inside a box trust region
(``scipy.optimize.lsq_linear``, BVLS), which keeps the bounds exactly; a step that does not
lower ‖r‖ is rejected and halves the box. Each re-trim is warm-started from the previous trim.
Where the fit stops on a bound with a residual left, its end point is the constrained minimum
of the Broyden model, close to but not exactly the true one (docs/validation.md measures the
difference on qs).

When the root lies outside the ranges the fit stops on a bound; its residual then says how far
the trim stays from the paper, and the preset records it (``inside_range = false``). The result
is a separate preset section ``calibrated-<aero>`` with provenance "fitted to the paper's
Table 1": never a measurement.
"""

from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import least_squares, lsq_linear

from insectdyn.aero.base import resolve_aero
from insectdyn.errors import ConvergenceError, ParameterError
from insectdyn.flight.results import Progress, TrimResult, no_progress, with_trim
from insectdyn.flight.sensitivity import trim_sensitivity
from insectdyn.kinematics.presets import (
    DEFAULT_PRESET,
    default_preset_path,
    kinematics_preset,
    preset_columns,
    preset_ranges,
    preset_speeds,
)
from insectdyn.model.urdf import InsectModel
from insectdyn.reference.paper import PAPER_TABLE1, PAPER_TABLE1_CITATION

CALIBRATED_INPUTS = ("body_angle_deg", "stroke_plane_deg", "sweep_amplitude_deg")
FIT_PROVENANCE = "fitted to the paper's Table 1"


@dataclass
class SpeedFit:
    """The fit at one speed: inputs (default and fitted), target, trim and residual."""

    speed: float
    inputs: dict[str, float]
    default: dict[str, float]
    bounds: dict[str, tuple[float, float]]
    target: tuple[float, float, float]
    trimmed: tuple[float, float, float]
    at_bound: list[str] = field(default_factory=list)

    @property
    def residual(self) -> np.ndarray:
        """Trim minus target: (f Hz, φ̄ deg, ᾱ deg)."""
        return np.array(self.trimmed) - np.array(self.target)

    @property
    def reproduces(self) -> bool:
        """Within 0.05 Hz and 0.1° of the target."""
        r = np.abs(self.residual)
        return bool(r[0] <= 0.05 and r[1] <= 0.1 and r[2] <= 0.1)

    def to_dict(self) -> dict[str, Any]:
        return {"speed": self.speed, "inputs": self.inputs, "default": self.default,
                "bounds": {k: list(v) for k, v in self.bounds.items()},
                "target": list(self.target), "trimmed": list(self.trimmed),
                "residual": self.residual.tolist(), "at_bound": self.at_bound,
                "reproduces": self.reproduces}


def paper_targets(speed: float) -> tuple[float, float, float]:
    """The paper's no-body Table 1 row at ``speed``: (f Hz, φ̄ deg, ᾱ deg)."""
    for r in PAPER_TABLE1:
        if not r["body"] and abs(r["u_e"] - speed) < 1e-9:
            return (r["f_hz"], r["phi_mean_deg"], r["alpha_mean_deg"])
    raise ParameterError(f"speed: {speed:g} m/s is not a speed of the paper's Table 1")


def _trim_at(model: InsectModel, speed: float, aero: str, preset: str,
             overrides: dict[str, float], start: TrimResult | None) -> TrimResult:
    """The ``aero`` trim with ``preset`` and ``overrides``, warm-started from ``start`` (its
    f, φ̄, ᾱ and, for a model without a CasADi form, its body state) when given."""
    from insectdyn.flight.trim import trim
    from insectdyn.flight.trim_numeric import trim_numeric

    kin = kinematics_preset(speed, model.geometry.planform.r2, preset, overrides)
    if start is None:
        return trim(model, speed, aero=aero, kinematics=kin, tol=1e-13)
    kin = with_trim(kin, start.parameters)
    if resolve_aero(aero, model).has_casadi_form:
        return trim(model, speed, aero=aero, kinematics=kin, tol=1e-13)
    return trim_numeric(model, speed, aero, method="periodic",
                        initial=replace(start, kinematics=kin), n_steps=start.n_steps)


def _box(speed: float, inputs: tuple[str, ...], preset: str):
    """(preset columns, lower and upper range bounds of ``inputs`` at ``speed``)."""
    if not 1 <= len(inputs) <= 3:
        raise ParameterError(f"inputs: {len(inputs)} given; a fit takes 1 to 3 per speed")
    col = preset_columns(speed, preset)
    ranges = preset_ranges(preset)
    sp = preset_speeds()
    lo = np.array([np.interp(speed, sp, ranges[n].lo) for n in inputs])
    hi = np.array([np.interp(speed, sp, ranges[n].hi) for n in inputs])
    return col, lo, hi


def _outputs(tr: TrimResult) -> np.ndarray:
    return np.array([tr.frequency_hz, tr.phi_mean_deg, tr.alpha_mean_deg])


def _speed_fit(speed, inputs, x, col, lo, hi, target, tr) -> SpeedFit:
    at_bound = [n for n, v, a, b in zip(inputs, x, lo, hi, strict=True)
                if min(v - a, b - v) <= 1e-9 * max(1.0, abs(v))]
    return SpeedFit(speed, dict(zip(inputs, map(float, x), strict=True)),
                    {n: col[n] for n in inputs},
                    {n: (float(a), float(b)) for n, a, b in zip(inputs, lo, hi, strict=True)},
                    tuple(target), tuple(map(float, _outputs(tr))), at_bound)


def fit_speed(model: InsectModel, speed: float, aero: str = "qs",
              target: tuple[float, float, float] | None = None,
              inputs: tuple[str, ...] = CALIBRATED_INPUTS, preset: str = DEFAULT_PRESET,
              tol: float = 1e-12, max_trims: int = 12,
              progress: Progress = no_progress) -> SpeedFit:
    """Fit ``inputs`` (≤ 3 preset columns) at ``speed`` so that the ``aero`` trim equals
    ``target`` (default: the paper's no-body row), starting from ``preset`` and kept inside the
    columns' ranges (module docstring). A model without a CasADi form is fitted by
    :func:`fit_broyden` (one trim per iterate, at most ``max_trims``; ``tol`` is then not
    used: it stops at the paper's 0.05 Hz and 0.1°)."""
    if not resolve_aero(aero, model).has_casadi_form:
        return fit_broyden(model, speed, aero, target, inputs, preset, max_trims=max_trims,
                           progress=progress)
    target = paper_targets(speed) if target is None else tuple(map(float, target))
    col, lo, hi = _box(speed, inputs, preset)
    x0 = np.clip([col[n] for n in inputs], lo, hi)
    cache: dict[bytes, TrimResult] = {}
    last: list[TrimResult | None] = [None]

    def trimmed(x: np.ndarray) -> TrimResult:
        key = np.asarray(x, float).tobytes()
        if key not in cache:
            tr = _trim_at(model, speed, aero, preset, dict(zip(inputs, x, strict=True)),
                          last[0])
            if not tr.converged:
                tr = _trim_at(model, speed, aero, preset, dict(zip(inputs, x, strict=True)),
                              None)
            cache[key], last[0] = tr, tr
            progress(f"calibrate {speed:g} m/s: {dict(zip(inputs, np.round(x, 4), strict=True))}"
                     f" -> f {tr.frequency_hz:.4f}, phi {tr.phi_mean_deg:.4f}, "
                     f"alpha {tr.alpha_mean_deg:.4f}")
        return cache[key]

    def residual(x: np.ndarray) -> np.ndarray:
        return _outputs(trimmed(x)) - target

    def jac(x: np.ndarray) -> np.ndarray:
        tr = trimmed(x)
        return trim_sensitivity(model, tr, inputs=inputs, preset=preset,
                                overrides=dict(zip(inputs, x, strict=True))).jacobian(inputs)

    sol = least_squares(residual, x0, jac=jac, bounds=(lo, hi), method="trf", xtol=tol,
                        ftol=tol, gtol=tol, max_nfev=40, x_scale="jac")
    return _speed_fit(speed, inputs, sol.x, col, lo, hi, target, trimmed(sol.x))


def qs_jacobian(model: InsectModel, speed: float, inputs: tuple[str, ...],
                overrides: dict[str, float], preset: str = DEFAULT_PRESET) -> np.ndarray:
    """d(f, φ̄, ᾱ)/d(inputs) of the quasi-steady trim at these inputs (implicit derivatives,
    :func:`insectdyn.flight.sensitivity.trim_sensitivity`): :func:`fit_broyden`'s J₀."""
    tr = _trim_at(model, speed, "qs", preset, overrides, None)
    return trim_sensitivity(model, tr, inputs=inputs, preset=preset,
                            overrides=overrides).jacobian(inputs)


def fit_broyden(model: InsectModel, speed: float, aero: str = "uvlm",
                target: tuple[float, float, float] | None = None,
                inputs: tuple[str, ...] = CALIBRATED_INPUTS, preset: str = DEFAULT_PRESET,
                jacobian: np.ndarray | None = None,
                tol: tuple[float, float, float] = (0.05, 0.1, 0.1), xtol: float = 1e-3,
                radius: float = 4.0, max_trims: int = 12,
                progress: Progress = no_progress) -> SpeedFit:
    """The fit of :func:`fit_speed` with one trim per iterate: bounded Gauss–Newton steps on a
    Broyden-updated Jacobian (module docstring), from J₀ = ``jacobian`` (default: the
    quasi-steady one at the starting inputs, :func:`qs_jacobian`).

    Stops when |T − target| ≤ ``tol`` (f Hz, φ̄°, ᾱ°; default the paper's 0.05 Hz, 0.1°), when
    the bounded step is shorter than ``xtol`` (degrees; blocked by the ranges, or converged),
    when the trust box (``radius`` degrees at the start) shrinks below ``xtol``, or after
    ``max_trims`` trims; returns the best trim seen. Every trim is reported to ``progress``.
    """
    target = paper_targets(speed) if target is None else tuple(map(float, target))
    col, lo, hi = _box(speed, inputs, preset)
    x = np.clip([col[n] for n in inputs], lo, hi)
    tol_v = np.asarray(tol, float)
    if not (tol_v.shape == (3,) and np.all(tol_v > 0)):
        raise ParameterError(f"tol: {tol!r}; three positive tolerances (Hz, deg, deg)")
    if not (radius > 0 and xtol > 0):
        raise ParameterError(f"radius, xtol: {radius!r}, {xtol!r}; both must be > 0 degrees")
    if not (isinstance(max_trims, int) and 1 <= max_trims <= 200):
        raise ParameterError(f"max_trims: {max_trims!r} out of allowed range [1, 200]")
    J = (qs_jacobian(model, speed, inputs, dict(zip(inputs, x, strict=True)), preset)
         if jacobian is None else np.array(jacobian, float))
    if J.shape != (3, len(inputs)):
        raise ParameterError(f"jacobian: shape {J.shape}, expected (3, {len(inputs)})")
    clock = time.perf_counter()

    def trimmed(x_new: np.ndarray, start: TrimResult | None) -> TrimResult | None:
        over = dict(zip(inputs, x_new, strict=True))
        tr = None
        for warm in ((start, None) if start is not None else (None,)):
            try:
                tr = _trim_at(model, speed, aero, preset, over, warm)
            except ConvergenceError:
                tr = None
            if tr is not None and tr.converged:
                break
        ok = tr is not None and tr.converged
        out = (f"f {tr.frequency_hz:.4f}, phi {tr.phi_mean_deg:.4f}, alpha "
               f"{tr.alpha_mean_deg:.4f}" if ok else "no trim")
        progress(f"calibrate {speed:g} m/s ({aero}, Broyden) trim {n[0]}: "
                 f"{dict(zip(inputs, np.round(x_new, 6).tolist(), strict=True))} -> {out} "
                 f"({time.perf_counter() - clock:.0f} s)")
        n[0] += 1
        return tr if ok else None

    n = [1]
    tr = trimmed(x, None)
    if tr is None:
        raise ConvergenceError(f"calibrate: no {aero} trim at {speed:g} m/s with the preset's "
                               "inputs")
    r = _outputs(tr) - target
    why = "max_trims"
    while n[0] <= max_trims:
        if np.all(np.abs(r) <= tol_v):
            why = "within tolerance"
            break
        box_lo, box_hi = np.maximum(lo, x - radius) - x, np.minimum(hi, x + radius) - x
        step = lsq_linear(J, -r, bounds=(box_lo, np.maximum(box_hi, box_lo)),
                          method="bvls").x
        if np.max(np.abs(step)) <= xtol:
            why = "step blocked by the ranges" if np.any(
                (x + step <= lo + xtol) | (x + step >= hi - xtol)) else "step below xtol"
            break
        x_new = np.clip(x + step, lo, hi)
        x_new = np.where(np.abs(x_new - lo) < 1e-12, lo, np.where(np.abs(x_new - hi) < 1e-12,
                                                                   hi, x_new))
        s = x_new - x
        tr_new = trimmed(x_new, tr)
        if tr_new is None:
            radius = 0.5 * np.max(np.abs(s))
        else:
            r_new = _outputs(tr_new) - target
            J = J + np.outer((r_new - r) - J @ s, s) / (s @ s)  # Broyden's rank-one update
            if np.linalg.norm(r_new) < np.linalg.norm(r):
                x, tr, r = x_new, tr_new, r_new
                radius = max(radius, 2.0 * np.max(np.abs(s)))
            else:
                radius = 0.5 * np.max(np.abs(s))
        if radius <= xtol:
            why = "trust box below xtol"
            break
    progress(f"calibrate {speed:g} m/s ({aero}, Broyden): stopped ({why}) after {n[0] - 1} "
             f"trims; residual {np.round(r, 6).tolist()}")
    return _speed_fit(speed, inputs, x, col, lo, hi, target, tr)


def calibrate(model: InsectModel, aero: str = "qs", speeds: list[float] | None = None,
              inputs: tuple[str, ...] = CALIBRATED_INPUTS, max_trims: int = 12,
              progress: Progress = no_progress) -> list[SpeedFit]:
    """:func:`fit_speed` at each of ``speeds`` (default: the paper's five) from the default
    preset, against the paper's no-body Table 1 (``max_trims``: per speed, models without a
    CasADi form)."""
    speeds = [float(s) for s in (preset_speeds() if speeds is None else speeds)]
    return [fit_speed(model, s, aero, inputs=inputs, max_trims=max_trims, progress=progress)
            for s in speeds]


def _fmt(values: list[float]) -> str:
    return "[" + ", ".join(f"{v:.12f}" for v in values) + "]"


def preset_section(aero: str, fits: list[SpeedFit], params_path: str = "") -> str:
    """The TOML text of the ``[calibrated-<aero>]`` section (speeds without a fit keep the
    default columns)."""
    sp = preset_speeds()
    by_speed = {round(f.speed, 9): f for f in fits}
    inputs = list(fits[0].inputs)
    lines = [f"[calibrated-{aero}]",
             f'provenance = "{FIT_PROVENANCE} ({PAPER_TABLE1_CITATION}, no-body column) by '
             f'insectdyn calibrate --aero {aero}: the wings-only {aero} trim fitted by moving '
             f'{", ".join(inputs)} inside their ranges, with the parameter file '
             f'{params_path or "<package>/hawkmoth.toml"}; a calibration, not a measurement"']
    for n in inputs:
        vals = [by_speed[round(s, 9)].inputs[n] if round(s, 9) in by_speed
                else preset_columns(float(s))[n] for s in sp]
        lines.append(f'{n} = {{ value = {_fmt(vals)}, source = "{FIT_PROVENANCE} '
                     f'(insectdyn calibrate --aero {aero})" }}')
    res = {k: [] for k in ("f_hz", "phi_mean_deg", "alpha_mean_deg")}
    inside = []
    for s in sp:
        f = by_speed.get(round(float(s), 9))
        r = f.residual if f is not None else [math.nan] * 3
        for k, v in zip(res, r, strict=True):
            res[k].append(v)
        inside.append("true" if f is not None and f.reproduces else "false")
    lines.append("fit_residual = { " + ", ".join(
        f"{k} = [{', '.join('nan' if math.isnan(v) else f'{v:.9e}' for v in vals)}]"
        for k, vals in res.items()) + " }  # trim minus paper")
    lines.append(f"reproduces_paper = [{', '.join(inside)}]  # within 0.05 Hz and 0.1 deg")
    return "\n".join(lines) + "\n"


def write_preset(aero: str, fits: list[SpeedFit], path: str | Path | None = None,
                 params_path: str = "") -> Path:
    """Write (or replace) the ``[calibrated-<aero>]`` section of the preset file ``path``
    (default: the package's ``kinematics_presets.toml``)."""
    path = default_preset_path() if path is None else Path(path)
    text = path.read_text() if path.is_file() else ""
    header = f"[calibrated-{aero}]"
    pattern = re.compile(r"\n?^" + re.escape(header) + r"\n.*?(?=^\[|\Z)", re.S | re.M)
    text = pattern.sub("", text).rstrip("\n")
    path.write_text((text + "\n\n" if text else "") + preset_section(aero, fits, params_path))
    return path

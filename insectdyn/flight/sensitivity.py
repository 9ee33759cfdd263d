"""Sensitivity of the trim (f, φ̄, ᾱ) to the assumed inputs (``insectdyn.trim_sensitivity``).

For a model with a CasADi form (``"qs"``, ``"qs+body"``) the periodic trim is the root z* of the
scaled equations G(z; θ) = 0 of :func:`insectdyn.flight.casadi_trim.periodic_residual`
(z = (f, φ̄, ᾱ, v_x0, v_z0, ω_y0, ψ₀)), and the implicit-function theorem gives

    dz*/dθ = −G_z⁻¹ G_θ,

with G_z exact (CasADi's derivative through the RK4 wingbeat map) and G_θ by a central
difference of G at the fixed z* (step ``STEPS``): the inputs enter G through the kinematics
preset (stroke-plane and body angle, sweep amplitude, deviation and pitch harmonics) or through
the Pinocchio model rebuilt from perturbed parameters (the hinge position, that is the centre of
mass relative to the hinge line), neither of which is a CasADi symbol. No re-trim is needed.

For any other model (``"uvlm"``) each derivative is a finite difference of re-trims warm-started
from the converged trim (:func:`insectdyn.flight.trim_numeric.trim_numeric`): forward by
default (a UVLM trim takes minutes), central on request; a switch (the UVLM's leading-edge
suction) is the one-sided difference "other setting minus the trim's".

Input names: the columns of ``kinematics_presets.toml`` (degrees), ``sweep_trend_deg_per_m_s``
(the slope k of Φ(u) = Φ(0) + k u at fixed hover value, so d/dk = u d/dΦ), the hinge fields of
the parameter file (body lengths) and, UVLM only, ``lev_suction`` and ``cross_core_fraction``.
The centre of mass relative to the hinge line is the hinge moved the other way:
d/d(x_cg behind the hinge) = −d/d(hinge_x_from_nose), d/d(z_cg below the hinge) = +d/d(hinge_z).
"""

from __future__ import annotations

import math
import tempfile
import weakref
from dataclasses import dataclass, field, replace
from typing import Any

import casadi as ca
import numpy as np

from insectdyn.aero.base import AeroModel, resolve_aero
from insectdyn.errors import ConvergenceError, ParameterError
from insectdyn.flight.casadi_trim import periodic_residual
from insectdyn.flight.results import TrimResult, with_trim
from insectdyn.flight.symbolic import build_wingbeat_map
from insectdyn.kinematics.presets import (
    DEFAULT_PRESET,
    kinematics_preset,
    preset_columns,
    preset_ranges,
    preset_speeds,
)
from insectdyn.model.urdf import InsectModel, load_model, write_urdf

KINEMATIC_INPUTS = ("body_angle_deg", "stroke_plane_deg", "sweep_amplitude_deg",
                    "sweep_trend_deg_per_m_s", "deviation_amplitude_deg",
                    "mid_downstroke_incidence_deg")
MORPHOLOGY_INPUTS = ("hinge_x_from_nose_over_L", "hinge_z_over_L")
UVLM_INPUTS = ("lev_suction", "cross_core_fraction")
DEFAULT_INPUTS = KINEMATIC_INPUTS + MORPHOLOGY_INPUTS

# difference steps of G_θ (implicit) and of re-trims (UVLM), in the input's unit
STEPS = {"deg": 1e-3, "L": 1e-4, "1": 0.1}
UVLM_STEPS = {"deg": 1.0, "L": 0.01, "1": 0.25}
UNITS = {**{k: "deg" for k in KINEMATIC_INPUTS}, "sweep_trend_deg_per_m_s": "deg/(m/s)",
         **{k: "L" for k in MORPHOLOGY_INPUTS}, "lev_suction": "switch",
         "cross_core_fraction": "1"}


@dataclass
class SensitivityRow:
    """d(f Hz, φ̄ deg, ᾱ deg)/d(input) at the trim; ``how`` says how it was computed."""

    name: str
    value: float
    unit: str
    range: tuple[float, float] | None
    d_frequency_hz: float
    d_phi_mean_deg: float
    d_alpha_mean_deg: float
    how: str

    @property
    def derivative(self) -> np.ndarray:
        return np.array([self.d_frequency_hz, self.d_phi_mean_deg, self.d_alpha_mean_deg])


@dataclass
class SensitivityResult:
    """The derivatives of one trim with respect to the assumed inputs."""

    speed: float
    aero: str
    trim: tuple[float, float, float]
    rows: list[SensitivityRow] = field(default_factory=list)

    def row(self, name: str) -> SensitivityRow:
        for r in self.rows:
            if r.name == name:
                return r
        raise ParameterError(f"input: {name!r} not in this sensitivity")

    def jacobian(self, names: tuple[str, ...]) -> np.ndarray:
        """(3, n) matrix of d(f, φ̄ deg, ᾱ deg)/d(names)."""
        return np.column_stack([self.row(n).derivative for n in names])

    def reach_toward(self, target: float, output: str = "phi_mean_deg",
                     ) -> dict[str, float | None]:
        """Per input, the most ``output`` (``frequency_hz``, ``phi_mean_deg`` or
        ``alpha_mean_deg``) moves toward ``target`` when that input alone goes to an edge of its
        range, to first order: max over both edges e of sign(target − y) · (dy/dθ) (e − θ)
        (≥ 0 for an input inside its range; ``None`` for an input without a range, e.g. the
        sweep trend). Compared with the gap target − y it says which inputs can close it."""
        keys = ("frequency_hz", "phi_mean_deg", "alpha_mean_deg")
        if output not in keys:
            raise ParameterError(f"output: {output!r} not one of {', '.join(keys)}")
        k = keys.index(output)
        sign = math.copysign(1.0, target - self.trim[k])
        out: dict[str, float | None] = {}
        for r in self.rows:
            out[r.name] = None if r.range is None else max(
                sign * r.derivative[k] * (edge - r.value) for edge in r.range)
        return out

    def to_dict(self) -> dict[str, Any]:
        return {"speed": self.speed, "aero": self.aero,
                "trim": dict(zip(("frequency_hz", "phi_mean_deg", "alpha_mean_deg"), self.trim,
                                 strict=True)),
                "rows": [r.__dict__ | {"range": None if r.range is None else list(r.range)}
                         for r in self.rows]}

    def table(self) -> list[str]:
        """The derivatives as Markdown table lines."""
        lines = ["| input | value | range | df (Hz) | dphi_mean (deg) | dalpha_mean (deg) | "
                 "per | how |", "|---|---|---|---|---|---|---|---|"]
        for r in self.rows:
            rng = "" if r.range is None else f"{r.range[0]:g}-{r.range[1]:g}"
            per = "switch" if r.unit == "switch" else f"1 {r.unit}"
            lines.append(f"| {r.name} | {r.value:g} | {rng} | {r.d_frequency_hz:+.4g} | "
                         f"{r.d_phi_mean_deg:+.4g} | {r.d_alpha_mean_deg:+.4g} | {per} | "
                         f"{r.how} |")
        return lines


@dataclass(frozen=True)
class _Setting:
    """Everything a trim depends on besides its unknowns: preset columns (with overrides),
    hinge fields and the UVLM options."""

    model: InsectModel
    aero_name: str
    speed: float
    preset: str
    overrides: dict[str, float]
    n_steps: int

    def kinematics(self, extra: dict[str, float] | None = None):
        return kinematics_preset(self.speed, self.model.geometry.planform.r2, self.preset,
                                 {**self.overrides, **(extra or {})})


_PERTURBED: dict[int, tuple[weakref.ref, dict[tuple[str, float], InsectModel]]] = {}
"""Perturbed models by base model (its id, checked through a weak reference): the same hinge
steps recur at every speed of a study, and a rebuild (URDF, meshes, Pinocchio) costs ~0.5 s."""


def _perturbed_model(model: InsectModel, name: str, value: float) -> InsectModel:
    """The model rebuilt (URDF and all) with the parameter-file field ``name`` set to value
    (built once per base model, name and value)."""
    ref, cache = _PERTURBED.get(id(model), (None, {}))
    if ref is None or ref() is not model:
        cache = {}
        _PERTURBED[id(model)] = (weakref.ref(model), cache)
    key = (name, float(value))
    if key not in cache:
        cache[key] = _rebuilt_model(model, name, value)
    return cache[key]


def _rebuilt_model(model: InsectModel, name: str, value: float) -> InsectModel:
    params = model.params
    body = replace(params.body, **{name: float(value)})
    new = replace(params, body=body)
    with tempfile.TemporaryDirectory() as tmp:
        path = write_urdf(new, tmp)
        return load_model(path, new)


def _variant(st: _Setting, name: str, value: float):
    """(model, kinematics, aero) with the input ``name`` set to ``value``."""
    model, kin, aero = st.model, None, st.aero_name
    if name in KINEMATIC_INPUTS:
        kin = st.kinematics({name: value})
    elif name in MORPHOLOGY_INPUTS:
        model = _perturbed_model(model, name, value)
    elif name in UVLM_INPUTS:
        aero = _uvlm_with(model, st.aero_name, name, value)
    if kin is None:
        kin = kinematics_preset(st.speed, model.geometry.planform.r2, st.preset, st.overrides)
    return model, kin, aero


def _uvlm_with(model: InsectModel, aero_name: str, name: str, value: float) -> AeroModel:
    base = resolve_aero(aero_name, model)
    if not hasattr(base, "options"):
        raise ParameterError(f"input: {name!r} is an option of the UVLM only ({aero_name!r})")
    opts = replace(base.options, **{name: bool(value) if name == "lev_suction" else value})
    return type(base)(nc=base.nc, ns=base.ns, options=opts, half_model=base.half_model)


def _base_value(st: _Setting, name: str) -> float:
    if name == "sweep_trend_deg_per_m_s":
        return 0.0  # the derivative is about the preset's own trend: a change of slope
    if name in KINEMATIC_INPUTS:
        return st.overrides.get(name, preset_columns(st.speed, st.preset)[name])
    if name in MORPHOLOGY_INPUTS:
        return float(getattr(st.model.params.body, name))
    return float(getattr(resolve_aero(st.aero_name, st.model).options, name))


def _range(st: _Setting, name: str) -> tuple[float, float] | None:
    if name in KINEMATIC_INPUTS and name != "sweep_trend_deg_per_m_s":
        rng = preset_ranges(st.preset).get(name)
        if rng is not None:
            sp = preset_speeds()
            return (float(np.interp(st.speed, sp, rng.lo)),
                    float(np.interp(st.speed, sp, rng.hi)))
    if name in MORPHOLOGY_INPUTS:
        rng = st.model.params.ranges.get(f"body.{name}")
        if rng is not None:
            return float(rng.lo), float(rng.hi)
    return None


def _trim_z(tr: TrimResult) -> np.ndarray:
    return np.concatenate([tr.parameters, list(tr.x0.planar_state())])


def _to_output(dz: np.ndarray) -> np.ndarray:
    """(f, φ̄, ᾱ) part of a z-derivative, angles in degrees."""
    return np.array([dz[0], math.degrees(dz[1]), math.degrees(dz[2])])


def _residual_function(st: _Setting, name: str | None, value: float | None) -> ca.Function:
    model, kin, aero = (st.model, st.kinematics(), st.aero_name) if name is None else \
        _variant(st, name, value)
    aero_model = resolve_aero(aero, model)
    wm = build_wingbeat_map(model, kin, aero_model, n_steps=st.n_steps)
    return periodic_residual(wm, model, kin, st.speed)


def _implicit(st: _Setting, tr: TrimResult, names: tuple[str, ...]) -> list[np.ndarray]:
    z = _trim_z(tr)
    G0 = _residual_function(st, None, None)
    zs = ca.MX.sym("z", 7)
    Gz = np.array(ca.Function("Gz", [zs], [ca.jacobian(G0(zs), zs)])(z))
    out = []
    for name in names:
        h = STEPS[UNITS[name]]
        v = _base_value(st, name)
        g_p = np.array(_residual_function(st, name, v + h)(z)).ravel()
        g_m = np.array(_residual_function(st, name, v - h)(z)).ravel()
        out.append(_to_output(-np.linalg.solve(Gz, (g_p - g_m) / (2 * h))))
    return out


def retrim(st: _Setting, tr: TrimResult, name: str | None = None, value: float | None = None,
           tol: float = 1e-12) -> TrimResult:
    """The trim with input ``name`` set to ``value``, warm-started from ``tr``."""
    from insectdyn.flight.trim import trim
    from insectdyn.flight.trim_numeric import trim_numeric

    model, kin, aero = (st.model, st.kinematics(), st.aero_name) if name is None else \
        _variant(st, name, value)
    aero_model = resolve_aero(aero, model)
    start = with_trim(kin, tr.parameters)
    if aero_model.has_casadi_form:
        return trim(model, st.speed, aero=aero_model, kinematics=start, n_steps=st.n_steps,
                    tol=tol)
    return trim_numeric(model, st.speed, aero_model, method=tr.method,
                        initial=replace(tr, kinematics=start), n_steps=st.n_steps)


def _differences(st: _Setting, tr: TrimResult, names: tuple[str, ...], central: bool,
                 steps: dict[str, float]) -> list[tuple[np.ndarray, str]]:
    base = np.array([tr.frequency_hz, tr.phi_mean_deg, tr.alpha_mean_deg])
    out = []
    for name in names:
        v = _base_value(st, name)
        if name == "lev_suction":
            other = retrim(st, tr, name, float(not bool(v)))
            sign = 1.0 if not v else -1.0  # d/d(switch on) = (on − off)
            out.append((sign * (_values(other) - base), "one-sided: other setting - trim"))
            continue
        unit = "deg" if UNITS[name].startswith("deg") else UNITS[name]
        h = steps[unit]
        if central:
            d = (_values(retrim(st, tr, name, v + h)) - _values(retrim(st, tr, name, v - h)))
            out.append((d / (2 * h), f"central difference of re-trims, step {h:g}"))
        else:
            out.append(((_values(retrim(st, tr, name, v + h)) - base) / h,
                        f"forward difference of re-trims, step {h:g}"))
    return out


def _values(tr: TrimResult) -> np.ndarray:
    if not tr.converged:
        raise ConvergenceError(f"re-trim at {tr.speed:g} m/s did not converge (residual "
                               f"{tr.residual:.3g})")
    return np.array([tr.frequency_hz, tr.phi_mean_deg, tr.alpha_mean_deg])


def trim_sensitivity(model: InsectModel, trim: TrimResult, inputs: tuple[str, ...] | None = None,
                     preset: str = DEFAULT_PRESET, overrides: dict[str, float] | None = None,
                     method: str = "auto", central: bool = False) -> SensitivityResult:
    """Derivatives of the trim (f Hz, φ̄ deg, ᾱ deg) with respect to ``inputs`` (default: the
    kinematic and morphology inputs of the module docstring, plus the UVLM options for the
    UVLM), at the periodic trim ``trim`` of ``model`` whose kinematics are ``preset`` with
    ``overrides``.

    ``method``: ``"auto"`` (implicit derivatives for a model with a CasADi form, differences of
    re-trims otherwise), ``"implicit"`` or ``"differences"``; ``central``: central rather than
    forward differences of re-trims.
    """
    aero = resolve_aero(trim.aero, model)
    if trim.method != "periodic" and method != "differences":
        raise ParameterError("trim: the implicit sensitivity needs a periodic trim "
                             f"(got method {trim.method!r})")
    if inputs is None:
        inputs = DEFAULT_INPUTS + (() if aero.has_casadi_form else UVLM_INPUTS)
    for name in inputs:
        if name not in UNITS:
            raise ParameterError(f"inputs: {name!r} unknown; allowed: {', '.join(UNITS)}")
    if method == "auto":
        method = "implicit" if aero.has_casadi_form else "differences"
    if method == "implicit" and not aero.has_casadi_form:
        raise ParameterError(f"method: 'implicit' needs a model with a CasADi form, not "
                             f"{trim.aero!r}")
    st = _Setting(model, trim.aero, float(trim.speed), preset, dict(overrides or {}),
                  trim.n_steps)
    kin = st.kinematics()
    if abs(kin.body_angle - trim.kinematics.body_angle) > 1e-12 or \
            abs(kin.sweep_amplitude - trim.kinematics.sweep_amplitude) > 1e-12:
        raise ParameterError("trim: its kinematics are not the preset "
                             f"{preset!r} with the given overrides")
    # the trend Φ(u) = Φ(0) + k u at fixed Φ(0): d/dk = u d/dΦ (chain rule, no own difference)
    trend = "sweep_trend_deg_per_m_s"
    own = tuple(dict.fromkeys("sweep_amplitude_deg" if n == trend else n for n in inputs))
    if method == "implicit":
        how = ("implicit: -G_z^-1 G_theta, G_z exact (CasADi), G_theta central difference of G"
               " at the trim")
        results = [(d, how) for d in _implicit(st, trim, own)]
    else:
        steps = STEPS if aero.has_casadi_form else UVLM_STEPS
        results = _differences(st, trim, own, central, steps)
    by_name = dict(zip(own, results, strict=True))
    if trend in inputs:
        d, how = by_name["sweep_amplitude_deg"]
        by_name[trend] = (st.speed * d, f"speed x d/d(sweep_amplitude_deg); {how}")
    rows = [SensitivityRow(name, _base_value(st, name), UNITS[name], _range(st, name),
                           *by_name[name][0], by_name[name][1]) for name in inputs]
    return SensitivityResult(st.speed, trim.aero,
                             (trim.frequency_hz, trim.phi_mean_deg, trim.alpha_mean_deg), rows)

"""Per-speed kinematics presets of the hawkmoth (``insectdyn/data/kinematics_presets.toml``).

The speeds and the starting trim parameters f, φ̄, ᾱ are the paper's Table 1 without body
aerodynamics (:data:`insectdyn.reference.paper.PAPER_TABLE1`); trim replaces the latter three.
Every other column of the preset file carries its source or ``assumed:`` reason; the resulting
:class:`~insectdyn.kinematics.wing.WingKinematics` keeps them in ``provenance``. Between the
tabulated speeds the columns are interpolated linearly.
"""

from __future__ import annotations

import copy
import math
import tomllib
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from insectdyn.errors import ParameterError
from insectdyn.kinematics.wing import FourierSeries, SideKinematics, WingKinematics
from insectdyn.model.ranges import InputRange, parse_range, warn_outside
from insectdyn.reference.paper import PAPER_TABLE1, PAPER_TABLE1_CITATION
from insectdyn.validation import require_positive, require_range

PRESET_FILE = "kinematics_presets.toml"


DEFAULT_PRESET = "default"


def default_preset_path() -> Path:
    """The package's preset file, ``kinematics_presets.toml``."""
    return Path(str(resources.files("insectdyn.data").joinpath(PRESET_FILE)))


def _read(path: str | Path | None) -> dict[str, Any]:
    """The parsed preset file (``None``: the package's), read-only to the callers: parsed once
    per version of the file (its path, modification time and size), so that a trim, a
    stability task and a sensitivity unit (52 reads) do not parse it again (2.5 ms a parse),
    and a file rewritten meanwhile (``insectdyn calibrate``'s ``write_preset``) is read anew."""
    p = default_preset_path() if path is None else Path(path)
    if not p.is_file():
        raise ParameterError(f"kinematics preset file {p}: not found")
    st = p.stat()
    return _parse(str(p.resolve()), st.st_mtime_ns, st.st_size)


@cache
def _parse(path: str, mtime_ns: int, size: int) -> dict[str, Any]:
    """The TOML of ``path`` at that modification time and size (the cache's key)."""
    try:
        return tomllib.loads(Path(path).read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ParameterError(f"kinematics preset file {path}: invalid TOML ({exc})") from None


def _sections(doc: dict[str, Any]) -> dict[str, dict[str, Any]]:
    """The named preset sections of a parsed file (tables without a ``value`` column: the
    default preset's columns are tables with one)."""
    return {k: v for k, v in doc.items() if isinstance(v, dict) and "value" not in v}


def preset_names(path: str | Path | None = None) -> list[str]:
    """The presets of the file: ``"default"`` (the sourced columns) and its sections, e.g.
    ``"calibrated-qs"``."""
    return [DEFAULT_PRESET, *_sections(_read(path))]


def preset_section(name: str, path: str | Path | None = None) -> dict[str, Any] | None:
    """The section ``name`` of the preset file as written (columns, fit residual, flags), or
    None if the file has none."""
    section = _sections(_read(path)).get(name)
    return None if section is None else copy.deepcopy(section)  # the parse is shared


def _load_table(preset: str = DEFAULT_PRESET, path: str | Path | None = None,
                ) -> tuple[dict[str, np.ndarray], dict[str, str], dict[str, InputRange]]:
    """Columns, provenance and literature ranges of ``preset``: the default columns, with the
    columns of the preset's section (``[calibrated-qs]``) in place of the default ones."""
    doc = _read(path)
    rows = sorted((r for r in PAPER_TABLE1 if not r["body"]), key=lambda r: r["u_e"])
    speeds = np.array([r["u_e"] for r in rows])
    values, provenance, ranges = {}, {}, {}
    for key, entry in doc.items():
        if isinstance(entry, dict) and "value" in entry:
            values[key] = np.asarray(entry["value"], dtype=float)
            provenance[key] = (f"source: {entry['source']}" if "source" in entry
                               else f"assumed: {entry['assumed']}")
            rng = parse_range(key, entry, len(rows))
            if rng is not None:
                ranges[key] = rng
    if preset != DEFAULT_PRESET:
        section = doc.get(preset)
        if not isinstance(section, dict) or "value" in section:
            raise ParameterError(f"preset: {preset!r} not in {PRESET_FILE}; allowed: "
                                 f"{', '.join(preset_names(path))}")
        for key, entry in section.items():
            if isinstance(entry, dict) and "value" in entry:
                if key not in values:
                    raise ParameterError(f"{preset}.{key}: not a column of the default preset")
                values[key] = np.asarray(entry["value"], dtype=float)
                provenance[key] = (f"source: {entry['source']}" if "source" in entry
                                   else f"assumed: {entry['assumed']}")
    values["speed_m_s"] = speeds
    provenance["speed_m_s"] = f"source: the paper's flight speeds, {PAPER_TABLE1_CITATION}"
    for key, what in (("f_hz", "trimmed frequencies"), ("phi_mean_deg", "trimmed mean sweep"),
                      ("alpha_mean_deg", "trimmed mean rotation")):
        name = "frequency_hz" if key == "f_hz" else key
        values[name] = np.array([r[key] for r in rows])
        provenance[name] = (f"source: the paper's {what} without body aerodynamics (a starting "
                            f"value; trim replaces it), {PAPER_TABLE1_CITATION}")
    if any(len(v) != len(rows) for v in values.values()):
        raise ParameterError(f"{PRESET_FILE}: every column needs one entry per speed of the "
                             f"paper's Table 1 ({len(rows)})")
    for key, rng in ranges.items():
        warn_outside(f"{preset}.{key}" if preset != DEFAULT_PRESET else key, values[key], rng,
                     speeds)
    return values, provenance, ranges


def preset_ranges(preset: str = DEFAULT_PRESET) -> dict[str, InputRange]:
    """The literature ranges of the preset's columns (per speed)."""
    return _load_table(preset)[2]


def preset_speeds() -> np.ndarray:
    """The tabulated flight speeds (m/s)."""
    return _load_table()[0]["speed_m_s"].copy()


def preset_columns(speed: float, preset: str = DEFAULT_PRESET) -> dict[str, float]:
    """The columns of ``preset`` interpolated at ``speed`` (degrees, Hz)."""
    table = _load_table(preset)[0]
    speeds = table["speed_m_s"]
    require_range("speed", speed, float(speeds[0]), float(speeds[-1]), unit="m/s")
    return {k: float(np.interp(speed, speeds, v)) for k, v in table.items()}


def mid_downstroke_rotation(alpha_incidence: float, speed: float, stroke_plane: float,
                            r2: float, sweep_rate: float, deviation_rate: float,
                            phi_mean: float) -> float:
    """Rotation angle α (rad) giving the geometric incidence ``alpha_incidence`` at r2 at
    mid-downstroke: α = incidence + atan2(W_n, W_t), where the wing section's velocity relative to
    still air in the stroke plane is W_t = r2 φ̇ + u cos β cos φ̄ and normal to it
    W_n = u sin β + r2 θ̇ (flight speed u along the ground x axis)."""
    w_t = r2 * sweep_rate + speed * math.cos(stroke_plane) * math.cos(phi_mean)
    w_n = speed * math.sin(stroke_plane) + r2 * deviation_rate
    return alpha_incidence + math.atan2(w_n, w_t)


def kinematics_preset(speed: float, r2: float, preset: str = DEFAULT_PRESET,
                      overrides: dict[str, float] | None = None) -> WingKinematics:
    """Symmetric hawkmoth kinematics at flight speed ``speed`` (m/s) for a wing with
    second-moment radius ``r2`` (m), from ``preset`` (``"default"``: the sourced columns; a
    section of the preset file such as ``"calibrated-qs"``), with the columns in ``overrides``
    (e.g. ``{"body_angle_deg": 30.0}``, the sensitivity's perturbations) replaced.

    φ(t) = φ̄ − (Φ/2) cos ωt (downstroke from t = 0 to T/2), θ(t) = θ_A sin 2ωt,
    α(t) = ᾱ − A_α sin ωt with A_α from :func:`mid_downstroke_rotation`.
    """
    require_positive("r2", r2, "m")
    provenance = _load_table(preset)[1]
    col = preset_columns(speed, preset)
    for key, value in (overrides or {}).items():
        if key not in col:
            raise ParameterError(f"overrides: {key!r} is not a preset column; allowed: "
                                 f"{', '.join(sorted(col))}")
        col[key] = float(value)
        provenance[key] = f"assumed: {value:g} set by the caller (overrides)"
    f = col["frequency_hz"]
    omega = 2 * math.pi * f
    half_sweep = math.radians(col["sweep_amplitude_deg"]) / 2
    dev = math.radians(col["deviation_amplitude_deg"])
    beta, chi = math.radians(col["stroke_plane_deg"]), math.radians(col["body_angle_deg"])
    phi_mean, alpha_mean = math.radians(col["phi_mean_deg"]), math.radians(col["alpha_mean_deg"])
    # Mid-downstroke (ωt = π/2): φ̇ = ω Φ/2, θ̇ = 2ω θ_A cos(π) = −2ω θ_A.
    alpha_down = mid_downstroke_rotation(
        math.radians(col["mid_downstroke_incidence_deg"]), speed, beta, r2,
        omega * half_sweep, -2 * omega * dev, phi_mean)
    amp = alpha_mean - alpha_down
    side = SideKinematics(
        sweep=FourierSeries(phi_mean, cos=(-half_sweep,)),
        deviation=FourierSeries(0.0, sin=(0.0, dev)),
        rotation=FourierSeries(alpha_mean, sin=(-amp,)),
    )
    provenance = dict(provenance)
    provenance["rotation_amplitude"] = (
        f"computed: {math.degrees(amp):.2f} deg for the mid-downstroke incidence at r2 = "
        f"{r2 * 1e3:.2f} mm")
    return WingKinematics(frequency_hz=f, left=side, stroke_plane_angle=beta, body_angle=chi,
                          provenance=provenance)

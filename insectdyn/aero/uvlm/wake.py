"""Vortex sheets of the UVLM: the bound rings and wakes of all surfaces (and their mirror
images) packed for the numba kernels, and the velocity they induce (K&P sec. 13.12)."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from insectdyn.aero import kernels
from insectdyn.aero.uvlm.options import UVLMOptions
from insectdyn.aero.uvlm.surfaces import _Surface


def _pack(surfaces: Sequence[_Surface], which: str, t: float, options: UVLMOptions,
          symmetry: bool, convect: bool = False, core0: float | None = None) -> np.ndarray:
    """Structure-of-arrays segment block of all bound sheets or all wakes (plus images): the
    wake's filaments and strengths as drawn and exported (:meth:`UVLMSolver.wake_segments`);
    velocities are evaluated from the vertex form of :func:`_pack_vertices`.

    Cores from :meth:`_Surface.cores`; ``convect`` selects the cores for evaluation at wake
    vertices; ``core0`` overrides the wake's initial core (the steady solver's straight wake
    uses the bound core)."""
    growth = 4.0 * options.lamb_oseen_a * options.nu
    squire = options.squire_a1 / options.nu
    sizes = []
    for s in surfaces:
        rows = s.nc if which == "bound" else s.n_rows
        sizes.append(kernels.sheet_segment_count(rows, s.ns) if rows > 0 else 0)
    total = sum(sizes) * (2 if symmetry else 1)
    out = np.empty((kernels.SOA_ROWS, total))
    k = 0
    for mirror in (False, True) if symmetry else (False,):
        for s, size in zip(surfaces, sizes, strict=True):
            if size == 0:
                continue
            first, floor = s.cores(convect, foreign=False)
            k0 = k
            if which == "bound":
                k = kernels.pack_sheet_segments(
                    s.rings, s.gamma, s.sign, np.zeros(s.nc + 1), first, 0.0, 0.0, first, out,
                    k, mirror,
                )
            else:
                ages = t - s.wake_birth[: s.n_rows + 1]
                k = kernels.pack_sheet_segments(
                    s.wake_verts[: s.n_rows + 1], s.wake_gamma[: s.n_rows], s.sign, ages,
                    s.core0_sq if core0 is None else core0, growth, squire, first, out, k,
                    mirror,
                )
            if convect:  # Krasny desingularisation of the wake's self-induced motion
                np.maximum(out[7, k0:k], floor, out=out[7, k0:k])
    return out


#: Vertex blocks of structured sheets for :func:`kernels.sheet_velocity`:
#: (verts (3, V), span legs, chord legs (LEG_ROWS, V), blocks (B, 3), scully).
Sheets = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]


def _pack_vertices(surfaces: Sequence[_Surface], kinds: Sequence[str], t: float,
                   options: UVLMOptions, symmetry: bool, convect: bool = False,
                   core0: float | None = None, target: int | None = None) -> Sheets:
    """Vertex blocks of the bound sheets and/or wakes (``kinds`` from "bound", "wake") of all
    surfaces, plus their mirror images: the same legs, strengths and cores as :func:`_pack`
    (``convect``: cores for evaluation at wake vertices, floored by Krasny's smoothing;
    ``core0`` overrides the wake's initial core), evaluated per vertex; the convection legs in
    float32 with ``UVLMOptions.wake_precision="single"``.  ``target``: the index
    of the surface whose points will see the sheets; every other surface and every image gets
    its cross core (``UVLMOptions.cross_core_fraction``) as a floor."""
    growth = 4.0 * options.lamb_oseen_a * options.nu
    squire = options.squire_a1 / options.nu
    scully = options.core_profile == "scully"
    items = []
    for kind in kinds:
        for idx, s in enumerate(surfaces):
            rows = s.nc if kind == "bound" else s.n_rows
            if rows > 0:
                items.append((kind, idx, s, rows))
    nv = sum(kernels.sheet_vertex_count(rows, s.ns) for _, _, s, rows in items)
    nv *= 2 if symmetry else 1
    verts = np.empty((3, nv))
    legs = np.float32 if convect and options.wake_precision == "single" else np.float64
    span = np.empty((kernels.LEG_ROWS, nv), dtype=legs)
    chord = np.empty((kernels.LEG_ROWS, nv), dtype=legs)
    blocks = np.empty((len(items) * (2 if symmetry else 1), 3), dtype=np.int64)
    v0 = 0
    b = 0
    for mirror in (False, True) if symmetry else (False,):
        for kind, idx, s, rows in items:
            foreign = target is not None and (mirror or idx != target)
            first, floor = s.cores(convect, foreign)
            if kind == "bound":
                v1 = kernels.pack_sheet_vertices(
                    s.rings, s.gamma, s.sign, np.zeros(s.nc + 1), first, 0.0, 0.0, first,
                    floor, mirror, scully, verts, span, chord, v0,
                )
            else:
                ages = t - s.wake_birth[: rows + 1]
                v1 = kernels.pack_sheet_vertices(
                    s.wake_verts[: rows + 1], s.wake_gamma[:rows], s.sign, ages,
                    s.core0_sq if core0 is None else core0, growth, squire, first, floor,
                    mirror, scully, verts, span, chord, v0,
                )
            blocks[b] = (v0, v1, s.ns + 1)
            v0, b = v1, b + 1
    return verts, span, chord, blocks, scully


def _velocity(points: np.ndarray, sheets: Sheets) -> np.ndarray:
    verts, span, chord, blocks, scully = sheets
    if verts.shape[1] == 0 or points.shape[0] == 0:
        return np.zeros((points.shape[0], 3))
    return kernels.sheet_velocity(points, verts, span, chord, blocks, scully)


def _wing_sheets(surfaces: Sequence[_Surface], kinds: Sequence[str], t: float,
                 options: UVLMOptions, symmetry: bool, core0: float | None = None,
                 ) -> list[Sheets]:
    """The sheets as seen from the points of each surface (:func:`_pack_vertices` with that
    surface as ``target``); one shared pack when there is no cross core."""
    if options.cross_core_fraction == 0.0:
        return [_pack_vertices(surfaces, kinds, t, options, symmetry, core0=core0)] * len(surfaces)
    return [_pack_vertices(surfaces, kinds, t, options, symmetry, core0=core0, target=i)
            for i in range(len(surfaces))]


def _induced(points: Sequence[np.ndarray], sheets: Sequence[Sheets]) -> np.ndarray:
    """Velocity induced at each surface's ``points`` by its ``sheets`` (:func:`_wing_sheets`),
    concatenated; one kernel call when all surfaces see the same sheets."""
    if all(sh is sheets[0] for sh in sheets):
        return _velocity(np.concatenate(points), sheets[0])
    return np.concatenate([_velocity(p, sh) for p, sh in zip(points, sheets, strict=True)])


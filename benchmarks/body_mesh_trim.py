"""Body-mesh convergence of the ``uvlm+body`` periodic trim (issue 10: the faded body loads
against the panel count; issue 13: Table 1 converged to 0.05 Hz and 0.1°).

At each speed the ``uvlm`` periodic trim is computed once (default lattice, 40 steps), then the
``uvlm+body`` trim from it (its unknowns and Jacobian, as the study does) for each body mesh
(``--meshes``, n_axial x n_circ; the default body is 32 x 20). Prints f, φ̄, ᾱ per mesh, their
change against the finest mesh, the body effect Δ(with − without) and the trim's wall time as
a ratio to the default mesh's, and writes them to ``benchmarks/results/body_mesh_trim.json``.

    NUMBA_NUM_THREADS=1 python benchmarks/body_mesh_trim.py --speeds 0 2 3
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import insectdyn
from insectdyn.aero.coupled import CoupledUVLMBody
from insectdyn.flight.trim import trim

DEFAULT_MESH = (32, 20)


def _mesh(text: str) -> tuple[int, int]:
    a, c = text.lower().split("x")
    return int(a), int(c)


def run(speeds: list[float], meshes: list[tuple[int, int]]) -> list[dict]:
    model = insectdyn.load_model()
    rows = []
    for speed in speeds:
        wings = trim(model, speed, aero="uvlm")
        if not wings.converged:
            print(f"{speed:g} m/s: no uvlm periodic trim (residual {wings.residual:.2g}); skipped")
            continue
        for n_axial, n_circ in meshes:
            aero = CoupledUVLMBody(n_axial=n_axial, n_circ=n_circ).bind(model)
            tic = time.perf_counter()
            body = trim(model, speed, aero=aero, initial=wings)
            rows.append({
                "speed": speed, "mesh": f"{n_axial}x{n_circ}",
                "panels": aero.panel_body.mesh.n_panels, "converged": body.converged,
                "residual": body.residual, "evaluations": body.iterations,
                "wall_s": time.perf_counter() - tic,
                "f_hz": body.frequency_hz, "phi_deg": body.phi_mean_deg,
                "alpha_deg": body.alpha_mean_deg,
                "delta_f_hz": body.frequency_hz - wings.frequency_hz,
                "delta_phi_deg": body.phi_mean_deg - wings.phi_mean_deg,
                "delta_alpha_deg": body.alpha_mean_deg - wings.alpha_mean_deg})
    return rows


def report(rows: list[dict]) -> None:
    print("| u m/s | body mesh | panels | f Hz | φ̄ ° | ᾱ ° | Δ to finest f / φ̄ / ᾱ "
          "| body effect Δf / Δφ̄ / Δᾱ | evaluations | time / default mesh |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for speed in sorted({r["speed"] for r in rows}):
        at = [r for r in rows if r["speed"] == speed]
        finest = max(at, key=lambda r: r["panels"])
        base = next((r for r in at if r["mesh"] == "x".join(map(str, DEFAULT_MESH))), finest)
        for r in at:
            mark = "" if r["converged"] else f" (not converged, {r['residual']:.2g})"
            print(f"| {speed:g} | {r['mesh']} | {r['panels']} | {r['f_hz']:.4f} "
                  f"| {r['phi_deg']:.3f} | {r['alpha_deg']:.3f} "
                  f"| {r['f_hz'] - finest['f_hz']:+.4f} / {r['phi_deg'] - finest['phi_deg']:+.3f}"
                  f" / {r['alpha_deg'] - finest['alpha_deg']:+.3f} "
                  f"| {r['delta_f_hz']:+.3f} / {r['delta_phi_deg']:+.3f} / "
                  f"{r['delta_alpha_deg']:+.3f} | {r['evaluations']} "
                  f"| {r['wall_s'] / base['wall_s']:.2f}{mark} |")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--speeds", type=float, nargs="+", default=[2.0])
    parser.add_argument("--meshes", type=_mesh, nargs="+",
                        default=[(24, 16), DEFAULT_MESH, (48, 30)])
    parser.add_argument("--out", type=Path,
                        default=Path(__file__).parent / "results" / "body_mesh_trim.json")
    args = parser.parse_args()
    rows = run(args.speeds, args.meshes)
    report(rows)
    args.out.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()

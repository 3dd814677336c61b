"""Benchmark: mesh generation and global assembly of the full case-study track (scenarios/suburban.toml).

Prints: DOFs, nnz, half bandwidth (arc-length numbering vs reverse Cuthill-McKee), the time of each stage
(geometry, mesh, element matrices, COO -> CSR) against the goal of 10 s for mesh + assembly, and two same-run
baselines: (1) a per-element Python loop assembly (dict-of-keys into lil_matrix, the naive way) timed on the
first 2000 elements and extrapolated; (2) the raw scipy COO -> CSR conversion of the same number of entries (the
floor of any COO assembly). Also the per-call cost of the equivalent-load vector (16 contact points, equation 22)
and of the rail section state (equation 10) used every time step. Asserts nothing.

Run: ``nice .venv/bin/python benchmarks/bench_track_assembly.py [--scenario PATH]``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
import scipy.sparse as sp

ROOT = Path(__file__).resolve().parents[1]


def best_of(fn, n: int = 3) -> tuple[float, object]:
    best, out = np.inf, None
    for _ in range(n):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "suburban.toml"))
    args = ap.parse_args()

    from track_fe.config import load_track_config
    from track_fe.loads.transfer import LoadAssembler, rail_section_state
    from track_fe.mesh.track_mesh import build_mesh
    from track_fe.model.assembly import assemble, build_model, dof_numbering, element_matrices

    cfg = load_track_config(args.scenario)
    t_geo, geo = best_of(cfg.build_geometry, 1)
    t_mesh, mesh = best_of(lambda: build_mesh(cfg.structure, geo))
    t_el, mats = best_of(lambda: element_matrices(mesh))
    dof_map = dof_numbering(mesh)
    t_asm, (M, C, K) = best_of(lambda: assemble(mesh, dof_map, mats))
    t_model, model = best_of(lambda: build_model(mesh))
    rcm = build_model(mesh, "rcm")
    total = t_geo + t_mesh + t_model

    print(f"scenario: {args.scenario}")
    print(f"track length {geo.length:.1f} m, {mesh.info['n_sleepers']} sleepers, {mesh.n_nodes} nodes, "
          f"{mesh.beam_nodes.shape[0]} beams, {mesh.spring_nodes.shape[0]} springs")
    print(f"free DOFs {model.n_dofs}, nnz(K) {K.nnz}, half bandwidth: arc-length numbering {model.bandwidth}, "
          f"RCM {rcm.bandwidth}")
    print(f"geometry {t_geo:.3f} s | mesh {t_mesh:.3f} s | element matrices {t_el:.3f} s | "
          f"COO->CSR of M, C, K {t_asm - 0:.3f} s (incl. scatter) | build_model {t_model:.3f} s")
    print(f"mesh + assembly total {total:.2f} s; goal 10 s: ratio {total / 10.0:.2f}")

    # baseline 1: naive per-element loop assembly, extrapolated from the first n elements
    n = 2000
    bidx = dof_map[mesh.beam_nodes[:n]].reshape(-1, 12)
    Kn = sp.lil_matrix(K.shape)
    t = time.perf_counter()
    for e in range(n):
        idx = bidx[e]
        for a in range(12):
            if idx[a] < 0:
                continue
            for b in range(12):
                if idx[b] >= 0:
                    Kn[idx[a], idx[b]] += mats["beam_K"][e, a, b]
    t_loop = (time.perf_counter() - t) * (mesh.beam_nodes.shape[0] + mesh.spring_nodes.shape[0]) / n
    print(f"baseline naive loop assembly of K alone (extrapolated): {t_loop:.1f} s -> vectorized build_model is "
          f"{t_loop / t_model:.0f}x faster")
    # baseline 2: the floor of a COO assembly: converting the same number of entries once
    nent = 144 * (mesh.beam_nodes.shape[0] + mesh.spring_nodes.shape[0])
    rng = np.random.default_rng(0)
    r = rng.integers(0, K.shape[0], nent)
    c = np.clip(r + rng.integers(-60, 60, nent), 0, K.shape[0] - 1)
    t_floor, _ = best_of(lambda: sp.coo_matrix((np.ones(nent), (r, c)), shape=K.shape).tocsr())
    print(f"baseline raw COO->CSR of {nent} entries: {t_floor:.3f} s; assembly of M, C, K = "
          f"{t_asm / t_floor:.1f}x that floor")

    la = LoadAssembler(model, geo)
    sides = np.tile([0, 1], 8)
    s = np.linspace(600.0, 620.0, 16)
    f = rng.normal(size=(16, 3)) * 1e4
    t_load = best_of(lambda: [la.vector_from_equivalent(sides, s, f, f) for _ in range(200)], 3)[0] / 200
    u = rng.normal(size=model.n_dofs)
    t_state = best_of(lambda: [rail_section_state(model, 0, s[:8], u) for _ in range(200)], 3)[0] / 200
    t_zero = best_of(lambda: [np.zeros(model.n_dofs) for _ in range(200)], 3)[0] / 200
    print(f"per time step: load vector of 16 contact points {1e6 * t_load:.0f} us (of which allocating the "
          f"zero vector {1e6 * t_zero:.0f} us); section state of 8 points {1e6 * t_state:.0f} us")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

"""The moving active region under loads with implicit contact terms (contact dampers c_W and the interface
stiffness k_W of the coupled run, issue 17): across the region's moves it follows the full-length solution.

A region move must carry the load applied at t_n over, the implicit terms -D_c v_n - K_c u_n included (with the
interface stiffness that term is ~k_n u ~ 500 kN per wheel); recomputed from the load sample alone it kicked the
rail at every move (0.9 m/s in the coupled suburban run). Oracle: the full-length trapezoidal solution
(``method = "full"``) under the same load samples, computed here; the active region's own accuracy against it is
~1e-4 of the peak with the default margins (track_fe.dynamics.integration)."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from track_fe.config import load_track_config
from track_fe.dynamics.integration import IntegrationConfig
from track_fe.loads.rail_loads import RailLoads
from track_fe.loads.simulation import TrackSimulation

ROOT = Path(__file__).resolve().parents[1]
DT = 5e-4  # s, the coupled run's track step
V = 16.7  # m/s


def _run(method: str, cfg, n_steps: int, stiffness: bool):
    icfg = IntegrationConfig(method=method, dt=DT, jump=1.0)  # a move every metre: several in the run
    sim = TrackSimulation(cfg, icfg)
    g = sim.geometry
    side = np.array([0, 1])
    n = np.array([0.0, 0.0, 1.0])
    k_W = np.repeat((1.5e9 * np.outer(n, n) + 1e6 * np.eye(3))[None], 2, axis=0)  # Hertz-sized, N/m
    c_W = np.repeat((5e5 * np.eye(3))[None], 2, axis=0)  # creep-sized, N s/m

    def loads(k: int, u_ref: np.ndarray) -> RailLoads:
        s_c = 320.0 + V * k * DT
        s = np.array([float(g.s_rail(sd, s_c)[0]) for sd in (0, 1)])
        p = sim.centroid(side, s) + [0.0, 0.0, 0.08]
        f = np.array([[0.0, 2e3, -60e3], [0.0, -2e3, -60e3]])  # N on the rails
        if not stiffness:
            return RailLoads(side, s, p, f, np.ones(2, bool), c_W, np.zeros((2, 3)))
        return RailLoads(side, s, p, f, np.ones(2, bool), c_W, np.zeros((2, 3)), k_W, u_ref)

    u_ref = np.zeros((2, 3))
    sim.start(loads(0, u_ref))
    out = []
    for k in range(1, n_steps + 1):
        ld = loads(k, u_ref)
        sim.step(ld)
        u = np.stack([sim.rail_displacement(sd, ld.s_rail[sd:sd + 1])[0][0] for sd in (0, 1)])
        u_ref = u  # the vehicle holds the rail state of the last exchange (extrapolation = "constant")
        out.append(u)
    return np.array(out), sim


@pytest.fixture(scope="module")
def cfg():
    cfg = load_track_config(ROOT / "scenarios" / "suburban-short.toml")
    return dataclasses.replace(cfg, geometry=dataclasses.replace(cfg.geometry, s_start=250.0, s_end=400.0))


@pytest.mark.parametrize("stiffness", [True, False], ids=["dampers+stiffness", "dampers"])
def test_active_region_follows_the_full_solution_across_moves(cfg, stiffness):
    n_steps = 600  # 0.3 s, 5 m of travel
    u_a, sim_a = _run("active", cfg, n_steps, stiffness)
    u_f, _ = _run("full", cfg, n_steps, stiffness)
    assert sim_a.info["moves"] >= 3, sim_a.info  # the first placement and two moves
    peak = np.abs(u_f[..., 2]).max()
    assert 0.1e-3 < peak < 2e-3  # a 60 kN wheel load on the case-study track: ~0.4 mm
    err = np.abs(u_a - u_f).max(axis=(0, 1))
    assert err[2] < 1e-3 * peak, f"vertical: {err[2]:.3e} m against the peak {peak:.3e} m"
    # and no step-to-step jump at the moves beyond the full solution's own
    jump_a = np.abs(np.diff(u_a[..., 2], axis=0)).max()
    jump_f = np.abs(np.diff(u_f[..., 2], axis=0)).max()
    assert jump_a < 1.1 * jump_f + 1e-9

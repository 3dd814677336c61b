"""track_fe.analyses.spring_forces.SpringForcePeaks: pad and ballast forces of the FE track.

Oracles: (1) the assembled element matrices (track_fe.elements.matrices.spring_damper_matrices: the nodal forces
K_e u_e + C_e v_e of each spring for a random state), (2) static equilibrium: under a vertical point load the pads
carry the whole load (the rails are held only by the pads; the rail-end absorbers are dashpots, idle at rest),
(3) the peaks are the running maxima of the absolute forces, only near the loaded wheels."""

from __future__ import annotations

import numpy as np
import pytest

from track_fe.analyses.spring_forces import SpringForcePeaks
from track_fe.config import track_config_from_mapping
from track_fe.elements.matrices import spring_damper_matrices
from track_fe.loads.rail_loads import RailLoads
from track_fe.loads.simulation import TrackSimulation


@pytest.fixture(scope="module")
def sim():
    cfg = track_config_from_mapping({"geometry": {"include": "suburban", "s_start": 100.0, "s_end": 130.0}})
    return TrackSimulation(cfg)


class _State:
    def __init__(self, u, v):
        self.u, self.v = u, v


def _abs_forces(probe: SpringForcePeaks, state) -> np.ndarray:
    probe.peak[:] = 0.0
    probe.record(state, np.array([probe.s[0] - probe.margin + 1e-9, probe.s[-1]]))
    return probe.peak.copy()


def test_spring_forces_equal_the_element_matrices(sim):
    model, mesh = sim.model, sim.model.mesh
    rng = np.random.default_rng(5)
    u, v = rng.normal(size=model.n_dofs) * 1e-4, rng.normal(size=model.n_dofs) * 1e-3
    probe = SpringForcePeaks(model)
    got = _abs_forces(probe, _State(u, v))
    K, C = spring_damper_matrices(mesh.spring_A_W[probe.ids], mesh.spring_k[probe.ids], mesh.spring_c[probe.ids])
    full_u, full_v = model.full_vector(u), model.full_vector(v)
    nodes = mesh.spring_nodes[probe.ids]
    ue = np.concatenate([full_u[nodes[:, 0]], full_u[nodes[:, 1]]], axis=1)
    ve = np.concatenate([full_v[nodes[:, 0]], full_v[nodes[:, 1]]], axis=1)
    f_j_W = (np.einsum("nab,nb->na", K, ue) + np.einsum("nab,nb->na", C, ve))[:, 6:9]  # internal force at node j
    f_local = np.einsum("nji,nj->ni", mesh.spring_A_W[probe.ids], f_j_W)
    np.testing.assert_allclose(got, np.abs(f_local), rtol=1e-10, atol=1e-9 * np.abs(f_local).max())
    assert set(np.unique(probe.type)) == {2, 3, 4}


def test_pads_carry_a_static_point_load(sim):
    model, mesh = sim.model, sim.model.mesh
    F = np.array([0.0, -8.0e3, -90.0e3])  # N on the left rail: lateral and vertical
    pose = sim.geometry.rail(0, np.array([115.15]))
    loads = RailLoads(np.array([0]), pose.s_rail, pose.r_head_W, F[None, :])
    sim.start(loads)
    probe = SpringForcePeaks(model)
    pads = np.flatnonzero(probe.type == 2)
    # the pads' signed forces at their rail node, in W, from the state: internal force at j is f, at i it is -f
    u = model.full_vector(sim.state.u)
    nodes = mesh.spring_nodes[probe.ids[pads]]
    A = probe.A[pads]
    f_local = probe.k[pads] * np.einsum("nji,nj->ni", A, u[nodes[:, 1], :3] - u[nodes[:, 0], :3])
    rail = np.isin(nodes, np.concatenate([mesh.rail_nodes(0), mesh.rail_nodes(1)]))
    assert np.all(rail.sum(axis=1) == 1)  # every pad joins a rail node to a sleeper node
    sign = np.where(rail[:, 1], 1.0, -1.0)
    total_W = (sign[:, None] * np.einsum("nij,nj->ni", A, f_local)).sum(axis=0)
    np.testing.assert_allclose(total_W, F, rtol=0, atol=1e-6 * np.abs(F).max())
    # and the probe's peaks near the load are those forces' magnitudes (a static state: velocities zero)
    probe.record(sim.state, pose.s_rail)
    near = np.abs(probe.s[pads] - 115.15) <= probe.margin
    np.testing.assert_allclose(probe.peak[pads[near]], np.abs(f_local[near]), rtol=1e-12, atol=1e-9)
    assert np.all(probe.peak[pads[~near]] == 0.0)
    s = probe.summary()
    assert s["pad"]["vertical"] == pytest.approx(np.abs(f_local[:, 2]).max())
    assert abs(s["pad"]["vertical_s_m"] - 115.15) < 0.7  # the most loaded pad is the one under the load
    assert 0.2 * 90e3 < s["pad"]["vertical"] < 0.7 * 90e3  # the rail spreads the load over a few sleepers


def test_peaks_are_running_maxima(sim):
    model = sim.model
    probe = SpringForcePeaks(model)
    rng = np.random.default_rng(2)
    states = [_State(rng.normal(size=model.n_dofs) * 1e-4, np.zeros(model.n_dofs)) for _ in range(3)]
    singles = [_abs_forces(SpringForcePeaks(model), st) for st in states]
    for st in states:
        probe.record(st, np.array([probe.s[0] - probe.margin + 1e-9, probe.s[-1]]))
    np.testing.assert_array_equal(probe.peak, np.maximum.reduce(singles))
    probe.record(states[0], np.array([np.nan]))  # no loaded wheel: nothing changes
    np.testing.assert_array_equal(probe.peak, np.maximum.reduce(singles))

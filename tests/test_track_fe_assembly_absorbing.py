"""Absorbing boundaries (equations 8-9): the Lysmer dashpot c = rho A sqrt(E/rho) at the rail ends absorbs an
axial wave. Oracle: energy. With the pads made axially free and no Rayleigh damping, a sin^2 axial force pulse
(2.6 m wavelength, 9 elements) puts energy into both rails; without the end dashpots it stays (undamped
Newmark conserves it), with them less than 1 % (measured 0.05 %) remains once the waves have reached the ends."""

import dataclasses

import numpy as np
from track_fe_testgeom import ArcGeometry

from track_fe.dynamics.newmark import Newmark, NewmarkState, energy
from track_fe.loads.transfer import LoadAssembler
from track_fe.mesh.structure import AbsorbingBoundary, TrackStructure
from track_fe.mesh.track_mesh import build_mesh
from track_fe.model.assembly import build_model


def _remaining_energy(absorbing: bool) -> float:
    st = TrackStructure(absorbing=AbsorbingBoundary(enabled=absorbing))
    st = dataclasses.replace(
        st,
        rail=dataclasses.replace(st.rail, rayleigh_alpha=0.0, rayleigh_beta=0.0),
        pad=dataclasses.replace(st.pad, k_long=0.0, c_long=0.0),
    )
    model = build_model(build_mesh(st, ArcGeometry(length=18.0)))
    dt, T, F = 2.0e-6, 5.0e-4, 1.0e4
    integ = Newmark(model, dt, solver="splu")
    la = LoadAssembler(model)
    state = NewmarkState.zeros(model.n_dofs)
    peak = 0.0
    for k in range(1, 2501):  # 5 ms: pulse 0.5 ms, 9 m to either end at 5169 m/s = 1.7 ms
        t = k * dt
        f = F * np.sin(np.pi * t / T) ** 2 if t < T else 0.0
        fv = la.vector_from_equivalent([0, 1], [9.0, 9.0], [[f, 0, 0], [f, 0, 0]], np.zeros((2, 3)))
        state = integ.step(state, fv)
        e = energy(model.M, model.K, state)
        peak = max(peak, e)
    return e / peak


def test_lysmer_dashpots_absorb_the_axial_wave():
    kept_free = _remaining_energy(absorbing=False)
    kept_absorbing = _remaining_energy(absorbing=True)
    assert kept_free > 0.95
    assert kept_absorbing < 0.01  # measured 5e-4

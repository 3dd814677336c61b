"""The rigid-track rail expansions of the conformal contact from a table of sections (issue 16).

contact.conformal.RigidRailTable gives the renewed rail expansions of a rigid track from a grid of sections
(2 cm) computed blockwise, instead of evaluating the rail at every renewal about the wheelset's own section.
Oracles: every expansion it returns is :func:`contact.surfaces.rigid_expansion` about its own centre (the
independent per-call evaluation, to round-off of the vectorized rail path), the centre is the grid section nearest
the one asked for (within DS / 2), also at the ends of the line (the stencil stays on the track); and the contact
of a wheelset with the table's expansion equals the contact with the expansion centred exactly on it (the
expansion is a second-order series used within 5 cm of its centre: moving the centre by < 1 cm changes the rail
it describes by far less than the strip spacing; measured: forces within 2e-6 of the load (the contact stiffness turns
~0.1 nm of rail position into that), contact points within 0.3 um).
"""

import numpy as np

from contact import conformal
from contact.surfaces import STENCIL_H, rigid_expansion


def _suburban():
    from track_fe.geometry.track_geometry import DATA_DIR, TrackGeometry, load_geometry_toml

    return TrackGeometry.from_config(load_geometry_toml(DATA_DIR / "geometry_suburban.toml"))


def test_table_expansions_are_the_rigid_expansions_about_grid_sections():
    geo = _suburban()
    table = conformal.RigidRailTable(geo)
    rng = np.random.default_rng(3)
    asks = [rng.uniform(geo.s_begin, geo.s_end, 4) for _ in range(40)]
    asks += [np.array([geo.s_begin, geo.s_begin + 0.011, geo.s_end - 0.003, geo.s_end])]   # both ends
    for s0 in asks:
        ex = table.expansions(s0)
        for side in (0, 1):
            e = ex[side]
            assert e.R.shape == (3, 4, 3) and e.A.shape == (3, 4, 3, 3)
            # the centre: the nearest grid section, moved inwards where the stencil would leave the track
            grid = geo.s_begin + np.rint((s0 - geo.s_begin) / table.DS) * table.DS
            want = np.clip(grid, geo.s_begin + STENCIL_H, geo.s_end - STENCIL_H)
            np.testing.assert_allclose(e.s0, want, rtol=0, atol=1e-9)
            inner = (s0 > geo.s_begin + STENCIL_H) & (s0 < geo.s_end - STENCIL_H)
            assert np.abs(e.s0 - s0)[inner].max(initial=0.0) <= 0.5 * table.DS + 1e-9
            ref = rigid_expansion(geo, side, e.s0)
            for name in ("R", "A", "centroid", "s_rail"):
                x, y = getattr(e, name), getattr(ref, name)
                np.testing.assert_allclose(x, y, rtol=0, atol=1e-10 * max(1.0, np.abs(y).max()), err_msg=name)
            assert not e.v_u.any() and not e.w_theta.any()
    assert len(table._slots) == table.MAX_BLOCKS   # the least recently used blocks were dropped


def test_contact_with_table_expansions_equals_the_exact_centre():
    """A wheelset in the first R = 300 m curve of the case-study line, off the grid: the table's expansion (rigid
    track, rail_state None) against the expansion about its own section (a rail state that displaces nothing
    takes contact.wheelset's exact path)."""
    from vehicle_mbs.config import load_vehicle_config
    from vehicle_mbs.contact_setup import build_contact_model

    geo = _suburban()
    cfg = load_vehicle_config("manchester_passenger_iberian")   # the Iberian-gauge wheelset of the line's car
    model = build_contact_model(cfg.vehicle, cfg.contact)
    assert model.config.normal_model == "conformal"
    V = 16.7
    checked = 0
    for s, y in ((350.0093, 0.0), (350.0093, 0.0062), (215.0131, 0.003)):   # curve, curve with flange, transition
        r_c, A_T = geo.centreline(np.array([s]))
        r_c, A_T = r_c[0], A_T[0]
        p_top = 0.5 * (geo.rail(0, np.array([s])).r_head_W[0] + geo.rail(1, np.array([s])).r_head_W[0])
        # lower the wheelset until a wheel carries ~50 kN
        def pose(dz, p_top=p_top, A_T=A_T, y=y, s=s):
            p = p_top + A_T @ np.array([0.0, y, model.r0 + dz])
            return (p[None], A_T[None], (A_T @ np.array([V, 0.0, 0.0]))[None],
                    (A_T @ np.array([0.0, V / model.r0, 0.0]))[None], np.array([s]))

        lo, hi = -0.01, 0.01
        for _ in range(40):
            dz = 0.5 * (lo + hi)
            if conformal.evaluate(model, geo, *pose(dz))[0].N.max() > 5e4:
                lo = dz
            else:
                hi = dz
        args = pose(lo)
        a, wa = conformal.evaluate(model, geo, *args)
        b, wb = conformal.evaluate(model, geo, *args, rail_state=lambda side, s_rail: None)
        assert a.N.max() > 3e4
        assert abs(wa.rigid[0].s0[0] - wb.rigid[0].s0[0]) > 1e-3     # the two expansions have other centres
        np.testing.assert_array_equal(a.active, b.active)
        # 1e-5 of the load: the contact stiffness (~1e9 N/m) turns 0.5 nm of rail position into that much
        scale = np.abs(b.force_W).max()
        np.testing.assert_allclose(a.force_W, b.force_W, rtol=0, atol=1e-5 * scale)
        np.testing.assert_allclose(a.moment_W, b.moment_W, rtol=0, atol=1e-5 * scale)
        # the contact points within 1 um (the strips' load-weighted mean over a patch ~1 cm wide, 0.25 mm strips)
        np.testing.assert_allclose(a.p_rail_W, b.p_rail_W, rtol=0, atol=1e-6)
        checked += 1
    assert checked == 3

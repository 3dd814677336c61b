"""Flange contact varies continuously with the wheelset's lateral displacement (R = 300 m curve, 100 mm cant).

A level wheelset, held 0.1 mm below its touching height, is moved laterally in 5 um steps from tread contact,
over the near-conformal flange root (S1002 R 13 mm on the UIC60 gauge corner R 13 mm) to the flank. Oracles:

* rigid-body geometry: the deepest interpenetration of two rigid bodies is a 1-Lipschitz function of a rigid
  translation, so the largest penetration of each wheel may change by at most the step between neighbours (a
  missed deeper minimum, e.g. a warm-started flange-root point hiding the flank, breaks this);
* Hertz (eq 16): N = K d^1.5 with K below the near-conformal bound K_MAX (the MN spikes of an unbounded Hertz
  constant at the conformal root break this);
* the contact point jumps only where the deepest minimum changes, a few times along the sweep (a search that
  alternates between two minima breaks this);
* path independence: the contact of rigid surfaces is a function of the pose, so a sweep into the flank and
  back (warm starts carried over) reports the same points both ways.
"""

from __future__ import annotations

import numpy as np
import pytest

from contact.geometry_table import gauge_point_offset
from contact.wheelset import ContactConfig, WheelsetContactModel, WheelsetKinematics, evaluate_wheelset

R, CANT, S0, V = 300.0, 0.10, 50.0, 16.7
DY = 5e-6
K_MAX = 5e11  # N/m^1.5, above the near-conformal bound of contact.hertz (~4.7e11 for this pair)


@pytest.fixture(scope="module")
def curve():
    from track_fe.geometry.track_geometry import TrackGeometry

    model = WheelsetContactModel.from_config(ContactConfig(normal_model="hertz"))
    s = np.array([0.0, 100.0])
    geo = TrackGeometry.from_table(s, np.full(2, -1.0 / R), np.full(2, CANT), np.zeros(2), gauge=1.435,
                                   inclination="1/40",
                                   gauge_point_offset=gauge_point_offset(model.rails[0], np.arctan(1 / 40)))
    r_c, A_T = geo.centreline(np.array([S0]))
    return model, geo, r_c[0], A_T[0]


def _kin(curve, y, z, phi=0.0):
    """Wheelset at lateral y, height z (m) and roll phi (rad) in the track frame at S0, rolling at V."""
    model, geo, r_c, A_T = curve
    c, s = np.cos(phi), np.sin(phi)
    A_S = A_T @ np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    p = r_c + A_T @ np.array([0.0, y, z])
    omega = A_S @ np.array([0.0, V / model.r0, 0.0])
    return WheelsetKinematics(p, A_S, A_T @ np.array([V, 0.0, 0.0]), omega, S0)


def _max_pen(wc):
    pen = np.zeros(2)
    for p in wc.points:
        if p.active:
            pen[p.side] = max(pen[p.side], p.penetration)
    return pen


def _sweep(curve, ys, zs, phis, warm=None):
    model, geo = curve[0], curve[1]
    rows = []
    for y, z, phi in zip(ys, zs, phis):
        wc, warm = evaluate_wheelset(model, geo, _kin(curve, y, z, phi), warm=warm)
        f_T = curve[3].T @ wc.force_W
        N = np.zeros(2)
        ang = 0.0
        for p in wc.points:
            if p.active:
                N[p.side] += p.normal_force
                if p.patch == 1 and p.side == 0:
                    ang = max(ang, p.contact_angle)
        rows.append((y, *_max_pen(wc), *N, f_T[1], f_T[2], ang))
    return np.array(rows), warm


def _height(curve, y, phi=0.0):
    """Height z (m) of the wheelset centre in the track frame at which the deepest point of either wheel touches,
    and the side (0, 1) that touches."""
    model, geo = curve[0], curve[1]
    lo, hi = 0.3, 0.7
    for _ in range(36):
        z = 0.5 * (lo + hi)
        if _max_pen(evaluate_wheelset(model, geo, _kin(curve, y, z, phi))[0]).max() > 0.0:
            lo = z
        else:
            hi = z
    pen = _max_pen(evaluate_wheelset(model, geo, _kin(curve, y, lo, phi))[0])
    return hi, int(np.argmax(pen))


@pytest.mark.timeout(300)
def test_lateral_sweep_through_flange_contact_is_continuous(curve):
    # the left rail is the outer rail of this right-hand curve: the wheelset moves left (+y) into the flange.
    # Path: level wheelset (phi = 0), height 0.1 mm below the touching height on a 0.25 mm grid, linearly
    # interpolated in between, so that the fine sweep is a Lipschitz path in (y, z)
    yc = np.arange(0.0040, 0.0090 + 1e-9, 2.5e-4)
    zc = np.array([_height(curve, y)[0] - 1e-4 for y in yc])
    ys = np.arange(yc[0], yc[-1], DY)
    zs = np.interp(ys, yc, zc)
    phis = np.zeros_like(ys)
    r, warm = _sweep(curve, ys, zs, phis)
    pen, N, ang = r[:, 1:3], r[:, 3:5], r[:, 7]
    # the sweep covers tread-only, flange-root and flank contact of the outer wheel
    assert np.any(ang == 0.0) and np.any((ang > 0.2) & (ang < 0.7)) and ang.max() > 1.0
    # rigid-body Lipschitz bound of the deepest penetration: |dy| + |dz| (a translation moves every wheel point
    # by at most that)
    step = np.abs(np.diff(ys)) + np.abs(np.diff(zs))
    assert np.all(np.abs(np.diff(pen, axis=0)) <= step[:, None] * (1 + 1e-6) + 1e-9)
    assert pen[:, 0].max() > 5e-5 and pen[:, 0].max() < 1e-3
    # loads stay physical: at most K_MAX d^1.5 per point (no MN spikes of an unbounded conformal Hertz constant;
    # the normal force itself may still change fast where the wheel curvature of the piecewise S1002 definition
    # jumps, root arc -> flank, and the Hertz constant with it)
    d_max = pen.max()
    assert N.max() < 2 * K_MAX * d_max**1.5
    jump = np.abs(np.diff(ang)) > 0.1
    assert jump.sum() <= 4  # a handful of contact jumps over the sweep, not chattering between two minima


@pytest.mark.timeout(300)
def test_flange_contact_does_not_depend_on_the_path(curve):
    # oracle: the contact of rigid surfaces is a function of the pose. Into the flank and back out along the
    # same path (warm starts carried over, as in a time integration): on the way back the warm start sits on
    # the flank while the root becomes the deeper minimum; the search must report the same point both ways
    yc = np.arange(0.0060, 0.0085 + 1e-9, 2.5e-4)
    zc = np.array([_height(curve, y)[0] - 1e-4 for y in yc])
    ys = np.arange(yc[0], yc[-1], 2 * DY)
    zs = np.interp(ys, yc, zc)
    fwd, warm = _sweep(curve, ys, zs, np.zeros_like(ys))
    bwd, _ = _sweep(curve, ys[::-1], zs[::-1], np.zeros_like(ys), warm=warm)
    bwd = bwd[::-1]
    assert np.any(fwd[:, 7] > 1.0) and np.any((fwd[:, 7] > 0.2) & (fwd[:, 7] < 0.7))  # root and flank visited
    # the same point both ways: deepest penetration within 1 um (the flank holds shallow neighbouring minima,
    # ~1 mm apart, whose depths differ by 0.3 um) and the same contact region (angle within 0.1 rad; root and
    # flank are 0.7 rad apart). A lost contact or a point left on the wrong minimum breaks this
    np.testing.assert_allclose(bwd[:, 1:3], fwd[:, 1:3], rtol=0, atol=1e-6)   # deepest penetration, m
    np.testing.assert_allclose(bwd[:, 7], fwd[:, 7], rtol=0, atol=0.1)        # contact angle, rad

"""A free wheelset given a lateral offset on straight track follows Klingel's kinematic sine wave at low speed.

Oracle: L = 2 pi sqrt(r0 e / lambda) (Klingel 1883), lambda the equivalent conicity of the contact package's own
contact geometry (EN 15302 linearization of Delta r at the amplitude of each half wave, which matters for
S1002/UIC60: lambda falls from 0.23 at 2 mm to 0.18 at 3 mm), e half the lateral distance between the two tread
contact points of the centred wheelset, r0 their rolling radius. At 3 m/s inertia and creep corrections are a few
per cent of the kinematic wave, so each half wave must match pi sqrt(r0 e / lambda(A)) within 6 %.
"""

import numpy as np
import pytest

from contact.geometry_table import contact_table, equivalent_conicity, straight_track
from contact.wheelset import ContactConfig, WheelsetContactModel
from vehicle_mbs.free_wheelset import run_free_wheelset
from vehicle_mbs.wheelrail import ContactWheelRail


def test_free_wheelset_klingel_wavelength():
    model = WheelsetContactModel.from_config(ContactConfig(normal_model="hertz"))  # conicity of its rigid points
    geo = straight_track(model, 1.435, "1/40", length=100.0)
    centre = contact_table(model, geo, [0.0])[0]
    r0 = centre.radius[0]
    e = model.L + centre.u_wheel[0]
    res = run_free_wheelset(ContactWheelRail(model, geo), geo, mass=1813.0, inertia=(1120.0, 112.0, 1120.0),
                            r0=0.46, e_contact=0.75, speed=3.0, y0=0.002, axle_load=2 * 54546.0, t_end=4.0,
                            dt=2.5e-4)  # the spin-creep rate ~ f11 r^2 / (V Iyy) grows as 1/V
    assert np.all(res.n_active[res.t > 0.5] >= 2)  # both wheels in contact once the start drop is over
    y, s = res.y, res.s
    i = np.flatnonzero(np.sign(y[:-1]) != np.sign(y[1:]))
    s0 = s[i] - y[i] * (s[i + 1] - s[i]) / (y[i + 1] - y[i])
    assert len(s0) >= 3
    for a, b in zip(s0[:-1], s0[1:]):
        seg = (s >= a) & (s <= b)
        A = float(np.abs(y[seg]).max())
        ys = np.linspace(-A, A, 31)
        dr = np.array([row.delta_r for row in contact_table(model, geo, ys)])
        lam = equivalent_conicity(ys, dr, [0.999 * A])[0]
        half = np.pi * np.sqrt(r0 * e / lam)
        assert b - a == pytest.approx(half, rel=0.06), (A, lam)
    # the spin follows the rolling: omega r0 / v = 1 within the creepage
    np.testing.assert_allclose(res.spin * r0 / res.v, 1.0, atol=3e-3)

"""The car on the case-study line at 60 km/h (issue 4): stays on the track, flange contact on the leading outer
wheel in the R = 300 m curves, speed held within 0.5 %.

The full line (about 84 s simulated) is ``slow``; the default version runs 3 s inside the first (right-hand)
R = 300 m curve. The flange contact of the leading outer wheel must be sustained, not a bounce: with a flange
search that followed one of its two minima (root, flank) the wheel lost contact in 14 % of the records and Q
peaked at 6.7 times the static load; at the former 0.5 ms step the frozen flange normal still drove a ~180 Hz
wheelset roll oscillation (Q up to 2.8 x static). At the shipped 0.1 ms the wheel stays on the flange; the jump
of its single flange point between root and flank (Q ~80 <-> ~26 kN) is the contact model's (README, Known
limitations).
"""

import numpy as np
import pytest

from track_fe.geometry.track_geometry import DATA_DIR, TrackGeometry, load_geometry_toml
from vehicle_mbs.config import load_vehicle_config, track_end_for_car
from vehicle_mbs.simulation import VehicleSimulation


def _run(s_start, t_end):
    geo = TrackGeometry.from_config(load_geometry_toml(DATA_DIR / "geometry_suburban.toml"))
    # the shipped step (0.1 ms, see the accuracy study); the run is deterministic for a given contact package
    cfg = load_vehicle_config("manchester_passenger_iberian", {"run": {"s_start": s_start}})
    sim = VehicleSimulation(cfg, geo)
    sim.settle()
    if t_end is None:
        t_end = (track_end_for_car(cfg, geo) - s_start) / cfg.run.speed
    sim.advance(t_end)  # raises Derailment if the car leaves the track
    return sim, geo


def _check(sim, geo, curve_windows):
    r = sim.results()
    assert np.all(np.abs(r["speed"] / sim.speed_ref - 1) < 5e-3)
    s_lead = r["bodies"]["s"][:, 3]
    kappa = np.asarray(geo.kappa(s_lead))
    for a, b in curve_windows:
        m = (s_lead > a) & (s_lead < b)
        assert m.sum() > 100
        outer = np.where(kappa[m] < 0, 0, 1)  # right curve: outer = left (0); left curve: outer = right (1)
        flange = r["wheels"]["flange"][m][np.arange(m.sum()), outer]
        assert flange.mean() > 0.5
        # leading wheelset (wheels 0, 1): the outer wheel stays on the rail (static wheel load 54.5 kN)
        Q = r["wheels"]["Q"][m][np.arange(m.sum()), outer]
        Q_static = 44482.0 * 9.81 / 8
        assert np.mean(Q < 0.1 * Q_static) < 0.01
        assert np.percentile(Q, 99) < 2.0 * Q_static


def test_short_case_study_curve():
    sim, geo = _run(300.0, 3.0)
    _check(sim, geo, [(330.0, 360.0)])


@pytest.mark.slow
def test_full_case_study_line():
    sim, geo = _run(30.0, None)
    _check(sim, geo, [(280.0, 430.0), (930.0, 1190.0)])

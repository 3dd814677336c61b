"""Interface Jacobians on the two-mass toy (cosim.toy) against its monolithic solution (scipy DOP853, rtol 1e-12):
the track integrates the contact stiffness and damping it receives with the loads, the vehicle (Gauss-Seidel)
corrects the exchanged rail by the track's condensed compliance. Stable where the explicit exchange diverges,
second order in the macro step, and more accurate than the explicit exchange at the same step."""

import numpy as np
import pytest

from cosim.runner import run_inprocess
from cosim.schemes import CouplingSettings
from cosim.toy import ToyParams, ToyTrack, ToyVehicle, monolithic

#: the toy of tests/test_cosim_schemes.py (coupled modes near 66 and 109 Hz)
P = ToyParams(k_c=2e7, dt_vehicle=1e-5, dt_track=1e-5)
#: the real interface's proportions: half a wheelset on a Hertz contact (1.5e9 N/m) over 40 kg of rail on its pad
#: (the ~1 kHz rail-on-contact mode that limits the explicit exchange to 0.1 ms), excited near the wheel-rail
#: mode (82 Hz) by the irregularity
STIFF = ToyParams(m1=900.0, m2=40.0, k_c=1.5e9, c_c=1e3, k2=2.5e8, c2=3e4, w=600.0, dt_vehicle=1e-5, dt_track=1e-5)


def _err(scheme, H, dur, p=P, jac=True):
    """Max |z2 - z2_ref| over the macro-step ends relative to max |z2_ref| (rail displacement)."""
    v, t = ToyVehicle(p, jacobians=jac), ToyTrack(p)
    res = run_inprocess(v, t, CouplingSettings(scheme=scheme, macro_step=H, duration=dur, interface_jacobians=jac),
                        keep_states=True)
    tt = np.array([r.t for r in res.rail_states])
    z2 = np.array([r.u_W[0, 2] for r in res.rail_states])
    ref = monolithic(p, tt)[:, 2]
    return float(np.max(np.abs(z2 - ref)) / np.max(np.abs(ref)))


def test_jacobians_are_stable_where_explicit_exchange_diverges():
    """STIFF toy, H = 0.5 ms (half the rail-on-contact period): explicit Gauss-Seidel and Jacobi blow up, with
    the Jacobians Gauss-Seidel stays within 3 % of the monolithic rail displacement and Jacobi (track-side
    stiffness only) stays bounded."""
    assert _err("gauss-seidel", 5e-4, 0.02, STIFF, jac=False) > 1e3
    assert _err("jacobi", 5e-4, 0.02, STIFF, jac=False) > 1e3
    assert _err("gauss-seidel", 5e-4, 0.02, STIFF) < 3e-2
    assert _err("jacobi", 5e-4, 0.02, STIFF) < 1.0


def test_jacobians_extend_the_stable_macro_step_of_the_gentle_toy():
    """Explicit Jacobi fails at 1.6 ms and Gauss-Seidel at 3.2 ms (cosim/README.md); with the Jacobians both hold."""
    assert _err("jacobi", 1.6e-3, 0.051, jac=False) > 1.0
    assert _err("jacobi", 1.6e-3, 0.051) < 0.08
    assert _err("gauss-seidel", 3.2e-3, 0.051, jac=False) > 0.5
    assert _err("gauss-seidel", 3.2e-3, 0.051) < 0.03


@pytest.mark.parametrize("scheme, bound", [("gauss-seidel", 4e-4), ("jacobi", 4e-3)])
def test_jacobian_schemes_are_second_order_against_the_monolithic_solution(scheme, bound):
    Hs = [8e-4, 4e-4, 2e-4]
    errs = np.array([_err(scheme, H, 0.0256) for H in Hs])
    orders = np.log2(errs[:-1] / errs[1:])
    assert np.all(orders > 1.7), (errs, orders)
    assert errs[1] < bound, errs


def test_gauss_seidel_with_jacobians_beats_the_explicit_exchange():
    """Same macro step: the compliance correction removes most of the extrapolation error (10x on the toy)."""
    assert _err("gauss-seidel", 4e-4, 0.0256) < 0.2 * _err("gauss-seidel", 4e-4, 0.0256, jac=False)

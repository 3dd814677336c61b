"""The interface Jacobians on the real car and FE track (suburban-short, every axle in the R = 300 m curve): at a
macro step of 0.5 ms (explicit Gauss-Seidel with linear extrapolation diverges from 0.4 ms, cosim/README.md) the
coupled run with the track-side stiffness Jacobians, the vehicle holding the last rail state over the macro step,
is stable with one exchange per step, and its wheel loads and rail deflection stay within the stated tolerances of
the explicit run at 0.1 ms, computed in the same test as the reference (itself within 2.3 kN of the implicit
scheme at 0.1 ms). Tolerances: the 1/50/99 percentiles of every wheel's load within 3.5 %, every sample within
10 %, the rail's vertical displacement at the stations within 7 % of its peak (measured 2026-12-21: 2.7/1.0/1.3 %,
7.5 %, 23.5 um of a 442 um peak = 5.3 %; over 20 ms against the implicit reference the percentiles are within
2 %, cosim/README.md)."""

import numpy as np
import pytest

from cosim.adapters import RealCase
from cosim.config import cosim_section_from_mapping
from cosim.logread import loads_history, rail_history, read_log
from cosim.modes import run_coupled
from railcore.strict import load_toml

DUR = 0.01  # s


def _run(tmp_path, H, jac):
    doc = load_toml("scenarios/suburban-short.toml")
    doc["vehicle"]["run"] = {"s_start": 330.0, "s_end": 585.0}
    doc["vehicle"].setdefault("solver", {})["dt"] = 1e-4
    doc["cosim"]["observation_points"] = []
    doc["cosim"]["log_every"] = 1
    doc["cosim"]["track_dt"] = 1e-4  # the track at 0.1 ms in both runs (the reference's step)
    # with the Jacobians the vehicle holds the last rail state over the macro step (linear extrapolation of a rail
    # whose ~1 kHz mode the 2 kHz exchange aliases drove a macro-step sawtooth of +-8 kN, cosim/README.md)
    doc["cosim"]["coupling"].update({"macro_step": H, "interface_jacobians": jac,
                                     "extrapolation": "constant" if jac else "linear"})
    case = RealCase(doc, "scenarios", cosim_section_from_mapping(doc["cosim"]))
    out = tmp_path / f"H{H}_{int(jac)}"
    res = run_coupled(case, out, transport="inprocess", duration=DUR, progress=False, log_process=False)
    log = read_log(res.files["cosim_mcap"])
    L = loads_history(log)
    fz = -np.where(L.active[..., None], L.f_W, 0.0)[..., 2]
    Q = np.zeros((L.m, 8))
    for j in range(L.n):
        Q[:, L.wheel[j]] += fz[:, j]
    rails = {round(r.t, 7): r for r in rail_history(log)}
    return L, Q, rails, res


@pytest.mark.slow
def test_half_millisecond_macro_step_with_jacobians_against_the_tenth_millisecond_reference(tmp_path):
    L0, Q0, R0, _ = _run(tmp_path, 1e-4, False)
    L1, Q1, R1, res = _run(tmp_path, 5e-4, True)
    lin = read_log(res.files["cosim_mcap"]).topic("/cosim/dampers")  # the linearization's record in the log
    assert lin and all("k_W" in m and "u_ref_W" in m for m in lin)  # the Jacobians went over the wire
    np.testing.assert_allclose(L0.t, L1.t, rtol=0, atol=1e-9)  # the same sample times
    assert res.info["result"].iterations == [1] * 20  # one exchange per macro step
    rel = np.abs(Q1 - Q0) / Q0
    # the rail's vertical displacement at the stations at the common exchange times (every 0.5 ms)
    common = sorted(set(R0) & set(R1))
    assert len(common) >= 20
    du, peak = 0.0, 0.0
    for t in common:
        a, b = R0[t], R1[t]
        assert np.allclose(a.s_rail, b.s_rail, atol=1e-3)  # the car is where the reference's car is
        du = max(du, float(np.abs(a.u_W[:, 2] - b.u_W[:, 2]).max()))
        peak = max(peak, float(np.abs(a.u_W[:, 2]).max()))
    p0, p1 = (np.percentile(Q, [1, 50, 99], axis=0) for Q in (Q0, Q1))
    print(f"percentiles 1/50/99 max rel diff {np.abs(p1 / p0 - 1).max(axis=1)}; max |dQ|/Q {rel.max():.3f}; "
          f"rail |du_z| {du * 1e6:.1f} um of peak {peak * 1e6:.1f} um")
    assert np.all(np.abs(p1 / p0 - 1.0) < 0.035)
    assert rel.max() < 0.10
    assert du < 0.07 * peak

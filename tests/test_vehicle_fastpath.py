"""The vehicle pre-step's fast path against the straightforward evaluations it replaces (issue 4 "Performance").

* body states from the coordinate vectors = exudyn's per-node outputs, bit for bit, all through a run;
* the compiled force kernel (vehicle_mbs._prestep_nb.prestep_forces) = the numpy composition to round-off, and
  both = an independent per-wheel loop written here from the formulas in the docstrings (contact springs
  K_c = sum 1.5 N / delta n n^T capped at 4 m_ws / h^2 on the trace, their offsets and bias correction, spin
  dampers d = sum f11 r^2 / V, bump stops, settling dashpots), on random states that reach every branch
  (inactive slots, the cap, the 2 % update rule, open and closed bump stops, flexible rail velocities);
* with RAILCOSIM_NUMBA=0 the kernel runs interpreted and gives the same numbers (subprocess);
* whole runs: fast path and numpy path agree to round-off; sending loads and damping only when they change, and
  the array entry of the contact, leave the run bit for bit unchanged.
"""

import math
import os
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from contact.slots import NPATCH, NSLOT, SLOT_SIDE
from track_fe.geometry.track_geometry import DATA_DIR, TrackGeometry, load_geometry_toml
from vehicle_mbs.config import load_vehicle_config
from vehicle_mbs.simulation import VehicleSimulation

ROOT = Path(__file__).resolve().parents[1]


def _config(s_start=310.0, **solver):
    return load_vehicle_config("manchester_passenger_iberian",
                               {"run": {"s_start": s_start}, "solver": {"dt": 1e-4, "settle_time": 0.3, **solver}})


@pytest.fixture(scope="module")
def geo():
    return TrackGeometry.from_config(load_geometry_toml(DATA_DIR / "geometry_suburban.toml"))


@pytest.fixture(scope="module")
def sim(geo):
    s = VehicleSimulation(_config(), geo)
    s.settle()
    return s


# ------------------------------------------------------------------ random inputs
def random_case(sim, rng, *, settling=False, bump=False, rail_v=False):
    """Body states near the nominal layout and a contact batch with every kind of slot (m, m/s, N)."""
    p0, A0 = sim._placement(sim.s)
    p = p0 + rng.normal(0, 2e-3, (7, 3))
    A = np.empty((7, 3, 3))
    for i in range(7):  # small random rotation of the placed frame
        phi = rng.normal(0, 3e-4, 3)  # the car body yaw times 9.5 m must stay well inside the clearance
        th = np.linalg.norm(phi)
        k = phi / th
        Kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
        A[i] = A0[i] @ (np.eye(3) + math.sin(th) * Kx + (1 - math.cos(th)) * Kx @ Kx)
    V = 16.7
    v = V * A0[:, :, 0] + rng.normal(0, 0.05, (7, 3))
    w = rng.normal(0, 0.05, (7, 3))
    w[3:] += (V / 0.46) * A[3:, :, 1]
    if bump:  # push the front bogie sideways beyond the bump-stop clearance, the rear one the other way
        c = sim.vehicle.bump_stop.clearance
        p[1] += (c + 5e-3) * A[0][:, 1]
        p[2] -= (c + 2e-3) * A[0][:, 1]
    S = (4, NSLOT)
    act = rng.random(S) < 0.7
    # slots [left patch 0..2, right patch 0..2]: three patches on one wheel of the leading wheelset
    act[0] = [True, True, True, True, False, False]
    act[1] = [False, False, False, True, False, False]   # a wheel without contact
    pen = np.where(rng.random(S) < 0.9, rng.uniform(2e-5, 2e-4, S), 0.0)  # some not penetrating
    n = np.empty(S + (3,))
    for k in range(4):
        for c in range(NSLOT):
            ang = rng.uniform(-0.1, 1.2) * (1 if SLOT_SIDE[c] == 0 else -1)
            n[k, c] = A[3 + k] @ np.array([0.0, -math.sin(ang), math.cos(ang)])
    N = rng.uniform(1e4, 8e4, S)
    N[2, 0] = 0.0                          # an active point without load
    N[3, 1] = 4e6                          # a hard flange impact: the stiffness cap acts
    fn = np.where(act[..., None], N[..., None] * n, 0.0)
    ft = np.where(act[..., None], rng.normal(0, 5e3, S + (3,)), 0.0)
    pw = np.empty(S + (3,))
    for k in range(4):
        for c in range(NSLOT):
            y = (0.8 if SLOT_SIDE[c] == 0 else -0.8) + rng.normal(0, 0.01)
            pw[k, c] = p[3 + k] + A[3 + k] @ np.array([rng.normal(0, 0.01), y, -0.46])
    pw = np.where(act[..., None], pw, 0.0)
    f = fn + ft
    force = f.sum(axis=1)
    moment = np.cross(pw - p[3:, None], f).sum(axis=1)
    a = np.where(act, rng.uniform(2e-3, 8e-3, S), 0.0)
    b = np.where(act, rng.uniform(2e-3, 8e-3, S), 0.0)
    rr = np.where(act, rng.uniform(0.44, 0.48, S), 0.0)
    s_rail = np.where(act, 310.0 + rng.random(S), 0.0)
    batch = SimpleNamespace(active=act, penetration=np.where(act, pen, 0.0), f_normal_W=fn, f_tangent_W=ft,
                            p_wheel_W=pw, a=a, b=b, rolling_radius=rr, force_W=force, moment_W=moment,
                            s_rail=s_rail)
    rs = None
    if rail_v:
        table = {}

        def rs(side, s):
            if s > 310.9:
                return None
            return table.setdefault((side, s), SimpleNamespace(v_W=rng.normal(0, 0.02, 3)))
    # stiffnesses in the springs from a previous step: some within 2 %, some far off, some zero
    K_set = np.zeros((8, 3, 3))
    return p, A, v, w, batch, rs, settling, K_set


# ------------------------------------------------------------------ the independent oracle
def oracle(sim, p, A, v, w, batch, rs, settling, K_set):
    """Per-wheel loops from the formulas (module doc); returns FT (2,7,3), K (8,3,3), upd (8,), pts, d, om_rel."""
    lin = sim.lin
    h, k_cap = lin.dt, 4.0 * sim.vehicle.wheelset.mass / lin.dt**2
    FT = np.zeros((2, 7, 3))
    K_out = K_set.copy()
    upd = np.zeros(8, bool)
    pts = np.zeros((8, 3))
    e_c = 0.5 * sim.vehicle.wheelset.flange_back_spacing + 0.070
    for k in range(4):
        i = 3 + k
        if settling:  # normal forces only
            for c in range(NSLOT):
                if batch.active[k, c]:
                    fn = batch.f_normal_W[k, c]
                    FT[0, i] += fn
                    FT[1, i] += np.cross(batch.p_wheel_W[k, c] - p[i], fn)
        else:
            FT[0, i] += batch.force_W[k]
            FT[1, i] += batch.moment_W[k]
        for side in range(2):
            wh = 2 * k + side
            arm = A[i] @ np.array([0.0, (1.0 if side == 0 else -1.0) * e_c, 0.0])
            pts[wh] = p[i] + arm
            Kc = np.zeros((3, 3))
            terms = []
            for c in range(NPATCH * side, NPATCH * (side + 1)):   # the wheel's patches
                fn = batch.f_normal_W[k, c]
                N = float(np.linalg.norm(fn))
                delta = batch.penetration[k, c]
                if batch.active[k, c] and delta > 1e-9 and N > 0:
                    nv = fn / N
                    kc = 1.5 * N / delta
                    Kc += kc * np.outer(nv, nv)
                    v_rel = -(v[i] + np.cross(w[i], batch.p_wheel_W[k, c] - p[i]))
                    if rs is not None:
                        st = rs(int(SLOT_SIDE[c]), float(batch.s_rail[k, c]))
                        if st is not None:
                            v_rel = v_rel + st.v_W
                    terms.append((kc, nv, float(nv @ v_rel)))
            scale = min(1.0, k_cap / max(np.trace(Kc), 1e-30))
            Kc *= scale
            dK = np.abs(Kc - K_set[wh]).max()
            if dK > 0.02 * max(np.abs(K_set[wh]).max(), 1e-30) or (dK > 0 and not Kc.any()):
                K_out[wh] = Kc
                upd[wh] = True
            v_a = v[i] + np.cross(w[i], arm)
            Fb = K_out[wh] @ v_a + sum(scale * kc * nv * dd for kc, nv, dd in terms)
            Fb = 0.5 * h * Fb
            FT[0, i] += Fb
            FT[1, i] += np.cross(arm, Fb)
    d = np.zeros(4)
    om = np.zeros(4)
    for k in range(4):
        ib = 1 + k // 2
        om[k] = (w[3 + k] - w[ib]) @ A[ib][:, 1]
        if settling:
            continue
        tot = 0.0
        for c in range(NSLOT):
            if batch.active[k, c] and batch.a[k, c] > 0 and batch.b[k, c] > 0:
                a, b = batch.a[k, c], batch.b[k, c]
                r = batch.rolling_radius[k, c] if batch.rolling_radius[k, c] > 0 else lin.r0
                tot += lin._G * a * b * np.interp(math.log(a / b), lin._lg, lin._c11_tab) * r * r
        speed = max(abs(v[3 + k] @ A[ib][:, 0]), lin._v_min)
        d[k] = min(tot / speed, 1.5 * sim.vehicle.wheelset.Iyy / lin.dt)
    bs = sim.vehicle.bump_stop
    hs = sim.vehicle.layout.secondary_height
    for ib in (1, 2):
        Pc = p[0] + A[0] @ np.array([sim.x_nom[ib], 0.0, hs - sim.h_nom[0]])
        Pb = p[ib] + A[ib] @ np.array([0.0, 0.0, hs - sim.h_nom[ib]])
        gap = A[0][:, 1] @ (Pb - Pc)
        if bs.stiffness > 0 and abs(gap) > bs.clearance:
            f = -bs.stiffness * (abs(gap) - bs.clearance) * np.sign(gap) * A[0][:, 1]
            FT[0, ib] += f
            FT[1, ib] += np.cross(Pb - p[ib], f)
            FT[0, 0] -= f
            FT[1, 0] -= np.cross(Pc - p[0], f)
    if settling:
        for i in range(7):
            FT[0, i] -= sim._c_lin[i] * v[i]
            FT[1, i] -= A[i] @ np.diag(sim._c_rot[i]) @ A[i].T @ w[i]
    return FT, K_out, upd, pts, d, om


def _close(a, b, rtol):
    """Equal to rtol relative to the array's magnitude (entries near zero compared on that scale)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = max(np.abs(b).max(), 1e-300)
    np.testing.assert_allclose(a, b, rtol=0, atol=rtol * scale)


CASES = [dict(), dict(settling=True), dict(bump=True), dict(rail_v=True), dict(bump=True, settling=True, rail_v=True)]


@pytest.mark.parametrize("case", CASES, ids=lambda c: "-".join(c) or "running")
def test_kernel_equals_numpy_composition_and_oracle(sim, case):
    rng = np.random.default_rng(len(str(case)))
    for trial in range(4):
        p, A, v, w, batch, rs, settling, K_set = random_case(sim, rng, **case)
        if trial >= 2:  # springs loaded last step: within 2 % (not resent) or not
            K_set = oracle(sim, p, A, v, w, batch, rs, settling, K_set)[1] * (1.01 if trial == 2 else 1.5)
        sim.lin._K_set = K_set.copy()
        fast = sim._force_terms(p, A, v, w, batch, rs, settling, True)
        ref = sim._force_terms(p, A, v, w, batch, rs, settling, False)
        orc = oracle(sim, p, A, v, w, batch, rs, settling, K_set)
        np.testing.assert_array_equal(sim.lin._K_set, K_set)  # no side effects
        FT, upd, K, pts, d, om = fast
        FTr, updr, Kr, ptsr, dr, omr = ref
        FTo, Ko, updo, ptso, do, omo = orc
        np.testing.assert_array_equal(upd, updr)
        np.testing.assert_array_equal(upd, updo)
        if case.get("bump"):
            assert np.abs(FTo[0, 1:3]).max() > 1e3  # the stops are closed
        for x, y, z in ((FT, FTr, FTo), (K, Kr, Ko), (pts, ptsr, ptso), (d, dr, do), (om, omr, omo)):
            for i in range(x.shape[0]):  # per body / wheel / wheelset: each on its own scale
                if np.abs(y[i]).max() > 0:
                    _close(x[i], y[i], 1e-12)
                    _close(x[i], z[i], 1e-10)
                else:
                    assert np.abs(x[i]).max() == 0 and np.abs(z[i]).max() <= 1e-12 * np.abs(z).max()


def test_kernel_interpreted_equals_numpy(tmp_path):
    """RAILCOSIM_NUMBA=0: no compiled kernel; the simulation uses the numpy composition, and the kernel's Python
    source gives the same numbers (the arithmetic of the compiled code without the compiler)."""
    code = f"""
import sys; sys.path.insert(0, {str(ROOT)!r}); sys.path.insert(0, {str(Path(__file__).parent)!r})
import numpy as np
from vehicle_mbs import _prestep_nb
assert not _prestep_nb.AVAILABLE
import test_vehicle_fastpath as T
from contact.slots import NPATCH, NSLOT, SLOT_SIDE
from track_fe.geometry.track_geometry import DATA_DIR, TrackGeometry, load_geometry_toml
from vehicle_mbs.simulation import VehicleSimulation
geo = TrackGeometry.from_config(load_geometry_toml(DATA_DIR / "geometry_suburban.toml"))
sim = VehicleSimulation(T._config(), geo)
assert sim.fast_forces is False
rng = np.random.default_rng(3)
for case in T.CASES:
    args = T.random_case(sim, rng, **case)
    a = sim._force_terms(*args[:7], True)
    b = sim._force_terms(*args[:7], False)
    for x, y in zip(a, b):
        x, y = np.asarray(x, float), np.asarray(y, float)
        assert np.abs(x - y).max() <= 1e-12 * max(np.abs(y).max(), 1e-300), (case, x, y)
print("OK")
"""
    env = dict(os.environ, RAILCOSIM_NUMBA="0")
    r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert "OK" in r.stdout


def test_states_from_coordinates_equal_node_outputs_bitwise(sim):
    """Every step of a run in the curve: read_states (coordinate vectors) == read_states_nodes (per node)."""
    mbs = sim.m.mbs
    seen = []
    orig = sim._prestep

    def hook(mbs_, t):
        fast, ref = sim.read_states(), sim.read_states_nodes()
        seen.append(all(np.array_equal(x, y) for x, y in zip(fast, ref)))
        return orig(mbs_, t)

    mbs.SetPreStepUserFunction(hook)
    try:
        sim.advance(sim.t + 0.02)
    finally:
        mbs.SetPreStepUserFunction(sim._prestep)
    assert len(seen) == 200 and all(seen)


def _run(geo, t_end, *, fast, no_cache=False, s_start=310.0, plain=False):
    s = VehicleSimulation(_config(s_start), geo)
    s.fast_forces = fast
    if plain:  # states from the per-node outputs, the contact through per-wheelset kinematics objects
        s.read_states = s.read_states_nodes
        s._wr_arrays = False
    if no_cache:  # resend every load and damping every step (what the code did before the caches)
        set_loads, apply_sd = s._set_loads, s.lin.apply_spin_dampers

        def loads(FT):
            s._loads_set[:] = np.nan
            set_loads(FT)

        def dampers(d, om):
            s.lin._d_set[:] = [math.nan] * 4
            apply_sd(d, om)

        s._set_loads, s.lin.apply_spin_dampers = loads, dampers
    s.settle()
    s.advance(t_end)
    return s.results()


def test_caches_leave_the_run_bitwise_unchanged(geo):
    a = _run(geo, 0.03, fast=True)
    b = _run(geo, 0.03, fast=True, no_cache=True)
    for k in ("bodies", "wheels", "points"):
        for name in a[k].dtype.names:
            np.testing.assert_array_equal(a[k][name], b[k][name], err_msg=f"{k}.{name}")


def test_fast_and_numpy_paths_give_the_same_run(geo):
    """Settling and the first 0.05 s in the R = 300 m curve: the round-off differences of the kernel stay
    round-off over this stretch (measured: wheel loads within 2e-11 of their peak, positions within 1 ulp)."""
    a = _run(geo, 0.05, fast=True)
    b = _run(geo, 0.05, fast=False)
    Q0 = np.abs(b["wheels"]["Q"]).max()
    np.testing.assert_allclose(a["wheels"]["Q"], b["wheels"]["Q"], rtol=0, atol=1e-9 * Q0)
    np.testing.assert_allclose(a["wheels"]["Y"], b["wheels"]["Y"], rtol=0, atol=1e-9 * Q0)
    np.testing.assert_allclose(a["bodies"]["p_W"], b["bodies"]["p_W"], rtol=0, atol=1e-12 * 400)


def test_numpy_path_is_the_plain_evaluation_bitwise(geo):
    """fast_forces = False with the coordinate-vector states, the array entry of the contact and the caches gives
    bit for bit the run of the plain evaluation (per-node states, Kinematics objects, every value resent)."""
    a = _run(geo, 0.03, fast=False)
    b = _run(geo, 0.03, fast=False, no_cache=True, plain=True)
    for k in ("bodies", "wheels", "points"):
        for name in a[k].dtype.names:
            np.testing.assert_array_equal(a[k][name], b[k][name], err_msg=f"{k}.{name}")


def test_springs_lose_their_stiffness_along_the_track_in_both_paths(sim):
    """With the track tangents (the running pre-step), kernel and numpy composition agree and the new stiffnesses
    have no column along the wheelsets' track tangents (vehicle_mbs.linearization.spring_normals); while settling
    the tangents are ignored (the normal forces also make the resultants there)."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(11)
    p, A, v, w, batch, rs, settling, K_set = random_case(sim, rng)
    xi = Rotation.random(4, random_state=4).as_matrix()[:, :, 0]
    sim.lin._K_set = K_set.copy()
    fast = sim._force_terms(p, A, v, w, batch, rs, False, True, xi_W=xi)
    ref = sim._force_terms(p, A, v, w, batch, rs, False, False, xi_W=xi)
    for x, y in zip(fast, ref):
        _close(np.asarray(x, float), np.asarray(y, float), 1e-12)
    K, upd = fast[2], fast[1]
    assert upd.any()
    for wh in np.flatnonzero(upd):
        assert np.abs(K[wh] @ xi[wh // 2]).max() <= 1e-12 * np.abs(K[wh]).max()
    plain = sim._force_terms(p, A, v, w, batch, rs, False, True)
    assert max(np.abs(plain[2][wh] @ xi[wh // 2]).max() for wh in np.flatnonzero(upd)) > 1e-3 * np.abs(K).max()
    # with mid-step springs (no bias correction) the frozen loads are the contact resultants either way
    a = sim._force_terms(p, A, v, w, batch, rs, False, True, h_bias=0.0, xi_W=xi)[0]
    np.testing.assert_array_equal(a, sim._force_terms(p, A, v, w, batch, rs, False, True, h_bias=0.0)[0])
    set_fast = sim._force_terms(p, A, v, w, batch, rs, True, True, xi_W=xi)
    set_plain = sim._force_terms(p, A, v, w, batch, rs, True, True)
    for x, y in zip(set_fast, set_plain):
        np.testing.assert_array_equal(np.asarray(x), np.asarray(y))

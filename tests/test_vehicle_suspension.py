"""Car-body free decay against the linear modes of the suspension (issue 20, "Suspension").

The car stands on the straight, rigid track in the settling phase (normal contact only; the wheelsets held in x,
y and yaw by the settling holds, i.e. fixed for the suspension) with the settling dashpots off
(``settle_damping_ratio = 0``), and the car body is given an initial velocity (bounce 0.05 m/s, roll 0.02 rad/s,
pitch 0.01 rad/s). Its free response (2.5 s, sampled at 100 Hz) is identified by the matrix pencil method
(tests/suspension_oracle.py) and the poles are compared with the eigenvalues of a small-motion model of car body
and bogies built independently from the parameter file (numpy/scipy, central differences of the documented
spring-damper layout, gravity and the turned preloads included; no exudyn).

Measured (2026-12-21, manchester_passenger), identified vs model, frequency (Hz) / damping ratio:
bounce 1.0802 / 0.1344 vs 1.0802 / 0.1345, pitch 1.3152 / 0.1612 vs 1.3153 / 0.1612, roll (upper sway)
1.2656 / 0.3564 vs 1.2651 / 0.3573, lower sway 0.5601 / 0.2303 vs 0.5601 / 0.2303: frequencies within 0.05 %,
damping ratios within 0.3 %; the lateral/roll histories of the car body within 0.4 % of their peaks. The
tolerances (0.3 % frequency, 1.5 % damping ratio, 2 % of the peak) are what a 10 % error of one suspension
parameter exceeds (linear model: secondary kz -> bounce +4.0 %, cz -> zeta +10 %, ky -> lower sway +2.3 %,
lateral damper -> roll zeta +11 %, anti-roll bar -> roll +1.1 %, primary kz -> bounce +0.7 %). Perturbed once
in the model (vehicle_mbs/model.py, 2026-12-21): the anti-roll bar 10 % stiffer (Kr[3, 3] = 1.1 * anti_roll)
moved the identified roll frequency to 1.2793 Hz against 1.2651 (+1.12 %, tol 0.3 %) and the car body's lateral
history by 5.0 % of its peak (tol 2 %): all three tests failed; the secondary lateral stiffness 10 % stiffer
(Ks[1, 1] = 1.1 * ky): roll 1.2976 Hz (+2.6 %), lateral history 5.6 %: all three failed.

A model with the secondary forces applied at the markers (instead of the intrinsic formulation's mid-point) is
~10 % off in the roll/sway histories: the preloads' moment arms are part of the roll stiffness, and the oracle
models them as vehicle_mbs.model builds them (exudyn's intrinsic RigidBodySpringDamper).
"""

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.spatial.transform import Rotation
from suspension_oracle import linear_model, matrix_pencil, modes

from railcore.strict import from_mapping
from track_fe.geometry.segments import GeometryConfig
from track_fe.geometry.track_geometry import TrackGeometry
from vehicle_mbs.config import load_vehicle_config
from vehicle_mbs.simulation import VehicleSimulation

DT_SAMPLE = 0.01  # s
T_DECAY = 2.5  # s
#: initial velocity of the car body (ODE2 index within its node: 2 = z (m/s), 3, 4 = body-frame roll, pitch rates)
KICK = {2: 0.05, 3: 0.02, 4: 0.01}
#: which car-body coordinate (x y z rx ry rz) dominates each mode, with lever arms (m) to compare rotations
TARGETS = {"bounce": 2, "pitch": 4, "roll": 3, "lower sway": 1}
LEVER = np.array([1.0, 1.0, 1.0, 1.0, 9.5, 9.5])


@pytest.fixture(scope="module")
def decay():
    import exudyn as exu

    geo = TrackGeometry.from_config(from_mapping(GeometryConfig, {
        "gauge": 1.435, "inclination": "1/40", "centroid_depth": 0.09105,
        "segments": [{"kind": "straight", "start": 0.0, "length": 100.0}]}))
    cfg = load_vehicle_config("manchester_passenger", {"run": {"s_start": 40.0},
                                                       "solver": {"dt": 5e-4, "settle_damping_ratio": 0.0}})
    sim = VehicleSimulation(cfg, geo)
    sd = sim.m.mbs.systemData
    qt = np.array(sd.GetODE2Coordinates_t(configuration=exu.ConfigurationType.Current))
    for j, val in KICK.items():
        qt[sim.m.ode2_index[0, j]] += val
    for c in (exu.ConfigurationType.Current, exu.ConfigurationType.Initial):
        sd.SetODE2Coordinates_t(coordinates=qt.tolist(), configuration=c)
    P, R = [], []
    for _ in range(round(T_DECAY / DT_SAMPLE)):
        p, A, _, _ = sim.read_states()
        P.append(p[:3].copy())
        R.append(A[:3].copy())
        sim.settle(max_time=DT_SAMPLE, tol=0.0, start_running=False)  # stays in the settling phase
    P, R = np.array(P), np.array(R)
    rv = Rotation.from_matrix(R.reshape(-1, 3, 3)).as_rotvec().reshape(len(R), 3, 3)
    q = np.concatenate([P - P[0], rv], axis=2)  # (n, 3 bodies, 6): x y z m, rotation vector rad
    return cfg.vehicle, q


def _model_targets(M, C, K):
    """{mode name: eigenvalue (1/s)} of the linear model, picked by the car-body coordinate that dominates."""
    lam, shape, f, _ = modes(M, C, K)
    cand = [k for k in range(len(lam)) if lam[k].imag > 0 and f[k] < 3.0]
    out = {}
    for name, j in TARGETS.items():
        share = [abs(shape[j, k]) * LEVER[j] / (np.abs(shape[:6, k]) * LEVER).sum() for k in cand]
        out[name] = lam[cand[int(np.argmax(share))]]
    return out


def _identified(q):
    """Poles of the free decay: vertical channels (z, pitch, x: the pitch mode moves x through the secondary kx
    at 1 m below the CG) and lateral ones (y, roll), each normalized; order 13 (the response's modes up to the
    bogies' and a constant for the Hertz sink of the wheels)."""
    cb = q[:, 0]
    poles = []
    for chans in ((cb[:, 2], cb[:, 4], cb[:, 0]), (cb[:, 1], cb[:, 3])):
        Y = np.array([(c - c.mean()) / c.std() for c in chans])
        p = matrix_pencil(Y, DT_SAMPLE, 13)
        poles.extend(p[p.imag > 0])
    return np.array(poles)


def _f_zeta(lam):
    return abs(lam) / (2 * np.pi), -lam.real / abs(lam)


def test_free_decay_matches_linear_suspension_modes(decay):
    v, q = decay
    M, C, K, f0 = linear_model(v)
    assert np.abs(f0).max() < 1e-6  # the preloads balance gravity in the nominal layout
    ident = _identified(q)
    for name, lam in _model_targets(M, C, K).items():
        f, z = _f_zeta(lam)
        got = ident[np.argmin(np.abs(ident - lam))]
        fi, zi = _f_zeta(got)
        assert fi == pytest.approx(f, rel=3e-3), (name, fi, f)
        assert zi == pytest.approx(z, rel=1.5e-2), (name, zi, z)


def test_free_decay_history_matches_linear_model(decay):
    """Lateral/roll response of the car body against the linear model's free response from the same initial
    velocity (the vertical one carries the Hertz sink of the wheels, 0.25 mm, on top; its poles are tested
    above). Catches a wrong mass, roll inertia or secondary lateral stiffness in amplitude as well as in phase."""
    v, q = decay
    M, C, K, _ = linear_model(v)
    n = M.shape[0]
    Asys = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(M, K), -np.linalg.solve(M, C)]])
    x = np.zeros(2 * n)
    for j, val in KICK.items():
        x[n + j] = val
    E = expm(Asys * DT_SAMPLE)
    X = np.empty((len(q), n))
    for k in range(len(q)):
        X[k] = x[:n]
        x = E @ x
    for j in (1, 3):  # car body y, roll
        err = np.abs(q[:, 0, j] - X[:, j]).max() / np.abs(X[:, j]).max()
        assert err < 0.02, (j, err)


def test_anti_roll_bar_is_in_the_roll_stiffness(decay):
    """The anti-roll bar (0.94 MN m/rad per bogie, half the secondary roll stiffness) is seen by the free decay:
    a model with it 10 % softer or without it misses the identified roll and sway modes by more than the
    tolerance of the test above (linear model: -1.1 % / -12 % roll frequency), the model as built does not."""
    v, q = decay
    ident = _identified(q)
    for factor, fails in ((1.0, False), (0.9, True), (0.0, True)):
        M, C, K, _ = linear_model(v, anti_roll=factor * v.secondary.anti_roll)
        lam = _model_targets(M, C, K)["roll"]
        f, _ = _f_zeta(lam)
        fi, _ = _f_zeta(ident[np.argmin(np.abs(ident - lam))])
        assert (abs(fi / f - 1) > 3e-3) == fails, (factor, fi, f)

"""The contact damper handed to a flexible track (contact.rail_damping) against finite differences of the whole
wheelset pipeline (search, creepages, Hertz with hysteresis, Polach) w.r.t. the rail velocity: the tangential part
is the tangent of the force law; it is dissipative and nearly vanishes in saturation."""

from types import SimpleNamespace

import numpy as np
import pytest
import test_contact_wheelset

from contact.normal import hysteresis_factor
from contact.rail_damping import rail_damping_W
from contact.wheelset import WheelsetKinematics, evaluate_wheelset

V = 20.0
setup = test_contact_wheelset.setup  # the shared fixture: S1002 on UIC60, 1435 mm straight track




def _kin(setup, yaw=0.0, v_lat=0.0, slip=1.0):
    model, geo, zc = setup
    c, s = np.cos(yaw), np.sin(yaw)
    A = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])
    return WheelsetKinematics(np.array([10.0, 0.0, zc + model.r0 - 1.5e-4]), A, np.array([V, v_lat, 0.0]),
                              A @ np.array([0.0, slip * V / model.r0, 0.0]), 10.0)


def _rail_forces(setup, kin, v_rail):
    model, geo, _ = setup
    st = SimpleNamespace(u_W=np.zeros(3), theta_W=np.zeros(3), v_W=np.asarray(v_rail, float), omega_W=np.zeros(3))
    wc, _ = evaluate_wheelset(model, geo, kin, rail_state=lambda side, s: st)
    return wc, [-(p.f_normal_W + p.f_tangent_W) if p.active else np.zeros(3) for p in wc.points]


def _damper(setup, wc):
    cfg = setup[0].config
    act = [p for p in wc.points if p.active]
    return act, rail_damping_W(np.array([p.normal_force for p in act]), np.array([p.a for p in act]),
                               np.array([p.b for p in act]), np.array([p.nu_x for p in act]),
                               np.array([p.nu_y for p in act]), np.array([p.phi for p in act]),
                               np.array([p.A_contact_W for p in act]), V, cfg.polach, cfg.normal, v_min=cfg.v_min)


@pytest.mark.parametrize("yaw, v_lat", [(0.0, 0.0), (2e-3, 0.0), (0.0, 0.01)])
def test_tangential_damper_is_the_pipeline_tangent(setup, yaw, v_lat):
    """-d f_rail / d v_rail by central differences of the pipeline (tangential directions t1, t2 of each point)."""
    kin = _kin(setup, yaw, v_lat)
    wc, _ = _rail_forces(setup, kin, np.zeros(3))
    act, C = _damper(setup, wc)
    assert len(act) == 2
    h = 1e-5  # m/s
    for k, p in enumerate(act):
        i = [q is p for q in wc.points].index(True)
        T = p.A_contact_W[:, :2]
        Jp = np.zeros((2, 2))
        for j in (0, 1):
            t = T[:, j]
            dfdv = (_rail_forces(setup, kin, h * t)[1][i] - _rail_forces(setup, kin, -h * t)[1][i]) / (2 * h)
            Jp[:, j] = T.T @ (-dfdv)
        # the damper is the pipeline's tangent (its symmetric part is positive definite here, nothing clipped)
        assert np.allclose(T.T @ C[k] @ T, Jp, rtol=0, atol=2e-3 * np.abs(Jp).max())


def test_normal_damper_is_the_hysteresis_coefficient(setup):
    kin = _kin(setup)
    wc, _ = _rail_forces(setup, kin, np.zeros(3))
    act, C = _damper(setup, wc)
    cfg = setup[0].config.normal
    for k, p in enumerate(act):
        n = p.A_contact_W[:, 2]
        assert n @ C[k] @ n == pytest.approx(hysteresis_factor(cfg.restitution, cfg.law) * p.normal_force
                                             / cfg.v_ref, rel=1e-9)
        i = [q is p for q in wc.points].index(True)
        h = 1e-5
        dN = (_rail_forces(setup, kin, h * n)[0].points[i].normal_force
              - _rail_forces(setup, kin, -h * n)[0].points[i].normal_force) / (2 * h)
        # the pipeline's own dN/d delta_dot at v0 >= v_ref: at most R2, and close to it in rolling contact
        assert 0.5 * n @ C[k] @ n <= dN <= 1.001 * n @ C[k] @ n


def test_symmetric_non_negative_and_small_in_saturation(setup):
    _, C0 = _damper(setup, _rail_forces(setup, _kin(setup), np.zeros(3))[0])
    # a wheelset braking hard slides: the creep force is saturated and its tangent falls far below Kalker's
    _, C1 = _damper(setup, _rail_forces(setup, _kin(setup, slip=0.9), np.zeros(3))[0])
    for C in (C0, C1):
        # dissipative: v^T C v >= 0 for every rail velocity (the symmetric part is positive semi-definite)
        assert np.all(np.linalg.eigvalsh(0.5 * (C + C.transpose(0, 2, 1))) >= -1e-9 * np.abs(C).max())
    t1 = np.array([1.0, 0, 0])
    assert np.all(np.einsum("i,kij,j->k", t1, C1, t1) < 0.05 * np.einsum("i,kij,j->k", t1, C0, t1))
    # no contact: no damper
    assert np.all(rail_damping_W(np.zeros(2), 1e-3, 1e-3, 0, 0, 0, np.tile(np.eye(3), (2, 1, 1)), V,
                                 setup[0].config.polach, setup[0].config.normal) == 0.0)


def test_psd_clip_matches_the_eigendecomposition():
    from contact.rail_damping import _clip_psd2

    rng = np.random.default_rng(0)
    S = rng.normal(size=(200, 2, 2))
    S = S + S.transpose(0, 2, 1)
    S[:5, 0, 1] = S[:5, 1, 0] = 0.0  # diagonal ones
    w, U = np.linalg.eigh(S)
    ref = (U * np.maximum(w, 0.0)[:, None, :]) @ U.transpose(0, 2, 1)
    assert np.allclose(_clip_psd2(S), ref, rtol=0, atol=1e-12)

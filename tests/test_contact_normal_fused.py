"""contact.forces.contact_forces: the fused numba kernel equals the composition of the numpy reference laws,
inactive points are exactly zero, and the numpy fallback is used when numba is unavailable."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from contact import _polach_numba
from contact.creepage import creepages
from contact.forces import ContactForces, contact_forces
from contact.hertz import hertz_from_penetration
from contact.normal import NormalContactParams, normal_force
from contact.polach import PolachParams, polach_forces


def _inputs(n, seed):
    rng = np.random.default_rng(seed)
    return dict(
        delta=rng.uniform(-3e-5, 1.5e-4, n),
        A=rng.uniform(0.3, 3.0, n),
        B=rng.choice([-1.0, 1.0], n) * rng.uniform(0.05, 80.0, n),
        v_rel_C=rng.normal(0.0, 0.05, (n, 3)),
        omega_rel_n=rng.normal(0.0, 1.0, n),
        V=rng.uniform(-40.0, 40.0, n),
        v_impact=rng.uniform(0.0, 0.5, n),
    )


@pytest.mark.skipif(not _polach_numba.AVAILABLE, reason="numba not installed")
@settings(max_examples=60, deadline=None)
@given(st.integers(1, 24), st.integers(0, 2**31 - 1),
       st.sampled_from(["lankarani_nikravesh", "paper", "hunt_crossley"]))
def test_fused_numba_equals_numpy(n, seed, law):
    kw = _inputs(n, seed)
    pn = NormalContactParams(restitution=0.7, law=law, v_ref=0.05)
    pp = PolachParams(mu0=0.45, A=0.4, B=0.6, k_A=0.9, k_S=0.5)
    r1 = contact_forces(**kw, normal=pn, polach=pp, backend="numpy")
    r2 = contact_forces(**kw, normal=pn, polach=pp, backend="numba")
    for f in dataclasses.fields(ContactForces):
        x, y = getattr(r1, f.name), getattr(r2, f.name)
        assert x.shape == (n,) and np.all(np.isfinite(y))
        np.testing.assert_allclose(y, x, rtol=1e-10, atol=1e-12, err_msg=f.name)


@pytest.mark.parametrize("backend", ["numpy", "numba"] if _polach_numba.AVAILABLE else ["numpy"])
def test_matches_the_individual_laws_and_zero_when_inactive(backend):
    kw = _inputs(12, 7)
    pn, pp = NormalContactParams(), PolachParams()
    r = contact_forces(**kw, normal=pn, polach=pp, backend=backend)
    hc = hertz_from_penetration(kw["delta"], kw["A"], kw["B"], pn.E_wheel, pn.nu_wheel, pn.E_rail, pn.nu_rail)
    fn = normal_force(kw["delta"], -kw["v_rel_C"][:, 2], hc.K, pn, v_impact=kw["v_impact"])
    nx, ny, ph = creepages(kw["v_rel_C"], kw["omega_rel_n"], kw["V"])
    fx, fy = polach_forces(fn, hc.a, hc.b, nx, ny, ph, kw["V"], pp, backend="numpy")
    act = kw["delta"] > 0
    np.testing.assert_allclose(r.f_n, fn, rtol=1e-12)
    np.testing.assert_allclose(r.F_x, fx, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(r.F_y, fy, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(r.nu_x[act], nx[act], rtol=1e-14)
    for arr in (r.f_n, r.F_x, r.F_y, r.a, r.b, r.p0, r.K, r.nu_x, r.nu_y, r.phi):
        assert np.all(arr[~act] == 0.0)


def test_numpy_fallback_when_numba_unavailable(monkeypatch):
    kw = _inputs(5, 3)
    pn, pp = NormalContactParams(), PolachParams()
    ref = contact_forces(**kw, normal=pn, polach=pp, backend="numpy")
    monkeypatch.setattr(_polach_numba, "AVAILABLE", False)
    got = contact_forces(**kw, normal=pn, polach=pp)
    np.testing.assert_array_equal(got.F_y, ref.F_y)
    with pytest.raises(RuntimeError, match="numba"):
        contact_forces(**kw, normal=pn, polach=pp, backend="numba")


def test_scalar_speed_and_default_impact_velocity():
    kw = _inputs(4, 11)
    kw.pop("v_impact")
    kw["V"] = 25.0
    r = contact_forces(**kw, normal=NormalContactParams(), polach=PolachParams())
    assert r.f_n.shape == (4,) and np.all(np.isfinite(r.F_x))
    with pytest.raises(ValueError, match="v_min"):
        contact_forces(**kw, normal=NormalContactParams(), polach=PolachParams(), v_min=0.0)

"""The flexible-track rail-state path asked per rail instead of per point (vehicle_mbs.track.RailStateQuery.many,
cosim FieldProvider.rail_states, contact.surfaces.section_motion): the same numbers as the per-point path.

Oracle: the per-point path (``rail_state(side, s)`` one point at a time, the numpy composition), bit for bit.
"""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from contact.surfaces import RailExpansion, _section_motion_nb, apply_rail_state, section_motion
from cosim.adapters import FieldProvider
from cosim.fields import RailStateField
from cosim.signals import RailStates
from vehicle_mbs.linearization import rail_velocities
from vehicle_mbs.track import FlexibleTrack, PrescribedRailMotion, RailStateQuery


class _PerPoint:
    """The same query without ``many``: forces the per-point loops."""

    def __init__(self, q):
        self.q = q

    def __call__(self, side, s):
        return self.q(side, s)


def _expansion(rng, n):
    return RailExpansion(np.sort(rng.uniform(0, 10, n)), rng.normal(size=(3, n, 3)), rng.normal(size=(3, n, 3, 3)),
                         rng.normal(size=(n, 3)), np.sort(rng.uniform(1, 9, n)), np.zeros((n, 3)), np.zeros((n, 3)))


def _field(rng):
    s = np.concatenate([[0.0], np.sort(rng.uniform(0, 10, 6)), [10.0]])
    side = np.repeat([0, 1], s.size)
    mk = lambda t: RailStates(t, side, np.concatenate([s, s]),  # noqa: E731
                              *(rng.normal(scale=1e-4, size=(2 * s.size, 3)) for _ in range(4)))
    return RailStateField(mk(0.0), mk(1e-4))


@settings(max_examples=40, deadline=None)
@given(st.integers(0, 2**31 - 1), st.integers(1, 6))
def test_section_motion_compiled_is_bitwise_numpy(seed, n):
    rng = np.random.default_rng(seed)
    e = _expansion(rng, n)
    u, th = rng.normal(scale=1e-3, size=(n, 3)), rng.normal(scale=1e-3, size=(n, 3))
    ref = section_motion(e.R, e.A, e.centroid, u, th, fast=False)
    outs = [np.empty_like(e.R), np.empty_like(e.A), np.empty_like(e.centroid)]
    kernels = [_section_motion_nb] + ([_section_motion_nb.py_func] if hasattr(_section_motion_nb, "py_func") else [])
    for kern in kernels:
        kern(e.R, e.A, e.centroid, u, th, *outs)
        for a, b in zip(outs, ref):
            assert a.tobytes() == b.tobytes()
    # and the numpy composition is the rigid motion of equation 11 to first order: (I + [th]x) A
    skew = np.zeros((n, 3, 3))
    skew[:, 0, 1], skew[:, 0, 2], skew[:, 1, 2] = -th[:, 2], th[:, 1], -th[:, 0]
    skew[:, 1, 0], skew[:, 2, 0], skew[:, 2, 1] = th[:, 2], -th[:, 1], th[:, 0]
    np.testing.assert_allclose(ref[1], (np.eye(3) + skew)[None] @ e.A, rtol=0, atol=1e-14)
    np.testing.assert_allclose(ref[0][0], e.R[0] + u + np.cross(th, e.R[0] - e.centroid), rtol=0, atol=1e-14)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 2**31 - 1), st.floats(0.0, 2e-4))
def test_field_query_per_rail_is_bitwise_the_per_point_path(seed, t):
    rng = np.random.default_rng(seed)
    prov = FieldProvider()
    prov.field = _field(rng)
    q = FlexibleTrack(None, prov).rail_state_at(t)
    assert isinstance(q, RailStateQuery)
    for side in (0, 1):
        e = _expansion(rng, 4)
        a, b = apply_rail_state(e, side, q), apply_rail_state(e, side, _PerPoint(q))
        for f in ("R", "A", "centroid", "v_u", "w_theta"):
            assert getattr(a, f).tobytes() == getattr(b, f).tobytes(), f
    # the linearization's rail velocities at the loaded points (4 wheelsets x NSLOT patch slots)
    from contact.slots import NSLOT

    batch = type("B", (), {})()
    batch.active = rng.random((4, NSLOT)) < 0.7
    batch.penetration = rng.uniform(0, 1e-4, (4, NSLOT))
    batch.f_normal_W = rng.normal(size=(4, NSLOT, 3)) * 1e4
    batch.s_rail = rng.uniform(0.5, 9.5, (4, NSLOT))
    assert rail_velocities(batch, q).tobytes() == rail_velocities(batch, _PerPoint(q)).tobytes()


def test_query_without_a_vectorized_provider_asks_point_by_point():
    calls = []

    def func(side, s, t):
        calls.append((side, s))
        return (np.array([0.0, 1e-4 * s, -2e-4]), np.array([0.0, 0.0, 3e-3 * s])) if s > 2.0 else None

    q = FlexibleTrack(None, PrescribedRailMotion(func)).rail_state_at(0.1)
    u, th, v, w = q.many(1, np.array([1.0, 3.0, 5.0]))
    assert calls == [(1, 1.0), (1, 3.0), (1, 5.0)]
    np.testing.assert_allclose(u, [[0, 0, 0], [0, 3e-4, -2e-4], [0, 5e-4, -2e-4]], rtol=1e-15, atol=0)
    np.testing.assert_array_equal(v[0], 0.0)
    np.testing.assert_array_equal(v[2], [0.0, 0.0, 1.5e-2])
    assert np.all(th == 0) and np.all(w == 0)

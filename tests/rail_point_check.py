"""The single-point rail path of TrackGeometry (``rail_point``, plain floats) against its vectorized path
(``rail_vectorized``): the same formulas, so the same values to round-off, point by point."""

from __future__ import annotations

import numpy as np
import pytest


def assert_point_path_is_vectorized(g, side: int, s: np.ndarray, dr_ds_atol: float = 1e-13) -> None:
    """``g.rail_point(side, s_i)`` equals row i of ``g.rail_vectorized(side, s)`` for every ``s_i`` (m): positions to
    1e-12 m, frames to 1e-14, the tangent ``dr_ds_W`` to ``dr_ds_atol``, ``s_rail`` to 1e-12 m."""
    v = g.rail_vectorized(side, s)
    for i, si in enumerate(s):
        p = g.rail_point(side, si)
        np.testing.assert_allclose(p.r_head_W, v.r_head_W[i], atol=1e-12)
        np.testing.assert_allclose(p.r_centroid_W, v.r_centroid_W[i], atol=1e-12)
        np.testing.assert_allclose(p.A_rail_W, v.A_rail_W[i], atol=1e-14)
        np.testing.assert_allclose(p.dr_ds_W, v.dr_ds_W[i], atol=dr_ds_atol)
        assert p.s_rail == pytest.approx(v.s_rail[i], abs=1e-12)

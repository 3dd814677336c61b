"""Half-space reference of the conformal contact model's lateral strip data, for tests only (the solver itself:
``tests/halfspace_reference.py``).

:func:`gap_from_strips` builds ``h = g(s) - min g + A(s) x^2`` from the lateral strip data the conformal contact
model uses (``g`` the undeformed normal gap of each strip at ``x = 0``, negative = interpenetration; ``A`` the
longitudinal relative curvature of each strip); :func:`solve_given_rigid_penetration` solves it with the approach
equal to the rigid interpenetration ``-min g``, :func:`solve_strips_given_load` under a given total load.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from halfspace_reference import HalfSpaceResult, centred_axis, solve_normal_contact, uniform_axis

__all__ = ["GapGrid", "gap_from_strips", "solve_given_rigid_penetration", "solve_strips_given_load"]


@dataclass(frozen=True)
class GapGrid:
    """Gap grid built from lateral strip data by :func:`gap_from_strips`.

    h : (nx, ny) undeformed gap h = g - min(g) + A x^2 (m), >= 0
    x : (nx,) longitudinal cell centres (m), symmetric about 0; y : (ny,) lateral cell centres = s (m)
    delta_rigid : rigid interpenetration -min(g) (m) (<= 0: the undeformed surfaces do not overlap)
    """

    h: np.ndarray
    x: np.ndarray
    y: np.ndarray
    delta_rigid: float


def _check_strips(s, g, A):
    s, _ = uniform_axis(s, "s")
    g = np.asarray(g, dtype=float)
    A = np.asarray(A, dtype=float)
    if g.shape != s.shape or A.shape != s.shape:
        raise ValueError(f"s, g and A must have the same shape (n,), got {s.shape}, {g.shape}, {A.shape}")
    if not (np.all(np.isfinite(g)) and np.all(np.isfinite(A))):
        raise ValueError("g (m) and A (1/m) must be finite")
    if np.any(A <= 0.0):
        raise ValueError("A (longitudinal relative curvature, 1/m) must be > 0 on every strip")
    return s, g, A


def _window(over: np.ndarray) -> slice:
    """The strips of the mask ``over`` (n,) bool (at least one True) plus one strip each side, at least two."""
    idx = np.flatnonzero(over)
    lo, hi = max(idx[0] - 1, 0), min(idx[-1] + 1, over.size - 1)
    if hi - lo < 1:
        hi = min(lo + 1, over.size - 1)
        lo = hi - 1
    return slice(lo, hi + 1)


def gap_from_strips(s, g, A, x_half: float, nx: int) -> GapGrid:
    """Gap ``h(x, y) = g(s) - min(g) + A(s) x^2`` (m) on a grid from lateral strip data.

    s : (n,) lateral arc-length positions of the strips (m), uniformly spaced: the cell centres along y
    g : (n,) undeformed normal gap of each strip at x = 0 (m); negative = interpenetration
    A : (n,) longitudinal relative curvature of each strip (1/m), > 0: h = g + A x^2 along the strip
    x_half : half-length of the grid along x (m): cell centres ``-x_half + (i + 1/2) 2 x_half/nx``
    nx : number of cells along x
    The approach is measured from the deepest point: h = g - min(g), ``delta_rigid = -min(g)``.
    """
    s, g, A = _check_strips(s, g, A)
    if not (np.isfinite(x_half) and x_half > 0.0):
        raise ValueError(f"x_half must be a positive length (m), got {x_half}")
    if int(nx) != nx or nx < 2:
        raise ValueError(f"nx must be an integer >= 2, got {nx}")
    x = centred_axis(float(x_half), int(nx))
    g_min = float(g.min())
    h = (g - g_min)[None, :] + A[None, :] * x[:, None] ** 2
    return GapGrid(h=h, x=x, y=s, delta_rigid=-g_min)


def solve_given_rigid_penetration(
    s,
    g,
    A,
    E_star: float,
    *,
    nx: int = 128,
    x_half: float | None = None,
    crop: bool = True,
    tol: float = 1e-10,
    max_iter: int = 2000,
) -> HalfSpaceResult:
    """Half-space contact of strip data pressed together by exactly the overlap of the undeformed surfaces.

    s, g, A : strip data as in :func:`gap_from_strips` (m, m, 1/m), shape (n,)
    E_star : contact modulus (Pa)
    nx : number of cells along x
    x_half : grid half-length along x (m); default 1.05 max over the overlapping strips of sqrt(-g/A), the rigid
        overlap half-length. The elastic contact lies inside the rigid overlap region {g + A x^2 < 0} because the
        half-space displacement u = C * p is positive everywhere (u = delta - h > 0 in contact), so this grid
        always contains it.
    crop : solve only on the strips of the overlap region plus one strip each side (same reason; saves time); the
        result's ``y`` are then those strips' s
    tol, max_iter : as :func:`solve_normal_contact`

    The approach is delta = -min(g) (the deepest rigid interpenetration). Without overlap (min g >= 0) the result
    has no contact (N = 0).
    """
    s, g, A = _check_strips(s, g, A)
    over = g < 0.0
    if crop and over.any():
        sl = _window(over)
        s, g, A = s[sl], g[sl], A[sl]
        over = g < 0.0
    if x_half is None:
        if over.any():
            x_half = 1.05 * float(np.sqrt(-g[over] / A[over]).max())
        else:
            x_half = float(np.sqrt(1e-6 / A.max()))  # no overlap: any grid, the result is empty
    grid = gap_from_strips(s, g, A, x_half, nx)
    return solve_normal_contact(grid.h, grid.x, grid.y, E_star, delta=grid.delta_rigid, tol=tol, max_iter=max_iter)


def _overlap_window(s, g, A, level):
    """Strips (slice) and grid half-length (m) containing the region {g - min g + A x^2 < level} (level in m)."""
    h0 = g - g.min()
    over = h0 < level
    return _window(over), 1.05 * float(np.sqrt((level - h0[over]) / A[over]).max())


def solve_strips_given_load(
    s,
    g,
    A,
    E_star: float,
    load: float,
    *,
    nx: int = 128,
    tol: float = 1e-10,
    max_iter: int = 2000,
    max_regrids: int = 8,
) -> HalfSpaceResult:
    """Half-space contact of strip data under the total load ``load`` (N); the approach is solved for.

    s, g, A : strip data as in :func:`gap_from_strips` (m, m, 1/m), shape (n,); only the shape of g matters (it is
        shifted to h = g - min g), the returned ``delta`` is the approach from the deepest point of the undeformed
        gap (m).
    E_star : contact modulus (Pa); load : N (N) > 0; nx : cells along x; tol, max_iter : as
        :func:`solve_normal_contact`.

    The grid must contain the contact, which lies inside {h < delta} (see :func:`solve_given_rigid_penetration`),
    but delta is the unknown. The solve is repeated on the window of {h < delta} of the last solution (at most
    ``max_regrids`` times) until the grid contains that window and is at most 1.25 times longer: a grid that cuts
    the patch forces a larger approach (the pressure is confined), so the window of a truncated solution always
    contains the true contact. Raises ValueError if the contact reaches the first or last strip of ``s`` (extend
    s), RuntimeError if the windows do not settle.
    """
    s, g, A = _check_strips(s, g, A)
    if not (np.isfinite(load) and load > 0.0):
        raise ValueError(f"load must be a positive force in N, got {load}")
    level = 1e-4  # first window: a typical wheel-rail approach (0.1 mm); corrected below
    for _ in range(max_regrids):
        sl, x_half = _overlap_window(s, g, A, level)
        grid = gap_from_strips(s[sl], g[sl] - g.min(), A[sl], x_half, nx)
        r = solve_normal_contact(grid.h, grid.x, grid.y, E_star, load=load, tol=tol, max_iter=max_iter)
        if r.contact[:, 0].any() and sl.start == 0 or r.contact[:, -1].any() and sl.stop == s.size:
            raise ValueError("the contact reaches the first or last strip of s: extend s laterally")
        sl_new, x_need = _overlap_window(s, g, A, r.delta)
        if x_need <= x_half <= 1.25 * x_need and sl_new.start >= sl.start and sl_new.stop <= sl.stop:
            return r
        level = r.delta
    raise RuntimeError(f"solve_strips_given_load: the grid window did not settle in {max_regrids} solves")

"""Exact elastic half-space normal-contact reference (Boussinesq influence coefficients), for tests only.

This module is test support, not part of the installed packages: it is the "exact reference you write yourself" of
issue 14, against which the fast (semi-Hertzian) contact model is checked. It is slow compared with the fast model
but exact to the discretization.

Problem
-------
Frictionless normal contact of two elastic bodies approximated by half-spaces with the contact modulus
``1/E* = (1 - nu1^2)/E1 + (1 - nu2^2)/E2`` (Pa). On a uniform rectangular grid of ``nx x ny`` cells (``x``
longitudinal = rolling direction, axis 0; ``y`` lateral = arc length along the profile, axis 1; cell sizes
``dx, dy`` in m) the undeformed gap ``h[i, j] >= 0`` (m) is given at the cell centres, together with either the
rigid approach ``delta`` (m) or the total load ``N`` (N). The unknown is the pressure ``p[i, j] >= 0`` (Pa),
uniform over each cell. With ``u = C * p`` the combined normal surface displacement (m) at the cell centres:

    in contact (p > 0):   u = delta - h        (the surfaces touch)
    outside    (p = 0):   u >= delta - h       (no interpenetration)
    N = dx dy sum(p)

Influence coefficients
----------------------
``C[k, l]`` is the displacement at the centre of a cell due to a unit pressure on the cell offset by ``(k dx, l dy)``:
the closed form of a uniform pressure on a rectangle (Love 1929; Johnson, *Contact Mechanics*, 1985, eq. 3.25),

    u(x, y) = 1/(pi E*) int int_rect dxi deta / sqrt((x - xi)^2 + (y - eta)^2)
            = 1/(pi E*) [F(x2 - x, y2 - y) - F(x1 - x, y2 - y) - F(x2 - x, y1 - y) + F(x1 - x, y1 - y)],
    F(s, t) = sgn(s) sgn(t) (|s| asinh(|t|/|s|) + |t| asinh(|s|/|t|))     (F = 0 on the axes),

``F`` being the antiderivative of ``1/r`` over ``[0, s] x [0, t]``: Johnson's logarithms of eq. 3.25 in a form that
stays finite at the cell edges. The discrete convolution ``u = C * p`` is evaluated exactly (no periodicity error)
by FFT on the grid zero-padded to at least ``(2 nx - 1) x (2 ny - 1)`` (the "DC-FFT" of Liu, Wang & Liu, Wear 243 (2000)
101-111) with
``scipy.fft``.

Solver
------
Polonsky & Keer, Wear 231 (1999) 206-219: a projected conjugate-gradient method on the quadratic program
``min 1/2 p.C p + p.(h - delta)``, ``p >= 0`` (the complementarity conditions above are its optimality conditions;
``C`` is symmetric positive definite). Load control is native to the method (the approach is the Lagrange
multiplier of the load constraint, the mean of ``u + h`` over the contact); for approach control the same iteration
is run with ``delta`` fixed and no load rescaling. Each iteration costs two real FFT pairs on the padded grid.

Tolerances: the iteration stops when the relative L1 change of the pressure ``sum|p - p_old| / sum p`` falls below
``tol`` (default 1e-10) and the complementarity residual ``max(|s| on contact, max(-s, 0) off contact) / delta`` with
``s = u + h - delta`` is below ``100 tol`` (so both the pressure and the gap are converged, far below the
discretization error of the grid, which is 1e-3..1e-2 on the grids used in the tests); ``max_iter`` (default 2000)
bounds it, and a ``RuntimeError`` names the residual if it is not reached. The residual actually reached is
returned (``residual``).

Accuracy (measured against Hertz, tests/test_halfspace_reference.py, grid of n x n cells over 4/3 of the semi-axes,
curvature ratios 1:10..10:1 alike): the load at a given approach is high by 4.8e-4 / 1.2e-4 / 2.6e-5 / 1.2e-5 at
n = 32 / 64 / 128 / 200 and the maximum pressure low by 1.3e-3 / 3.3e-4 / 8.1e-5 / 3.4e-5 (second order in the cell
size); the contact area (cell count) is within 1-3 % at n = 64 (first order, it depends on where the edge cuts the
cells), the extents and the per-strip half-lengths within a cell size. Solve time ~0.2 s at 64 x 64, 1.6 s at
128 x 128, 3.5-5 s at 200 x 200 (80-100 iterations; shared 2-core machine; benchmarks/bench_halfspace.py).

Outputs: :class:`HalfSpaceResult` (pressure grid, contact mask, N, delta, area, pressure centre, maximum pressure,
extents, per lateral strip the contact half-length, and the same per connected patch).

Strip data (the conformal contact model's lateral strips): ``tests/halfspace_strips.py``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft
from scipy import ndimage

__all__ = [
    "HalfSpaceOperator",
    "HalfSpaceResult",
    "PatchSummary",
    "centred_axis",
    "influence_coefficients",
    "rectangle_displacement",
    "solve_normal_contact",
    "uniform_axis",
]


# --------------------------------------------------------------------------------------------------------------
# influence coefficients


def _antiderivative(s, t):
    """``F(s, t) = int_0^s int_0^t dxi deta / sqrt(xi^2 + eta^2)`` (m), elementwise; odd in s and in t."""
    s = np.asarray(s, dtype=float)
    t = np.asarray(t, dtype=float)
    sa, ta = np.abs(s), np.abs(t)
    with np.errstate(divide="ignore", invalid="ignore"):
        # |s| asinh(|t|/|s|) -> 0 as s -> 0 (x ln x); the where() picks the limit on the axes
        f1 = np.where(sa > 0.0, sa * np.arcsinh(ta / np.where(sa > 0.0, sa, 1.0)), 0.0)
        f2 = np.where(ta > 0.0, ta * np.arcsinh(sa / np.where(ta > 0.0, ta, 1.0)), 0.0)
    return np.sign(s) * np.sign(t) * (f1 + f2)


def rectangle_displacement(x, y, half_x, half_y, E_star):
    """Normal displacement (m per Pa of pressure) at ``(x, y)`` (m) of a unit uniform pressure on the rectangle
    ``|xi| <= half_x, |eta| <= half_y`` (m) of a half-space with contact modulus ``E_star`` (Pa).

    Johnson (1985) eq. 3.25 with ``(1 - nu^2)/E`` replaced by ``1/E*`` (module docstring); x, y broadcast.
    """
    x = np.asarray(x, dtype=float)
    y = np.asarray(y, dtype=float)
    s1, s2 = -half_x - x, half_x - x
    t1, t2 = -half_y - y, half_y - y
    F = _antiderivative
    return (F(s2, t2) - F(s1, t2) - F(s2, t1) + F(s1, t1)) / (np.pi * E_star)


def influence_coefficients(nx: int, ny: int, dx: float, dy: float, E_star: float) -> np.ndarray:
    """Influence coefficients ``C[k, l]`` (m/Pa), shape ``(2 nx - 1, 2 ny - 1)``, for the offsets
    ``k = -(nx-1)..nx-1`` (along x, cell size dx in m) and ``l = -(ny-1)..ny-1`` (dy); index ``[nx-1, ny-1]`` is the
    self-coefficient. ``E_star`` in Pa."""
    kx = np.arange(-(nx - 1), nx) * dx
    ky = np.arange(-(ny - 1), ny) * dy
    return rectangle_displacement(kx[:, None], ky[None, :], 0.5 * dx, 0.5 * dy, E_star)


class HalfSpaceOperator:
    """``u = C * p`` on an ``nx x ny`` grid by zero-padded FFT (exact linear, not circular, convolution).

    ``__call__(p)`` takes the pressure (Pa, shape (nx, ny)) and returns the displacement (m, shape (nx, ny)).
    """

    def __init__(self, nx: int, ny: int, dx: float, dy: float, E_star: float):
        self.shape = (nx, ny)
        # any period >= 2n - 1 makes the circular convolution of the zero-padded pressure the linear one on the
        # grid; next_fast_len picks one with small prime factors
        px = scipy.fft.next_fast_len(2 * nx - 1, real=True)
        py = scipy.fft.next_fast_len(2 * ny - 1, real=True)
        self.pad = (px, py)
        C = influence_coefficients(nx, ny, dx, dy, E_star)
        # wrap the offsets into the period: offset k >= 0 at index k, k < 0 at index pad + k (the indices between,
        # offsets never needed on an n-cell grid, stay zero)
        K = np.zeros(self.pad)
        K[:nx, :ny] = C[nx - 1 :, ny - 1 :]
        K[px - (nx - 1) :, :ny] = C[: nx - 1, ny - 1 :]
        K[:nx, py - (ny - 1) :] = C[nx - 1 :, : ny - 1]
        K[px - (nx - 1) :, py - (ny - 1) :] = C[: nx - 1, : ny - 1]
        self.self_coefficient = float(C[nx - 1, ny - 1])
        self._K_hat = scipy.fft.rfft2(K)

    def __call__(self, p: np.ndarray) -> np.ndarray:
        nx, ny = self.shape
        P = scipy.fft.rfft2(p, s=self.pad)
        return scipy.fft.irfft2(P * self._K_hat, s=self.pad)[:nx, :ny]


# --------------------------------------------------------------------------------------------------------------
# results


@dataclass(frozen=True)
class PatchSummary:
    """One connected contact region (8-connected cells) of a :class:`HalfSpaceResult`.

    N : load (N); area : contact area (m^2); x_c, y_c : pressure centre (m); p_max : maximum pressure (Pa);
    x_min, x_max, y_min, y_max : extreme cell centres in contact (m); n_cells : number of cells (-).
    """

    N: float
    area: float
    x_c: float
    y_c: float
    p_max: float
    x_min: float
    x_max: float
    y_min: float
    y_max: float
    n_cells: int


@dataclass(frozen=True)
class HalfSpaceResult:
    """Solution of the discretized half-space normal contact problem.

    x : (nx,) cell-centre x coordinates (m, longitudinal); y : (ny,) cell-centre y coordinates (m, lateral)
    dx, dy : cell sizes (m)
    pressure : (nx, ny) pressure per cell (Pa), >= 0
    contact : (nx, ny) bool, True where p > 0
    displacement : (nx, ny) combined normal surface displacement u = C * p (m)
    N : total load dx dy sum(p) (N); delta : rigid approach (m) (given, or the solved multiplier under load control)
    area : contact area dx dy (number of contact cells) (m^2)
    x_c, y_c : pressure centre sum(p x)/sum(p), sum(p y)/sum(p) (m) (nan without contact)
    p_max : maximum pressure (Pa)
    x_min, x_max, y_min, y_max : extreme contact cell centres (m) (nan without contact); the patch edge lies within
        half a cell beyond them
    half_length : (ny,) per lateral strip j the contact half-length 0.5 dx (number of contact cells in strip j) (m)
        (for a contiguous contact interval it is the half-length to within a cell size)
    strip_x_c : (ny,) per strip the pressure centre along x (m) (nan where the strip has no contact)
    strip_load : (ny,) per strip the load per unit lateral length dx sum_i p[i, j] (N/m)
    patches : the connected contact regions, largest load first
    iterations : conjugate-gradient iterations (-); residual : final complementarity residual (relative to delta, -)
    touches_boundary : True if a contact cell lies on the outermost row/column of the grid (the grid was too small)
    """

    x: np.ndarray
    y: np.ndarray
    dx: float
    dy: float
    pressure: np.ndarray
    contact: np.ndarray
    displacement: np.ndarray
    N: float
    delta: float
    area: float
    x_c: float
    y_c: float
    p_max: float
    x_min: float
    x_max: float
    y_min: float
    y_max: float
    half_length: np.ndarray
    strip_x_c: np.ndarray
    strip_load: np.ndarray
    patches: tuple[PatchSummary, ...]
    iterations: int
    residual: float
    touches_boundary: bool


def _summary(p, mask, X, Y, dA):
    """(N, area, x_c, y_c, p_max, x_min, x_max, y_min, y_max, n_cells) of the cells ``mask``."""
    n = int(mask.sum())
    if n == 0:
        nan = float("nan")
        return 0.0, 0.0, nan, nan, 0.0, nan, nan, nan, nan, 0
    pm = p[mask]
    xs, ys = X[mask], Y[mask]
    tot = float(pm.sum())
    return (
        tot * dA,
        n * dA,
        float((pm * xs).sum() / tot),
        float((pm * ys).sum() / tot),
        float(pm.max()),
        float(xs.min()),
        float(xs.max()),
        float(ys.min()),
        float(ys.max()),
        n,
    )


def uniform_axis(v, name):
    v = np.asarray(v, dtype=float)
    if v.ndim != 1 or v.size < 2:
        raise ValueError(f"{name} must be a 1-D array of at least 2 cell centres (m), got shape {v.shape}")
    d = np.diff(v)
    if not np.all(np.isfinite(v)) or d[0] <= 0.0 or (np.max(np.abs(d - d[0]))
                                                      > 1e-9 * abs(d[0]) + 1e-12 * np.max(np.abs(v))):
        raise ValueError(f"{name} must be uniformly spaced and increasing (a uniform grid of cell centres)")
    return v, float(np.mean(d))


def centred_axis(half: float, n: int) -> np.ndarray:
    """``n`` cell centres (m) of a uniform grid covering ``[-half, half]`` (m): ``-half + (i + 1/2) 2 half / n``."""
    d = 2.0 * half / n
    return -half + (np.arange(n) + 0.5) * d


# --------------------------------------------------------------------------------------------------------------
# solver


def solve_normal_contact(
    h,
    x,
    y,
    E_star: float,
    *,
    delta: float | None = None,
    load: float | None = None,
    tol: float = 1e-10,
    max_iter: int = 2000,
    operator: HalfSpaceOperator | None = None,
) -> HalfSpaceResult:
    """Pressure of the half-space normal contact problem (module docstring) by Polonsky & Keer's CG method.

    h : (nx, ny) undeformed gap at the cell centres (m), >= 0 where contact is possible; ``+inf`` marks cells that
        can never be in contact (e.g. outside a flat punch)
    x : (nx,) uniformly spaced cell-centre coordinates along the rolling direction (m)
    y : (ny,) uniformly spaced cell-centre coordinates along the lateral direction (m)
    E_star : contact modulus (Pa)
    delta : rigid approach (m)  -- exactly one of delta and load
    load : total normal load N (N)
    tol : convergence tolerance (relative pressure change; module docstring)
    max_iter : iteration bound
    operator : a prebuilt :class:`HalfSpaceOperator` for this grid and E_star (reuse across solves)
    """
    x, dx = uniform_axis(x, "x")
    y, dy = uniform_axis(y, "y")
    h = np.array(h, dtype=float)
    if h.shape != (x.size, y.size):
        raise ValueError(f"h must have shape (len(x), len(y)) = {(x.size, y.size)}, got {h.shape}")
    if np.any(np.isnan(h)) or np.any(h == -np.inf):
        raise ValueError("h must not contain NaN or -inf (use +inf for cells that cannot touch)")
    if not (np.isfinite(E_star) and E_star > 0.0):
        raise ValueError(f"E_star must be a positive contact modulus in Pa, got {E_star}")
    if (delta is None) == (load is None):
        raise ValueError("give exactly one of delta (approach, m) and load (N)")
    allowed = np.isfinite(h)
    if not allowed.any():
        raise ValueError("h has no finite cell: no contact is possible")
    h_min = float(h[allowed].min())
    if h_min < -1e-12 * max(1.0, float(np.abs(h[allowed]).max())):
        raise ValueError(f"h must be >= 0 (the undeformed gap, m); min is {h_min:.3e}: shift it and add to delta")
    nx, ny = h.shape
    dA = dx * dy
    X, Y = np.meshgrid(x, y, indexing="ij")
    hf = np.where(allowed, h, 0.0)
    if operator is None:
        operator = HalfSpaceOperator(nx, ny, dx, dy, E_star)
    elif operator.shape != (nx, ny):
        raise ValueError("operator was built for another grid")

    load_control = load is not None
    if load_control:
        if not (np.isfinite(load) and load >= 0.0):
            raise ValueError(f"load must be a finite N >= 0, got {load}")
        if load == 0.0:
            return _result(x, y, dx, dy, np.zeros_like(hf), np.zeros_like(hf), h_min, 0, 0.0, X, Y)
    else:
        if not np.isfinite(delta):
            raise ValueError(f"delta must be finite (m), got {delta}")
        if delta <= h_min:
            return _result(x, y, dx, dy, np.zeros_like(hf), np.zeros_like(hf), float(delta), 0, 0.0, X, Y)

    # Initial guess (any p >= 0 works: the iteration moves the contact set freely; a reasonable one saves
    # iterations). Load control: the load spread uniformly over the quarter of the cells with the smallest gap.
    # Approach control: on the rigid overlap cells, the overlap scaled down by the self-coefficient and by the
    # square root of the cell count (the neighbours' share of the displacement).
    if load_control:
        start = allowed & (hf <= np.quantile(hf[allowed], 0.25))
        p = np.where(start, load / (dA * start.sum()), 0.0)
        scale_len = None
    else:
        start = allowed & (hf < delta)
        p = np.where(start, (delta - hf) / (2.0 * operator.self_coefficient * max(1.0, np.sqrt(start.sum()))), 0.0)
        scale_len = float(delta - h_min)

    t = np.zeros_like(p)
    G_old = 1.0
    conj = False
    residual = np.inf
    it = 0
    for it in range(1, max_iter + 1):
        u = operator(p)
        Ic = p > 0.0
        if load_control:
            gbar = float(np.mean((u + hf)[Ic]))
            s = u + hf - gbar
        else:
            s = u + hf - delta
        s[~allowed] = 0.0
        G = float(np.sum(s[Ic] ** 2))
        if conj:
            t = np.where(Ic, s + (G / G_old) * t, 0.0)
        else:
            t = np.where(Ic, s, 0.0)
        G_old = G
        r = operator(t)
        if load_control:
            r = r - float(np.mean(r[Ic]))
        denom = float(np.sum(r[Ic] * t[Ic]))
        if denom == 0.0:
            # s vanishes on the contact set: converged in the CG sense; the final check below decides
            tau = 0.0
        else:
            tau = float(np.sum(s[Ic] * t[Ic])) / denom
        p_old = p
        p = np.where(Ic, p - tau * t, 0.0)
        p = np.maximum(p, 0.0)
        # cells out of contact with interpenetration: bring them in, restart the conjugate directions
        Iol = (~Ic) & (s < 0.0) & allowed
        if Iol.any():
            conj = False
            p = np.where(Iol, -tau * s, p) if tau > 0.0 else np.where(Iol, -s / operator.self_coefficient, p)
        else:
            conj = True
        if load_control:
            P = float(p.sum()) * dA
            p = p * (load / P)
        tot = float(p.sum())
        change = float(np.abs(p - p_old).sum()) / tot if tot > 0 else 0.0
        if change < tol:
            u = operator(p)
            Ic = p > 0.0
            d_now = float(np.mean((u + hf)[Ic])) if load_control else float(delta)
            sc = u + hf - d_now
            ref = scale_len if scale_len is not None else max(d_now - h_min, 1e-300)
            on = float(np.abs(sc[Ic]).max()) if Ic.any() else 0.0
            off_mask = (~Ic) & allowed
            off = float(np.maximum(-sc[off_mask], 0.0).max()) if off_mask.any() else 0.0
            residual = max(on, off) / ref
            if residual < 100.0 * tol:
                return _result(x, y, dx, dy, p, u, d_now, it, residual, X, Y)
    raise RuntimeError(
        f"half-space solver did not converge in {max_iter} iterations (last relative pressure change {change:.2e}, "
        f"complementarity residual {residual:.2e}); raise max_iter or tol"
    )


def _result(x, y, dx, dy, p, u, delta, iterations, residual, X, Y) -> HalfSpaceResult:
    dA = dx * dy
    mask = p > 0.0
    N, area, x_c, y_c, p_max, x_min, x_max, y_min, y_max, _ = _summary(p, mask, X, Y, dA)
    counts = mask.sum(axis=0)
    strip_load = p.sum(axis=0) * dx
    with np.errstate(invalid="ignore", divide="ignore"):
        strip_x_c = np.where(counts > 0, (p * X).sum(axis=0) / np.where(counts > 0, p.sum(axis=0), 1.0), np.nan)
    labels, n_lab = ndimage.label(mask, structure=np.ones((3, 3), dtype=int))
    patches = []
    for k in range(1, n_lab + 1):
        patches.append(PatchSummary(*_summary(p, labels == k, X, Y, dA)))
    patches.sort(key=lambda q: -q.N)
    touches = bool(mask[0, :].any() or mask[-1, :].any() or mask[:, 0].any() or mask[:, -1].any())
    return HalfSpaceResult(
        x=x,
        y=y,
        dx=dx,
        dy=dy,
        pressure=p,
        contact=mask,
        displacement=u,
        N=N,
        delta=float(delta),
        area=area,
        x_c=x_c,
        y_c=y_c,
        p_max=p_max,
        x_min=x_min,
        x_max=x_max,
        y_min=y_min,
        y_max=y_max,
        half_length=0.5 * dx * counts,
        strip_x_c=strip_x_c,
        strip_load=strip_load,
        patches=tuple(patches),
        iterations=int(iterations),
        residual=float(residual),
        touches_boundary=touches,
    )

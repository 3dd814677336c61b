"""Kalker's linear-theory creepage coefficients C11, C22, C23, C33 (Kalker 1967/1990, Table E.3).

Linear theory (Kalker, *Three-Dimensional Elastic Bodies in Rolling Contact*, 1990, section 1.5), with
``c = sqrt(a b)``, creepages ``nu_x, nu_y`` (-), spin ``phi`` (1/m), combined shear modulus ``G`` (Pa) and the
forces/moment acting on the wheel (sign convention of :mod:`contact.creepage`)::

    F_x = -G c^2 C11 nu_x
    F_y = -G c^2 C22 nu_y - G c^3 C23 phi
    M_z =  G c^3 C23 nu_y - G c^4 C33 phi

The table (``data/kalker_cij_table.csv``) lists the coefficients against ``g = a/b`` for ``a < b`` (rows
``a<b``), ``g = b/a`` for ``a > b`` (rows ``a>b``), in steps of 0.1 from 0.1 to 1, for Poisson ratios 0, 0.25, 0.5.
``a`` is the semi-axis along the rolling direction.

Interpolation: piecewise linear in the branch coordinate ``t = a/b - 1`` (a <= b) or ``t = 1 - b/a`` (a > b),
which puts the 19 table rows on a uniform grid ``t = -0.9 ... 0.9`` and is linear in ``g`` inside each branch (as the
table is tabulated), then linear in the Poisson ratio. Piecewise-linear interpolation is monotone between nodes and
exact at them. Outside the table (``a/b < 0.1`` or ``> 10``, ``nu`` outside [0, 0.5]) the values are clamped to the
table edge: the extreme ellipses are outside wheel-rail practice.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["KALKER_TABLE_PATH", "load_kalker_table", "kalker_coefficients", "linear_creep_forces", "POISSON_NODES",
           "T_NODES"]

KALKER_TABLE_PATH = Path(__file__).with_name("data") / "kalker_cij_table.csv"
POISSON_NODES = np.array([0.0, 0.25, 0.5])
T_NODES = np.round(np.linspace(-0.9, 0.9, 19), 12)


def load_kalker_table(path: str | Path = KALKER_TABLE_PATH) -> np.ndarray:
    """Read the CSV into an array ``(19, 4, 3)``: rows ordered by ``t`` (see module doc), coefficient
    (C11, C22, C23, C33), Poisson node (0, 0.25, 0.5). Raises ``ValueError`` naming the file on a malformed table."""
    path = Path(path)
    rows = []
    with path.open(encoding="utf-8") as fh:
        header = None
        for line in fh:
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            if header is None:
                header = line.split(",")
                continue
            parts = line.split(",")
            if len(parts) != len(header):
                raise ValueError(f"{path}: row {line!r} has {len(parts)} fields, the header has {len(header)}")
            case, g = parts[0], float(parts[1])
            t = {"a<b": g - 1.0, "a=b": 0.0, "a>b": 1.0 - g}.get(case)
            if t is None:
                raise ValueError(f"{path}: unknown case {case!r} (expected a<b, a=b or a>b)")
            rows.append((t, [float(v) for v in parts[2:]]))
    expected = [f"C{ij}_{nu}" for ij in ("11", "22", "23", "33") for nu in ("0", "25", "50")]
    if header is None or header[2:] != expected:
        raise ValueError(f"{path}: header must be case,g,{','.join(expected)}")
    rows.sort(key=lambda r: r[0])
    t = np.array([r[0] for r in rows])
    if t.shape != T_NODES.shape or np.max(np.abs(t - T_NODES)) > 1e-9:
        raise ValueError(f"{path}: expected rows g = 0.1 ... 1 for a<b and a>b (19 rows), got t = {t}")
    return np.array([r[1] for r in rows]).reshape(19, 4, 3)


_TABLE = load_kalker_table()


def kalker_coefficients(a, b, nu) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Kalker coefficients ``(C11, C22, C23, C33)`` (-) for semi-axes ``a`` (rolling direction) and ``b`` (lateral)
    (m, shape (n,), positive) and Poisson ratio ``nu`` (-, scalar or (n,)). See the module docstring for the
    interpolation. Zero or negative semi-axes are treated as a circle (the coefficients then multiply a zero area)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    ok = (a > 0.0) & (b > 0.0)
    a_s = np.where(ok, a, 1.0)
    b_s = np.where(ok, b, 1.0)
    t = np.where(a_s <= b_s, a_s / b_s - 1.0, 1.0 - b_s / a_s)
    x = np.clip((t + 0.9) * 10.0, 0.0, 18.0)
    i = np.minimum(x.astype(np.intp), 17)
    w = x - i
    y = np.clip(np.asarray(nu, dtype=float) * 4.0, 0.0, 2.0)
    j = np.minimum(y.astype(np.intp), 1)
    v = y - j
    i, w, j, v = np.broadcast_arrays(i, w, j, v)
    T = _TABLE
    w = w[..., None]
    v = v[..., None]
    lo = T[i, :, j] * (1.0 - v) + T[i, :, j + 1] * v
    hi = T[i + 1, :, j] * (1.0 - v) + T[i + 1, :, j + 1] * v
    c = lo * (1.0 - w) + hi * w
    return c[..., 0], c[..., 1], c[..., 2], c[..., 3]


def linear_creep_forces(a, b, nu_x, nu_y, phi, G: float, nu: float):
    """Kalker's linear theory (module docstring): ``(F_x, F_y, M_z)`` on the wheel (N, N, N m), shape (n,).

    a, b (m) semi-axes along t1, t2; nu_x, nu_y (-); phi (1/m); G (Pa) combined shear modulus; nu (-) Poisson ratio.
    Valid only for vanishing creepage (no friction limit); the small-creepage oracle of :mod:`contact.polach`.
    """
    c11, c22, c23, c33 = kalker_coefficients(a, b, nu)
    c2 = np.asarray(a, dtype=float) * np.asarray(b, dtype=float)
    c = np.sqrt(c2)
    F_x = -G * c2 * c11 * nu_x
    F_y = -G * c2 * (c22 * nu_y + c * c23 * phi)
    M_z = G * c2 * c * (c23 * nu_y - c * c33 * phi)
    return F_x, F_y, M_z

"""Contact geometry functions of a wheelset on a straight rail pair (rigid contact) and the equivalent conicity.

Rigid contact. For each lateral displacement ``y`` (m, wheelset to the left positive) and yaw ``psi`` (rad) the
wheelset's height ``z`` and roll ``phi`` are solved so that *both* wheels just touch their rails: the largest
interpenetration of each *whole* wheel profile (tread and flange together) is zero (2x2 damped Newton with finite
differences). The largest interpenetration of a wheel is its closest approach to the rail: the minimum over the wheel
profile coordinate u_w of the strip gap of :func:`contact._kernels.wheel_strips` (equation 14 with u_w fixed, the
strips of the conformal model), on the strip grid and then by a bounded 1-D minimization of the same exact strip gap
between the deepest strip's neighbours (:func:`wheel_closest_approach`). That minimum is continuous in the pose and
exists for every pose near contact; it does not depend on a local minimum staying inside one of the rigid search's
two fixed wheel sets (tread, flange), which vanished under a 1 um perturbation near the flange jump and made the
table fail (issue 14). At that pose the table reports, per side, the contact point on the wheel (``u_wheel``, from
the tape circle, field side positive) and on the rail (``u_rail``, from the crown, field side positive), the contact
angle (:func:`contact_angles`: relative to the axle, i.e. in the wheelset frame, and relative to the track plane),
the rolling radius, whether the point lies on the flange (outside the tread set of the model), and
``delta_r = r_left - r_right`` with the wheelset roll. A second point of a wheel is reported when another local
minimum of its strip gap is below ``two_point_gap`` (m).

Elastic patches at a wheel load: :mod:`contact.elastic_table`.

Equivalent conicity (EN 15302, linearization of the Delta-r function): for amplitude ``A`` the wheelset moves as
``y = A sin(theta)``; the equivalent conicity is the first-harmonic (sinusoidally weighted least-squares) slope of
``Delta r / 2``::

    gamma_e(A) = 1/(pi A) * integral_0^{2 pi} Delta_r(A sin theta)/2 * sin(theta) dtheta

(for a cone of angle gamma, ``Delta r = 2 gamma y`` and gamma_e = gamma). Delta r(y) is evaluated on a symmetric
grid and interpolated linearly; the integral uses 256-point Gauss-Legendre in theta.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from railcore.strict import ConfigError

from . import _kernels as K
from .conformal import ConformalParams, wheel_strips
from .search import pack_candidates
from .wheelset import WheelsetContactModel, _prepare

__all__ = ["ContactGeometryRow", "solve_pose", "contact_table", "equivalent_conicity", "straight_track",
           "gauge_point_offset", "wheel_closest_approach", "contact_angles", "wheelset_rotation", "MAX_DROP",
           "APPROACH_STRIPS"]


def straight_track(model: WheelsetContactModel, gauge: float, inclination: str | float, length: float = 20.0):
    """A straight ``track_fe.geometry.track_geometry.TrackGeometry`` with gauge ``gauge`` (m) measured as EN 13848-1 and
    the Manchester benchmark do: 14 mm below the top of the laid (inclined) rails, horizontally in the track plane, the
    gauge point taken from the model's own rail profile at that inclination (:func:`gauge_point_offset`)."""
    from track_fe.interface import TrackGeometry, parse_inclination

    alpha = math.atan(parse_inclination(inclination))
    z = np.zeros(2)
    return TrackGeometry.from_table(np.array([0.0, length]), z, z, z, gauge=gauge, inclination=inclination,
                                    gauge_point_offset=gauge_point_offset(model.rails[0], alpha))


def gauge_point_offset(rail, inclination: float, depth: float = 0.014) -> float:
    """Lateral distance (m) in the track plane from the crown (profile origin) of ``rail`` (a
    :class:`contact.profiles.RailProfile`) laid at ``inclination`` (rad) to its gauge point ``depth`` (m) below the
    top of the laid rail (EN 13848-1), positive towards the track centre
    (:func:`contact.profiles.rail_top_and_gauge_point`)."""
    from .profiles import rail_top_and_gauge_point

    return -rail_top_and_gauge_point(rail, inclination, depth)[2]


@dataclass(frozen=True)
class ContactGeometryRow:
    """One pose: y (m), psi (rad), z (m) centre height over the rail heads' mean, phi (rad) roll; per side
    (index 0 left, 1 right): u_wheel, u_rail (m), angle (rad, contact angle relative to the axle: in the wheelset
    frame), angle_track (rad, relative to the track plane), radius (m), flange (bool, the point lies outside the
    model's tread set), two_point (bool); delta_r (m) = radius[0] - radius[1]."""

    y: float
    psi: float
    z: float
    phi: float
    u_wheel: tuple[float, float]
    u_rail: tuple[float, float]
    angle: tuple[float, float]
    radius: tuple[float, float]
    flange: tuple[bool, bool]
    two_point: tuple[bool, bool]
    delta_r: float
    angle_track: tuple[float, float] = (math.nan, math.nan)


def wheelset_rotation(psi: float, phi: float) -> np.ndarray:
    """A_S_W (3,3) of a wheelset with yaw psi and then roll phi (rad) on a straight track along x: Rz(psi) Rx(phi)."""
    cz, sz = math.cos(psi), math.sin(psi)
    cx, sx = math.cos(phi), math.sin(phi)
    Rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    return Rz @ Rx


#: a wheel that must drop more than this (m) below its nominal rolling circle over the rail heads to touch its rail
#: does not run on it (S1002 is 2.5 mm below its rolling circle only at its field-side end, 58 mm from the tape
#: circle; a larger drop means the wheel's edge rests on the rail's gauge corner, e.g. a gauge far too wide)
MAX_DROP = 3e-3
#: strips for the rigid closest approach: the conformal model's grid, walked down from every coarse local minimum
#: with a gap below 2 mm (the gap can dip ~0.5 mm between two coarse samples 2 mm apart on the flange)
APPROACH_STRIPS = ConformalParams(window_gap=2e-3)


def _candidate_rows(model, geometry, s0, y, psi, z, phi):
    """Candidate rows (4, NF), (4, 4) of :func:`contact._kernels.pack` for the wheelset at (s0, y, z) (m) with yaw
    psi and roll phi (rad) on a straight track along x (the table's setting)."""
    p = np.array([[s0, y, z]])
    A = wheelset_rotation(psi, phi)[None]
    _, exps, _ = _prepare(model, geometry, p, np.array([s0]), None, None)
    return pack_candidates(model.pack, p, A, model.L, model.r0, exps)


def wheel_closest_approach(model: WheelsetContactModel, cf: np.ndarray, ci: np.ndarray, side: int,
                           two_point_gap: float = 1e-5):
    """Rigid closest approach of the whole wheel ``side`` (0 left, 1 right) to its rail.

    ``cf, ci``: the wheelset's candidate rows (:func:`contact.search.pack_candidates`). The strips of
    :func:`contact.conformal.wheel_strips` sample the gap g(u_w) (m) around every local minimum of a coarse pass
    over the whole wheel profile (gap below 2 mm); each local
    minimum of the samples within 5 um of the deepest is refined between its grid neighbours by a bounded scalar
    minimization (scipy, xatol 1e-10 m) of the same exact strip gap, and the deepest refined one is the closest
    approach (near the flange jump root and flank are within nanometres of each other). Returns (pen (m) = -min g, or
    -inf when no strip comes within 2 mm of the rail;
    the strip record (NSC,) at the minimum or None; second (bool): another local minimum of the strip gap, at least
    two strips away from the deepest, is below ``two_point_gap`` (m)). A closest approach at an end
    of the wheel profile counts as no contact (-inf): the rail lies beyond the wheel."""
    from scipy.optimize import minimize_scalar

    j = 2 * side
    row = cf[j]
    S = wheel_strips(row, model.pack, side, APPROACH_STRIPS)
    ok = S[:, K.S_OK] > 0.5
    if not ok.any():
        return -math.inf, None, False
    g = np.where(ok, S[:, K.S_G], np.inf)
    u = S[:, K.S_U]
    i = int(np.argmin(g))
    h = APPROACH_STRIPS.strip_spacing
    if min(u[i] - model.pack.flange[side, 0], model.pack.tread[side, 1] - u[i]) < 0.5 * h:
        # the closest approach at an end of the wheel profile is no contact (the rail is beyond the wheel)
        return -math.inf, None, False
    # grid neighbours of the same window (wheel_strips drops the window separators)
    nb = np.zeros(len(S) + 1, dtype=bool)   # nb[k]: strips k-1 and k are neighbours on the grid
    nb[1:-1] = (np.abs(np.diff(u) - h) < 1e-9) & ok[1:] & ok[:-1]
    pk = model.pack
    iw0, iw1, ir0, ir1 = (int(v) for v in ci[j])
    res = np.empty(K.NSC)

    def refine(k):
        """The strip record at the minimum of the exact strip gap between the grid neighbours of strip k."""
        lo = u[k - 1] if nb[k] else u[k]
        hi = u[k + 1] if nb[k + 1] else u[k]
        n0 = (float(S[k, K.S_N]), float(S[k, K.S_N + 1]), float(S[k, K.S_N + 2]))

        def gap(uw):
            K._strip(row, pk.B, pk.CY, pk.CZ, iw0, iw1, ir0, ir1, float(uw), -1, math.nan, n0, res)
            return float(res[K.S_G]) if res[K.S_OK] > 0.5 else math.inf

        if hi > lo:
            r = minimize_scalar(gap, bounds=(lo, hi), method="bounded", options={"xatol": 1e-10})
            if gap(r.x) < S[k, K.S_G]:
                return res.copy()
        return S[k].copy()

    # every local minimum of the sampled gap that may be the deepest once refined (near the flange jump two
    # minima, root and flank, are within nanometres, and the grid's sampling error is ~g'' h^2 / 8 < 2 um)
    loc = np.zeros(len(S), dtype=bool)
    loc[1:-1] = nb[1:-2] & nb[2:-1] & (g[1:-1] <= g[:-2]) & (g[1:-1] <= g[2:])
    loc[i] = True
    cand = np.flatnonzero(loc & (g < g[i] + 5e-6))
    recs = [refine(k) for k in cand]
    best = int(np.argmin([r_[K.S_G] for r_ in recs]))
    rec = recs[best]
    # a second contact: another local minimum, at least two strips away, with a gap below two_point_gap
    others = np.flatnonzero(loc & (g < two_point_gap) & (np.abs(u - rec[K.S_U]) > 1.5 * h))
    second = any(refine(k)[K.S_G] < two_point_gap for k in others)
    return -float(rec[K.S_G]), rec, second


def contact_angles(row: np.ndarray, rec: np.ndarray, A_track_W: np.ndarray) -> tuple[float, float]:
    """Contact angle (rad) of a strip record ``rec`` (or a slot row's normal, given as rec) of the wheel of
    candidate row ``row``: (relative to the axle: in the wheelset frame (ey, ez of the row), relative to the track
    plane: in the track frame A_track_W (3, 3), columns xi, eta, zeta); positive when the normal turns towards the
    flange, as :data:`contact._kernels.O_ANGLE`."""
    n = rec[K.S_N:K.S_N + 3]
    return _angles(row, n, A_track_W)


def _angles(row, n, A_track_W):
    sig = row[K.F_SIGW]
    ey, ez = row[K.F_EY:K.F_EY + 3], row[K.F_EZ:K.F_EZ + 3]
    axle = math.atan2(-sig * float(n @ ey), float(n @ ez))
    track = math.atan2(-sig * float(n @ A_track_W[:, 1]), float(n @ A_track_W[:, 2]))
    return axle, track


def _side_pen(model, geometry, s0, y, psi, z, phi):
    cf, ci = _candidate_rows(model, geometry, s0, y, psi, z, phi)
    out = [wheel_closest_approach(model, cf, ci, side) for side in (0, 1)]
    return np.array([o[0] for o in out]), out, cf


def solve_pose(model: WheelsetContactModel, geometry, y: float, psi: float = 0.0, s0: float = 10.0,
               tol: float = 1e-9):
    """Height z (m) and roll phi (rad) with both wheels just touching (largest interpenetration of each whole wheel
    zero, :func:`wheel_closest_approach`); returns (z, phi, per-side (pen, record, second), candidate rows cf).
    Damped 2x2 Newton (finite differences; a step that does not reduce the residual is halved). Raises ConfigError
    if a wheel never meets its rail."""
    heads = [geometry.rail(k, np.array([s0])).r_head_W[0] for k in (0, 1)]
    zc = 0.5 * (heads[0][2] + heads[1][2])
    half = 0.5 * abs(heads[0][1] - heads[1][1])
    z, phi = zc + model.r0, 0.0
    pen, o, cf = _side_pen(model, geometry, s0, y, psi, z, phi)
    for _ in range(round(MAX_DROP / 2.5e-4)):   # start where both wheels are within the strips' window
        if np.all(np.isfinite(pen)):
            break
        z -= 2.5e-4
        pen, o, cf = _side_pen(model, geometry, s0, y, psi, z, phi)
    if not np.all(np.isfinite(pen)):
        raise ConfigError(
            f"at lateral displacement y = {y * 1e3:.2f} mm the wheel on side {int(np.argmin(np.isfinite(pen)))} "
            "never meets its rail: check gauge, flange_back_spacing and the profiles' lateral origins.")
    for _ in range(60):
        if np.max(np.abs(pen)) < tol:
            drop = zc + model.r0 - z + half * abs(phi)
            if drop > MAX_DROP:
                raise ConfigError(
                    f"at lateral displacement y = {y * 1e3:.2f} mm a wheel meets its rail only {drop * 1e3:.1f} mm "
                    "below its nominal rolling circle (beyond its running surface): it never meets its rail as a "
                    "running wheel; check gauge, flange_back_spacing and the profiles' lateral origins.")
            return z, phi, o, cf
        h = 1e-6
        J = np.empty((2, 2))
        J[:, 0] = (_side_pen(model, geometry, s0, y, psi, z - h, phi)[0] - pen) / -h
        J[:, 1] = (_side_pen(model, geometry, s0, y, psi, z, phi - h / half)[0] - pen) / (-h / half)
        if not np.all(np.isfinite(J)) or abs(np.linalg.det(J)) < 1e-12:
            # near contact the closest approach always exists; fall back to the rigid-wheelset Jacobian
            J = np.array([[-1.0, -half], [-1.0, half]])
        step = np.linalg.solve(J, -pen)
        step = np.clip(step, -0.002, 0.002)
        for _ in range(20):
            p2, o2, cf2 = _side_pen(model, geometry, s0, y, psi, z + step[0], phi + step[1])
            if np.all(np.isfinite(p2)) and np.max(np.abs(p2)) < max(np.max(np.abs(pen)), tol) * 1.5:
                break
            step = 0.5 * step
        z, phi = z + float(step[0]), phi + float(step[1])
        pen, o, cf = p2, o2, cf2
    raise ConfigError(f"contact pose at y = {y * 1e3:.2f} mm did not converge (profiles that never meet?).")


def contact_table(model: WheelsetContactModel, geometry, ys, psi: float = 0.0, s0: float = 10.0,
                  two_point_gap: float = 1e-5) -> list[ContactGeometryRow]:
    """Contact geometry rows for lateral displacements ys (m) at yaw psi (rad); see the module docstring."""
    rows = []
    zc = 0.5 * sum(geometry.rail(k, np.array([s0])).r_head_W[0, 2] for k in (0, 1))
    _, A_T = geometry.centreline(np.array([s0]))
    for y in np.atleast_1d(np.asarray(ys, float)):
        z, phi, _, _ = solve_pose(model, geometry, float(y), psi, s0)
        # the closest approach again with the two-point threshold asked for
        cf, ci = _candidate_rows(model, geometry, s0, float(y), psi, z, phi)
        vals = {k: [] for k in ("u_wheel", "u_rail", "angle", "angle_track", "radius", "flange", "two")}
        for side in range(2):
            _, rec, second = wheel_closest_approach(model, cf, ci, side, two_point_gap)
            ax, tr = contact_angles(cf[2 * side], rec, A_T[0])
            vals["u_wheel"].append(float(rec[K.S_YW]))
            vals["u_rail"].append(float(rec[K.S_YR]))
            vals["angle"].append(ax)
            vals["angle_track"].append(tr)
            vals["radius"].append(float(rec[K.S_RHO]))
            vals["flange"].append(bool(rec[K.S_U] < model.pack.tread[side, 0]))
            vals["two"].append(second)
        rows.append(ContactGeometryRow(float(y), float(psi), float(z - zc), float(phi), tuple(vals["u_wheel"]),
                                       tuple(vals["u_rail"]), tuple(vals["angle"]), tuple(vals["radius"]),
                                       tuple(vals["flange"]), tuple(vals["two"]),
                                       vals["radius"][0] - vals["radius"][1], tuple(vals["angle_track"])))
    return rows


def equivalent_conicity(y_grid: np.ndarray, delta_r: np.ndarray, amplitudes) -> np.ndarray:
    """Equivalent conicity (-) at amplitudes (m) from Delta r (m) sampled on y_grid (m, increasing, covering
    +-max amplitude): first-harmonic slope of Delta r / 2 (module docstring, EN 15302 linearization)."""
    y_grid = np.asarray(y_grid, float)
    delta_r = np.asarray(delta_r, float)
    amps = np.atleast_1d(np.asarray(amplitudes, float))
    if np.any(amps <= 0) or np.any(amps > max(-y_grid[0], y_grid[-1]) + 1e-12):
        raise ConfigError("equivalent_conicity: amplitudes must be > 0 and inside the tabulated y range.")
    x, w = np.polynomial.legendre.leggauss(256)
    th = math.pi * (x + 1.0)            # [0, 2 pi]
    w = w * math.pi
    out = np.empty(len(amps))
    for i, A in enumerate(amps):
        f = 0.5 * np.interp(A * np.sin(th), y_grid, delta_r)
        out[i] = np.sum(w * f * np.sin(th)) / (math.pi * A)
    return out

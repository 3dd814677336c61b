"""Contact geometry functions of a wheelset on a straight rail pair, and the equivalent conicity.

For each lateral displacement ``y`` (m, wheelset to the left positive) and yaw ``psi`` (rad) the wheelset's height
``z`` and roll ``phi`` are solved so that *both* wheels just touch their rails (rigid contact: the largest
penetration of each wheel's valid candidate points is zero; 2x2 Newton with finite differences). At that pose the
table reports, per side, the contact point on the wheel (``u_wheel``, from the tape circle, field side positive) and
on the rail (``u_rail``, from the crown, field side positive), the contact angle, the rolling radius, and
``delta_r = r_left - r_right`` with the wheelset roll. A second point of a wheel is reported when its gap is below
``two_point_gap`` (m).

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

from track_fe.strict import ConfigError

from . import _kernels as K
from .wheelset import WheelsetContactModel, geometry_search

__all__ = ["ContactGeometryRow", "solve_pose", "contact_table", "equivalent_conicity", "straight_track",
           "gauge_point_offset"]


def straight_track(model: WheelsetContactModel, gauge: float, inclination: str | float, length: float = 20.0):
    """A straight ``track_fe.geometry.TrackGeometry`` with gauge ``gauge`` (m) measured as EN 13848-1 and the
    Manchester benchmark do: 14 mm below the top of the laid (inclined) rails, horizontally in the track plane, the
    gauge point taken from the model's own rail profile at that inclination (:func:`gauge_point_offset`)."""
    from track_fe.geometry import TrackGeometry
    from track_fe.segments import parse_inclination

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
    (index 0 left, 1 right): u_wheel, u_rail (m), angle (rad), radius (m), flange (bool, the flange set holds the
    point), two_point (bool); delta_r (m) = radius[0] - radius[1]."""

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


def _rot(psi: float, phi: float) -> np.ndarray:
    cz, sz = math.cos(psi), math.sin(psi)
    cx, sx = math.cos(phi), math.sin(phi)
    Rz = np.array([[cz, -sz, 0.0], [sz, cz, 0.0], [0.0, 0.0, 1.0]])
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    return Rz @ Rx


def _side_pen(model, geometry, s0, y, psi, z, phi):
    p = np.array([[s0, y, z]])
    out, _, _, _, _ = geometry_search(model, geometry, p, _rot(psi, phi)[None], np.array([s0]))
    o = out[0]
    ok = o[..., K.O_OK] > 0.5
    pen = np.where(ok, o[..., K.O_PEN], -np.inf)
    return pen.max(axis=1), o, ok


def solve_pose(model: WheelsetContactModel, geometry, y: float, psi: float = 0.0, s0: float = 10.0,
               tol: float = 1e-9):
    """Height z (m) and roll phi (rad) with both wheels just touching; returns (z, phi, out, ok) where out/ok are
    the search results (2 sides x 2 sets) at that pose. Damped 2x2 Newton (finite differences; a step that loses
    a wheel's contact points is halved). Raises ConfigError if a wheel never meets its rail."""
    heads = [geometry.rail(k, np.array([s0])).r_head_W[0] for k in (0, 1)]
    zc = 0.5 * (heads[0][2] + heads[1][2])
    half = 0.5 * abs(heads[0][1] - heads[1][1])
    z, phi = zc + model.r0, 0.0
    pen, o, ok = _side_pen(model, geometry, s0, y, psi, z, phi)
    for _ in range(30):   # start from a pose where both wheels have a contact candidate
        if np.all(np.isfinite(pen)):
            break
        z -= 5e-4
        pen, o, ok = _side_pen(model, geometry, s0, y, psi, z, phi)
    if not np.all(np.isfinite(pen)):
        raise ConfigError(
            f"at lateral displacement y = {y * 1e3:.2f} mm the wheel on side {int(np.argmin(np.isfinite(pen)))} "
            "never meets its rail: check gauge, flange_back_spacing and the profiles' lateral origins.")
    for _ in range(60):
        if np.max(np.abs(pen)) < tol:
            return z, phi, o, ok
        h = 1e-6
        J = np.empty((2, 2))
        J[:, 0] = (_side_pen(model, geometry, s0, y, psi, z - h, phi)[0] - pen) / -h
        J[:, 1] = (_side_pen(model, geometry, s0, y, psi, z, phi - h / half)[0] - pen) / (-h / half)
        if not np.all(np.isfinite(J)):
            raise ConfigError(f"contact pose at y = {y * 1e3:.2f} mm: a wheel loses its contact point under a "
                              "1 um perturbation (profiles that barely meet?).")
        step = np.linalg.solve(J, -pen)
        step = np.clip(step, -0.002, 0.002)
        for _ in range(12):
            p2, o2, ok2 = _side_pen(model, geometry, s0, y, psi, z + step[0], phi + step[1])
            if np.all(np.isfinite(p2)) and np.max(np.abs(p2)) < max(np.max(np.abs(pen)), tol) * 1.5:
                break
            step = 0.5 * step
        z, phi = z + float(step[0]), phi + float(step[1])
        pen, o, ok = p2, o2, ok2
    raise ConfigError(f"contact pose at y = {y * 1e3:.2f} mm did not converge (profiles that never meet?).")


def contact_table(model: WheelsetContactModel, geometry, ys, psi: float = 0.0, s0: float = 10.0,
                  two_point_gap: float = 1e-5) -> list[ContactGeometryRow]:
    """Contact geometry rows for lateral displacements ys (m) at yaw psi (rad); see the module docstring."""
    rows = []
    zc = 0.5 * sum(geometry.rail(k, np.array([s0])).r_head_W[0, 2] for k in (0, 1))
    for y in np.atleast_1d(np.asarray(ys, float)):
        z, phi, o, ok = solve_pose(model, geometry, float(y), psi, s0)
        vals = {k: [] for k in ("u_wheel", "u_rail", "angle", "radius", "flange", "two")}
        for side in range(2):
            pen = np.where(ok[side], o[side, :, K.O_PEN], -np.inf)
            same = ok[side].all() and abs(o[side, 0, K.O_YW] - o[side, 1, K.O_YW]) < 1e-3
            k = int(np.argmax(pen))
            if same:
                k = 0
            other = 1 - k
            vals["u_wheel"].append(float(o[side, k, K.O_YW]))
            vals["u_rail"].append(float(o[side, k, K.O_YR]))
            vals["angle"].append(float(o[side, k, K.O_ANGLE]))
            vals["radius"].append(float(o[side, k, K.O_RHO]))
            vals["flange"].append(bool(k == 1))
            vals["two"].append(bool(not same and np.isfinite(pen[other]) and pen[other] > -two_point_gap))
        rows.append(ContactGeometryRow(float(y), float(psi), float(z - zc), float(phi), tuple(vals["u_wheel"]),
                                       tuple(vals["u_rail"]), tuple(vals["angle"]), tuple(vals["radius"]),
                                       tuple(vals["flange"]), tuple(vals["two"]),
                                       vals["radius"][0] - vals["radius"][1]))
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

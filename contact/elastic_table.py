"""The elastic patches of a wheelset at a given vertical wheel load (the Manchester contact benchmark's setting).

The Manchester contact benchmark reports the contact of a wheelset
carrying a vertical load on each wheel (10 kN); the conformal (semi-Hertzian) model of :mod:`contact.conformal`
gives the patches of that elastic contact. From the rigid pose both wheels are lowered (the wheelset's height and
roll) until the vertical (track-normal) component of each wheel's patch normal forces equals the wheel load: two
1-D root finds, one per wheel lowering w_k, coupled only through the wheelset's roll (Gauss-Seidel over the
wheels, bracketed root finds, until |Q_k - W| < 1e-4 W). The wheelset does not roll (no creepage, no
tangential forces). Per patch (up to :data:`contact._kernels.NPATCH` per wheel): its load centre on the wheel and on
the rail, its contact angle (axle and track frames), its normal load N (N) and vertical load (N).
The rigid poses they start from: :func:`contact.geometry_table.contact_table`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from railcore.strict import ConfigError

from . import _kernels as K
from .geometry_table import APPROACH_STRIPS, MAX_DROP, wheelset_rotation
from .wheelset import WheelsetContactModel

__all__ = ["ElasticPatch", "ElasticRow", "elastic_patches"]


@dataclass(frozen=True)
class ElasticPatch:
    """One elastic patch of the conformal model: u_wheel, u_rail (m, load centre on the wheel and on the rail, same
    coordinates as :class:`contact.geometry_table.ContactGeometryRow`), angle (rad, contact angle relative to the
    axle: in the wheelset frame), angle_track (rad, relative to the track plane), N (N) normal load, Q (N) its
    vertical load (component of the normal force along the track normal), a, b (m) semi-axes of its equivalent
    ellipse (a rolling direction)."""

    u_wheel: float
    u_rail: float
    angle: float
    angle_track: float
    N: float
    Q: float
    a: float
    b: float


@dataclass(frozen=True)
class ElasticRow:
    """The elastic contact at one (y, psi) (m, rad) under the vertical wheel load ``wheel_load`` (N) on each wheel:
    z (m) wheelset centre height over the rail heads' mean and phi (rad) roll at that load; Q (N) the vertical
    load reached per side (0 left, 1 right); patches per side, sorted by decreasing normal load (at most
    :data:`contact._kernels.NPATCH` each)."""

    y: float
    psi: float
    wheel_load: float
    z: float
    phi: float
    Q: tuple[float, float]
    patches: tuple[tuple[ElasticPatch, ...], tuple[ElasticPatch, ...]]


def _conformal_model(model: WheelsetContactModel) -> WheelsetContactModel:
    """The model's profiles with the conformal normal model; its coarse pass looks at every coarse gap below 2 mm
    (the default window_gap of 0.1 mm misses a yawed flange contact whose gap dips between two coarse samples:
    at yaw 0.024 rad, y = 6.5 mm the left wheel had no patch at all)."""
    cfg = model.config
    if cfg.normal_model == "conformal" and cfg.conformal.window_gap >= APPROACH_STRIPS.window_gap:
        return model
    return WheelsetContactModel.from_config(replace(cfg, normal_model="conformal", conformal=replace(
        cfg.conformal, window_gap=max(cfg.conformal.window_gap, APPROACH_STRIPS.window_gap))))


def _elastic_eval(mc, geometry, s0, y, psi, z, phi, A_T):
    """The conformal model at the pose (no rolling): the batch and the vertical load per side (N)."""
    from .wheelset import evaluate_arrays

    p = np.array([[s0, y, z]])
    A = wheelset_rotation(psi, phi)[None]
    zero = np.zeros((1, 3))
    batch, _ = evaluate_arrays(mc, geometry, p, A, zero, zero, np.array([s0]))
    ns = K.NPATCH
    up = batch.f_normal_W[0] @ A_T[:, 2]
    act = batch.active[0]
    Q = np.array([float(np.sum(np.where(act[k * ns:(k + 1) * ns], up[k * ns:(k + 1) * ns], 0.0))) for k in (0, 1)])
    return batch, Q


def elastic_patches(model: WheelsetContactModel, geometry, rows, wheel_load: float = 10e3, s0: float = 10.0,
                    rtol: float = 1e-4) -> list[ElasticRow]:
    """The elastic patches of the conformal model (:mod:`contact.conformal`) at the rigid poses ``rows``
    (:func:`contact.geometry_table.contact_table`, same geometry and s0 (m)) with the vertical load ``wheel_load``
    (N) on each wheel.

    Both wheels are lowered from the rigid pose by w_0, w_1 (m): z = z_rigid - (w_0 + w_1)/2, phi = phi_rigid -
    (w_0 - w_1)/(2 e) (e half the lateral distance of the rail heads); Q_k, the track-normal component of side k's
    patch normal forces, grows with w_k: Gauss-Seidel over the two wheels, each a bracketed root find of
    Q_k(w_k) = W (scipy brentq on [0, w_hi], w_hi doubled until Q_k >= W), until |Q_k - W| < rtol W on both sides.
    ``model``: any model of the profiles (a
    conformal copy is made when its normal_model is not "conformal")."""
    from scipy.optimize import brentq

    if not (math.isfinite(wheel_load) and wheel_load > 0):
        raise ConfigError(f"wheel_load = {wheel_load!r} N must be finite and > 0.")
    mc = _conformal_model(model)
    heads = [geometry.rail(k, np.array([s0])).r_head_W[0] for k in (0, 1)]
    zc = 0.5 * (heads[0][2] + heads[1][2])
    half = 0.5 * abs(heads[0][1] - heads[1][1])
    _, A_T = geometry.centreline(np.array([s0]))
    A_T = A_T[0]
    ns = K.NPATCH
    out = []
    for r in rows:
        w = np.zeros(2)

        def at(w_, r=r):
            z_ = r.z + zc - 0.5 * (w_[0] + w_[1])
            phi_ = r.phi - (w_[0] - w_[1]) / (2 * half)
            return z_, phi_, *_elastic_eval(mc, geometry, s0, r.y, r.psi, z_, phi_, A_T)

        for _ in range(40):   # Gauss-Seidel over the two wheels, each a bracketed 1-D root find
            for k in (0, 1):
                def f(wk, k=k, w=w, at=at):
                    w2 = w.copy()
                    w2[k] = wk
                    return at(w2)[3][k] - wheel_load
                hi = max(2.0 * w[k], 1e-4)
                while f(hi) < 0.0 and hi < MAX_DROP:
                    hi *= 2.0
                w[k] = brentq(f, 0.0, hi, xtol=1e-13, rtol=1e-12) if f(hi) >= 0.0 else hi
            z, phi, batch, Q = at(w)
            if np.all(np.abs(Q - wheel_load) < rtol * wheel_load):
                break
        else:
            raise ConfigError(f"elastic contact at y = {r.y * 1e3:.2f} mm: the wheel loads {Q} N did not reach "
                              f"{wheel_load:g} N (profiles that barely meet?).")
        sides = []
        for k, sig in ((0, 1.0), (1, -1.0)):
            pats = []
            for j in range(k * ns, (k + 1) * ns):
                if not batch.active[0, j]:
                    continue
                n = batch.A_contact_W[0, j][:, 2]
                tr = math.atan2(-sig * float(n @ A_T[:, 1]), float(n @ A_T[:, 2]))
                pats.append(ElasticPatch(float(batch.u_wheel[0, j]), float(batch.u_rail[0, j]),
                                         float(batch.contact_angle[0, j]), tr, float(batch.N[0, j]),
                                         float(batch.f_normal_W[0, j] @ A_T[:, 2]), float(batch.a[0, j]),
                                         float(batch.b[0, j])))
            sides.append(tuple(sorted(pats, key=lambda p_: -p_.N)))
        out.append(ElasticRow(r.y, r.psi, float(wheel_load), float(z - zc), float(phi), (float(Q[0]), float(Q[1])),
                              (sides[0], sides[1])))
    return out

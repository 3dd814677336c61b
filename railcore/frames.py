"""The frames of railcosim and the suffix each array name carries (``p_contact_W``, ``A_rail_W``, ``v_rel_C``).

One table for every package (also in ``docs/interfaces.md``, "Units and frames"). Orientation matrices are named
``A_<frame>_W``: a 3x3 whose columns are the frame's axes expressed in W, so ``x_W = A_<frame>_W @ x_<frame>``.
Positions are in m, velocities in m/s, angles in rad.

========  =====================================  ===========================================================
suffix    frame                                  axes
========  =====================================  ===========================================================
``_W``    world (inertial)                       x, y horizontal, z up, right-handed
``_T``    track centreline at arc length s (m)   xi_c forward (tangent), eta_c to the LEFT, zeta_c up;
                                                 includes the cant roll phi = asin(h / D) about xi_c (eq 11)
``_R``    rail of ``side`` (0 left, 1 right)     the track frame rolled by the rail inclination (rail top
                                                 turned towards the track centre); profile coordinates
                                                 (y_p, z_p) live in it, origin at the crown
``_S``    wheelset                               origin at the wheelset centre, x forward, y along the axle
                                                 to the left, z up
``_C``    contact point                          t1 longitudinal (rolling direction), t2 lateral, n normal
                                                 pointing from the rail into the wheel
========  =====================================  ===========================================================

No frame transformation helper is shared between packages today: the compiled kernels keep their own small
cross products and rotations in the module numba compiles (its on-disk cache needs the callees there), and the
track geometry (``track_fe.geometry.track_geometry.TrackGeometry``) hands out the orientation matrices themselves.
"""

from __future__ import annotations

__all__ = ["FRAMES"]

#: suffix -> (name, axes) of every frame, the table above as data (for messages and docs)
FRAMES: dict[str, tuple[str, str]] = {
    "W": ("world", "x, y horizontal, z up, right-handed"),
    "T": ("track centreline", "xi_c forward (tangent), eta_c to the left, zeta_c up; with the cant roll"),
    "R": ("rail", "the track frame rolled by the rail inclination; profile coordinates (y_p, z_p)"),
    "S": ("wheelset", "origin at the wheelset centre, x forward, y along the axle to the left, z up"),
    "C": ("contact point", "t1 longitudinal, t2 lateral, n normal from the rail into the wheel"),
}

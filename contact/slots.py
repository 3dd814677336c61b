"""Record layout of the wheel-rail contact results: a fixed number of contact-patch slots per wheel.

Every normal-contact model writes its results into the same layout, so that every consumer (vehicle records, the
co-simulation wire format, the MCAP logs, the track loads of equations 20-22, the figures) reads one shape:

* ``NPATCH`` patches per wheel (a fixed maximum; a slot without a patch is inactive and carries zeros, never NaN);
* ``NSLOT = 2 * NPATCH`` slots per wheelset; slot ``k`` is on side ``k // NPATCH`` (0 left, 1 right) and holds
  patch ``k % NPATCH`` of that wheel (:data:`SLOT_SIDE`, :data:`SLOT_PATCH`, :func:`slot_index`).

The rigid-point Hertz model (``contact.wheelset``) has two candidate points per wheel, one from the tread set of
the wheel profile and one from the flange set: patch 0 holds the tread-set point, patch 1 the flange-set point and
patch 2 stays inactive.

What counts as a flange contact is a property of the patch, not of its slot: :data:`FLANGE_ANGLE` (rad). A patch
whose contact angle (of its normal in the axle's lateral plane, positive towards the track centre, i.e. the
flange side) exceeds it is classified as flange contact. For the Hertz model this is the same as "the flange-set
point is active" on the case-study track (UIC60 inclined 1:20): along the quasi-static lateral sweep of
``railcosim contact-table --inclination 1/20`` (0-6.6 mm in 0.05 mm steps, S1002, gauge 1435 mm) the tread-set
points stay below 0.017 rad and the flange-set points start at 0.39 rad. On rails inclined 1:40 (the Manchester
benchmark) it is not: the tread-set points reach 0.127 rad, and the flange-set points at 4.95-5.65 mm lateral
displacement lie in the S1002 throat at 0.29-0.35 rad and count as tread contact under this rule (a threshold
of ~0.2 rad would separate the two sets there too).

This module is light (numpy only) so that ``contact`` can export the layout without loading its kernels.
"""

from __future__ import annotations

import numpy as np

__all__ = ["NPATCH", "NSLOT", "SLOT_SIDE", "SLOT_PATCH", "FLANGE_ANGLE", "slot_index", "slot_name", "slot_names"]

#: contact patches per wheel (a fixed maximum; unused slots are inactive)
NPATCH = 3
#: contact slots per wheelset: 2 wheels x NPATCH patches
NSLOT = 2 * NPATCH
#: side of every slot of a wheelset (NSLOT,): 0 left, 1 right
SLOT_SIDE = np.repeat(np.arange(2), NPATCH)
#: patch index of every slot of a wheelset (NSLOT,)
SLOT_PATCH = np.tile(np.arange(NPATCH), 2)
#: contact angle (rad) above which a patch counts as flange contact (module docstring)
FLANGE_ANGLE = 0.35

SLOT_SIDE.flags.writeable = False
SLOT_PATCH.flags.writeable = False


def slot_index(side: int, patch: int) -> int:
    """Slot of patch ``patch`` (0 .. NPATCH-1) of the wheel on ``side`` (0 left, 1 right) within a wheelset."""
    if side not in (0, 1) or not 0 <= patch < NPATCH:
        raise ValueError(f"slot_index: side must be 0 or 1 and patch in 0..{NPATCH - 1}, got {side}, {patch}")
    return NPATCH * int(side) + int(patch)


def slot_name(k: int) -> str:
    """Human-readable name of slot ``k`` of a wheelset, e.g. ``"left patch 0"``."""
    if not 0 <= k < NSLOT:
        raise ValueError(f"slot_name: slot must be in 0..{NSLOT - 1}, got {k}")
    return f"{('left', 'right')[k // NPATCH]} patch {k % NPATCH}"


def slot_names() -> tuple[str, ...]:
    """Names of the NSLOT slots of a wheelset, in slot order."""
    return tuple(slot_name(k) for k in range(NSLOT))

"""railcosim contact package: wheel-rail profiles, contact search (paper eqs 14-15), Hertz normal force (eq 16),
creepages and Polach tangential forces (eqs 17-18), and the per-wheelset pipeline.

Entry points (import from the submodules; this package import stays light):

* :mod:`contact.profiles`  -- ``load_wheel_profile``, ``load_rail_profile``, ``s1002_analytic``,
  ``rail_top_and_gauge_point``
* :mod:`contact.wheelset`  -- ``ContactConfig``, ``WheelsetContactModel``, ``WheelsetKinematics``,
  ``evaluate_wheelset``,
  ``evaluate_many`` / ``evaluate_arrays`` (the vehicle's API), ``ContactWarm``; the results ``ContactPoint``,
  ``WheelsetContact``, ``ContactBatch`` (defined in :mod:`contact.results`)
* :mod:`contact.geometry_table` -- contact geometry functions and equivalent conicity (``railcosim contact-table``)
* :mod:`contact.elastic_table` -- the elastic patches at a given wheel load (``railcosim contact-table --wheel-load``)
* :mod:`contact.slots` -- the record layout every model writes (re-exported here and from ``contact.wheelset``):
  ``NPATCH`` patches per wheel, ``NSLOT = 2 * NPATCH`` slots per wheelset (slot k: side ``k // NPATCH``, patch
  ``k % NPATCH``), ``SLOT_SIDE``, ``SLOT_PATCH``, ``slot_index``, ``slot_name``, ``FLANGE_ANGLE``

Never imports exudyn or zenoh. numba (``railcosim[fast]``) compiles the search and force kernels when installed
(the first use compiles them, then numba's disk cache serves them); ``RAILCOSIM_NUMBA=0`` forces the
pure-Python/numpy path (same results, much slower; ``benchmarks/bench_contact.py`` prints both).
"""

from .slots import FLANGE_ANGLE, NPATCH, NSLOT, SLOT_PATCH, SLOT_SIDE, slot_index, slot_name, slot_names

__all__ = ["NPATCH", "NSLOT", "SLOT_SIDE", "SLOT_PATCH", "FLANGE_ANGLE", "slot_index", "slot_name", "slot_names"]

"""Room 5, dynamics: time integration of ``M a + C v + K u = f`` under a nodal load ``f``.

:mod:`~track_fe.dynamics.newmark` (full-length trapezoidal rule), :mod:`~track_fe.dynamics.active_region` (the
moving active region, with :mod:`~track_fe.dynamics.condensation` of the quiescent track),
:mod:`~track_fe.dynamics.region_io` (the nodal load :class:`SparseLoad`, the region state and the rail readers
of equation 10), :mod:`~track_fe.dynamics.contact_damping` (implicit contact dampers inside the step) and
:mod:`~track_fe.dynamics.integration` (the ``[track.integration]`` option choosing one). The ``_*_nb`` modules
are the optional numba twins. Uses elements, mesh and model; knows nodal loads only, not contact points.
"""

"""Room 3, mesh (paper section 2.3, equations 1-9, Figures 4-5, Tables 2-3): the FE mesh of a track.

:mod:`~track_fe.mesh.structure` (the typed ``[track]`` structure: beam and spring properties, sleeper
dimensions, discretization, absorbing boundaries) and :mod:`~track_fe.mesh.track_mesh` (:func:`build_mesh`: a
:class:`TrackGeometry` plus a structure -> :class:`TrackMesh` of nodes, beams and springs). Uses geometry and
elements.
"""

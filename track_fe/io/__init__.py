"""Room 7, io: files and pictures of the track, no solving.

:mod:`~track_fe.io.export` (VTK ``.vtu``/``.pvd``, NPZ and PNG of a mesh and of rail displacement series),
:mod:`~track_fe.io.rail_displacements` (the observation-point table columns and figure of every track run) and
:mod:`~track_fe.io.geometry_plots` (PNGs of the design geometry, rail cross-section and irregularities).
matplotlib and meshio are imported inside the functions (heavy, only needed when a file is written).
"""

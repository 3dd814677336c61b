"""Room 4, model (paper equation 19): the global sparse M, C, K of a mesh and the linear algebra on them.

:mod:`~track_fe.model.assembly` (:func:`build_model` -> :class:`TrackModel`: matrices, DOF numbering, rail
element lookup), :mod:`~track_fe.model.solvers` (sparse SPD factorization backends) and
:mod:`~track_fe.model.modal` (lowest eigenpairs). Uses elements and mesh.
"""

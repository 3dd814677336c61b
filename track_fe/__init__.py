"""track_fe: automatic 3D finite-element railway track models (paper section 2) and their time integration.

Imports neither exudyn nor zenoh. Units are SI throughout (m, s, N, rad, kg).
World frame W: x, y horizontal, z up (right-handed). Track frame T at arc length s: xi forward (tangent),
eta to the left, zeta up, including the cant roll about xi. Rail frames L/R add the rail inclination.

The sub-packages ("rooms") follow the data flow; each imports only itself and the rooms before it
(``tests/test_import_flow.py`` checks it)::

    geometry   design track and rails, irregularities (section 2.1)     TrackGeometry
    elements   beam / spring-damper matrices, shape functions (2.2)     pure functions
    mesh       structure (Tables 2-3) and the FE mesh (2.3)             TrackStructure -> TrackMesh
    model      global M, C, K (eq 19), factorizations, modes            TrackModel
    dynamics   Newmark, moving active region, contact dampers           SparseLoad -> states
    loads      contact loads -> nodal loads (eqs 20-22), rail states    RailLoads -> TrackSimulation
    io         VTK / NPZ / PNG files of meshes, geometry, rail series
    analyses   the track-only runs: simplified (3.1), recorded (3.2-3.3)

Front modules, which import the rooms and are imported by none: :mod:`track_fe.config` (the ``[track]`` table
as one :class:`~track_fe.config.TrackConfig`), :mod:`track_fe.interface` (the track as ``contact`` and
``vehicle_mbs`` see it) and the command line (:mod:`track_fe.cli`, :mod:`track_fe.geometry_cli`).
"""

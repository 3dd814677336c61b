"""Room 6, loads (paper section 3.3, equations 20-22 and 10-11): the track under contact loads.

:mod:`~track_fe.loads.rail_loads` (:class:`RailLoads`, the contact loads at one time: the track's input),
:mod:`~track_fe.loads.transfer` (contact forces -> rail centroid -> nodal loads, equations 20-22, and the rail
state under a wheel, equations 10-11), :mod:`~track_fe.loads.load_history` (a recorded history of
:class:`RailLoads`) and :mod:`~track_fe.loads.simulation` (:class:`TrackSimulation`: geometry, mesh, model and
integrator built once, stepped under :class:`RailLoads`). Uses every room before it.
"""

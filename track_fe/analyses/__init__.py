"""Room 8, analyses (paper sections 3.1-3.3): the track-only runs, end to end, with their output files.

:mod:`~track_fe.analyses.simplified` (EN 1991-2 moving wheel loads, equations 12-13, 21) and
:mod:`~track_fe.analyses.recorded` (a recorded :class:`LoadHistory`: the realistic loading); their CSV, PNG,
JSON and VTK files are written by :mod:`~track_fe.analyses.simplified_outputs` and
:mod:`~track_fe.analyses.recorded_outputs`. Uses every room before it.
"""

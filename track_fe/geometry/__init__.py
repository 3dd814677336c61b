"""Room 1, geometry (paper section 2.1, Table 1, Figures 1-3, equation 11): the design track and its rails.

:mod:`~track_fe.geometry.segments` (the design input), :mod:`~track_fe.geometry.rail_section` (gauge point and
centroid depth of the rail), :mod:`~track_fe.geometry.track_geometry` (:class:`TrackGeometry`: centreline and
rails in W, with its pure kernels in :mod:`~track_fe.geometry.kernels` and single-point path in
:mod:`~track_fe.geometry.fast`), :mod:`~track_fe.geometry.irregularities` and :mod:`~track_fe.geometry.psd`
(irregularity tables and spectra), :mod:`~track_fe.geometry.table1` (the paper's Table 1) and
:mod:`~track_fe.geometry.centroid_table` (rail centroids for the moment arms of equation 20). Shipped geometry
files in ``data/``. Imports only :mod:`railcore`.
"""

"""railcosim vehicle_mbs: the two-bogie passenger car in exudyn running on the track (exudyn only here).

Entry points (import from the submodules; this package import stays light):

* :mod:`vehicle_mbs.config` -- ``load_vehicle_config(path_or_name, overrides)`` -> ``VehicleConfig`` ([vehicle],
  [run], [solver], [contact]); shipped files ``vehicle_mbs/data/manchester_passenger.toml`` (1435 mm,
  flange-back 1360 mm) and ``manchester_passenger_iberian.toml`` (1668 mm, flange-back 1592 mm);
  ``validate_against_track(config, geometry)``.
* :mod:`vehicle_mbs.simulation` -- ``VehicleSimulation(config, geometry, track_mode=None, wheel_rail=None)`` with
  ``settle()``, ``advance(t_end, on_step=None)`` (macro-step friendly, raises ``Derailment``), ``checkpoint()`` /
  ``restore(cp)``, ``current_rail_loads()`` (``RailLoad`` per active contact point, force ON THE RAIL),
  ``results()`` (record arrays), ``last`` (``StepOutput`` of the latest record: the means over its recording interval),
  ``t`` (run time, s).
* :mod:`vehicle_mbs.track` -- ``RigidTrack(geometry)``, ``FlexibleTrack(geometry, provider)`` with
  ``provider.rail_state(side, s_rail, t)``, ``PrescribedRailMotion(func)``, ``RailState``.
* :mod:`vehicle_mbs.outputs` -- ``StepOutput``, ``RailLoad``, record dtypes (bodies, wheels Q/Y/YQ/s_rail, points).
* :mod:`vehicle_mbs.run` -- ``run_rigid(config, geometry, t_end=None, s_end=None, out=DIR, progress=True)``,
  ``load_case(vehicle_or_scenario_toml)``; ``railcosim vehicle`` (:mod:`vehicle_mbs.cli`).
* :mod:`vehicle_mbs.free_wheelset` -- one free wheelset on the track (Klingel verification).
"""

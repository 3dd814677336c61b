"""A run's outputs as the arrays :mod:`scenarios.assessment` assesses (wheel signals, rail displacements).

Sources, per analysis folder of :func:`scenarios.runner.run_scenario` (or ``vehicle/`` of a sweep point):

* ``vehicle/wheel_signals.npz`` and ``realistic/extract/wheel_signals.npz``: Q, Y, Y/Q of the 8 wheels
  (:data:`vehicle_mbs.outputs.WHEEL_DTYPE`) and the wheelsets' arc lengths at every recorded vehicle step;
* ``coupled/cosim.mcap``: the same from its ``/vehicle/state`` messages (every ``[cosim] log_every`` macro steps);
* ``simplified|realistic/wheel_displacements.csv.gz`` and ``displacements.csv.gz`` (track_fe.analyses.recorded): the
  rail displacements under the wheels and at the observation points; ``summary.json``: the peak pad and ballast forces;
  ``coupled/cosim.mcap`` ``/track/observation``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from railcore.safe_files import replacing

__all__ = [
    "WheelSignals",
    "load_wheel_signals",
    "save_wheel_signals",
    "track_displacements",
    "wheel_signals_from_log",
    "wheel_signals_from_results",
]


@dataclass(frozen=True)
class WheelSignals:
    """Per recorded vehicle step: ``t (n,)`` s, ``s_ws (n,4)`` m wheelset centreline arc lengths, ``Q, Y, YQ
    (n,8)`` N, N, - per wheel ``2 * wheelset + side`` (conventions of :mod:`vehicle_mbs.outputs`)."""

    t: np.ndarray
    s_ws: np.ndarray
    Q: np.ndarray
    Y: np.ndarray
    YQ: np.ndarray


def wheel_signals_from_results(results: dict) -> WheelSignals:
    """From ``VehicleSimulation.results()`` (bodies (n,7) BODY_DTYPE, wheels (n,8) WHEEL_DTYPE)."""
    from vehicle_mbs.model import BODY_NAMES

    ws = [BODY_NAMES.index(f"wheelset_{k}") for k in range(1, 5)]
    w = results["wheels"]
    return WheelSignals(np.asarray(results["t"], float), np.asarray(results["bodies"]["s"][:, ws], float),
                        np.asarray(w["Q"], float), np.asarray(w["Y"], float), np.asarray(w["YQ"], float))


def save_wheel_signals(path, sig: WheelSignals) -> Path:
    """``sig`` into the compressed NPZ ``path``: times and arc lengths in float64, Q, Y, Y/Q in float32 (relative
    6e-8, against the assessment's limits and 2 m sliding means; half the file)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with replacing(path) as tmp:  # never through a symbolic link, never half-written
        np.savez_compressed(tmp, t=sig.t, s_ws=sig.s_ws, Q=np.asarray(sig.Q, np.float32),
                            Y=np.asarray(sig.Y, np.float32), YQ=np.asarray(sig.YQ, np.float32))
    return path


def load_wheel_signals(path) -> WheelSignals:
    """What :func:`save_wheel_signals` wrote, every array as float64."""
    with np.load(path) as z:
        return WheelSignals(*(np.asarray(z[k], float) for k in ("t", "s_ws", "Q", "Y", "YQ")))


def wheel_signals_from_log(path) -> WheelSignals:
    """From the ``/vehicle/state`` messages of a coupled run's MCAP log (body arc lengths ``s (7,)``, wheel
    ``Q, Y, YQ (8,)``, record time ``t_record``)."""
    from cosim.logread import read_log
    from vehicle_mbs.model import BODY_NAMES

    ws = [BODY_NAMES.index(f"wheelset_{k}") for k in range(1, 5)]
    msgs = read_log(path, topics={"/vehicle/state"}).topic("/vehicle/state")
    msgs = [m for m in msgs if "Q" in m]
    if not msgs:
        raise ValueError(f"{path}: no /vehicle/state messages with wheel loads")

    def col(name):
        return np.array([np.asarray(m[name], float) for m in msgs])

    t = np.array([float(np.ravel(m["t_record"])[0]) for m in msgs])
    return WheelSignals(t, col("s")[:, ws], col("Q"), col("Y"), col("YQ"))


def _csv(path: Path) -> tuple[list[str], np.ndarray]:
    from railcore.tables import read_table

    return read_table(path)


def track_displacements(folder) -> dict[str, np.ndarray | None]:
    """Rail displacements (m) of a track run folder: ``wheel_vertical, wheel_lateral (r, w)`` under the wheels
    (NaN where a wheel is unloaded), ``obs_vertical, obs_lateral (r, 2p)`` at the observation points (both
    rails); ``spring_peaks`` the pad and ballast force peaks of ``summary.json`` (N); None for what the folder
    does not have."""
    folder = Path(folder)
    out: dict = dict.fromkeys(("wheel_vertical", "wheel_lateral", "obs_vertical", "obs_lateral", "spring_peaks"))
    summary = folder / "summary.json"
    if summary.is_file():
        import json

        out["spring_peaks"] = json.loads(summary.read_text()).get("peak_spring_force_N")
    from railcore.tables import find_table

    wd, od = find_table(folder, "wheel_displacements"), find_table(folder, "displacements")
    if wd is not None:
        cols, data = _csv(wd)
        for what in ("vertical", "lateral"):
            idx = [i for i, c in enumerate(cols) if c.startswith("wheel") and c.endswith("_" + what)]
            out["wheel_" + what] = data[:, idx]
    if od is not None:
        cols, data = _csv(od)
        for what in ("vertical", "lateral"):
            idx = [i for i, c in enumerate(cols) if f"_{what}_" in c]
            out["obs_" + what] = data[:, idx]
    mcap = folder / "cosim.mcap"
    if out["obs_vertical"] is None and mcap.is_file():
        from cosim.logread import read_log

        msgs = read_log(mcap, topics={"/track/observation"}).topic("/track/observation")
        if msgs:
            out["obs_vertical"] = np.array([np.ravel(m["vertical"]) for m in msgs], float)
            out["obs_lateral"] = np.array([np.ravel(m["lateral"]) for m in msgs], float)
    return out

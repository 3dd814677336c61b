"""Cost of ``[cosim] scene = true`` (cosim.scene: the Foxglove scene written during the run, issue 19; goal < 2 %).

A short vehicle run on the rigid track (``railcosim extract``, the mode that builds the scene in its own process;
the coupled run builds it in its separate logging process) of the quick-start scenario, alternately without and
with the scene (``--pairs`` pairs, scene off first), in the R = 300 m curve where the flange contact is active. Printed
per run: the vehicle's wall time, the logging wall time, the scene's part of it (``wall["scene"]``) and the
scene / vehicle ratio; the pairs also give the ratio of the whole runs (noisy on a shared machine).

Then the offline ``railcosim scene`` of the last log: frames per wall second.

Usage: ``python benchmarks/bench_scene.py [--duration 0.6] [--pairs 2]``
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=0.6, help="simulated seconds per run")
    ap.add_argument("--pairs", type=int, default=2)
    a = ap.parse_args()

    from cosim.adapters import RealCase
    from cosim.config import cosim_section_from_mapping
    from cosim.modes import extract
    from cosim.scene_file import write_scene
    from railcore.strict import load_toml

    doc = load_toml(REPO / "scenarios/suburban-short.toml")
    doc["vehicle"]["run"] = {"s_start": 330.0}
    case = RealCase(doc, str(REPO / "scenarios"), cosim_section_from_mapping(doc["cosim"]))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(2 * a.pairs):
            scene = bool(i % 2)
            c = dataclasses.replace(case, cosim=dataclasses.replace(case.cosim, scene=scene))
            t0 = time.perf_counter()
            r = extract(c, Path(tmp) / f"run{i}", duration=a.duration, progress=False)
            total = time.perf_counter() - t0 - r.wall["build"]
            rows.append((scene, r.wall["vehicle"], r.wall["logging"], r.wall.get("scene", 0.0), total))
            print(f"scene={scene!s:5}  vehicle {r.wall['vehicle']:7.2f} s  logging {r.wall['logging']:6.3f} s  "
                  f"scene {r.wall.get('scene', 0.0):6.3f} s  = "
                  f"{100 * r.wall.get('scene', 0.0) / r.wall['vehicle']:5.2f} "
                  f"% of the vehicle   run (without build) {total:7.2f} s", flush=True)
        for k in range(a.pairs):
            off, on = rows[2 * k], rows[2 * k + 1]
            print(f"pair {k + 1}: run with / without scene = {on[4] / off[4]:.3f} (noisy: other load changes between "
                  f"them); scene's own wall = {100 * on[3] / on[4]:.2f} % of the run")
        log = Path(tmp) / f"run{2 * a.pairs - 2}" / "loads.mcap"
        t0 = time.perf_counter()
        info = write_scene(log, Path(tmp) / "scene.mcap")
        dt = time.perf_counter() - t0
        print(f"offline railcosim scene: {info['frames']} frames in {dt:.2f} s ({info['frames'] / dt:.0f} frames/s, "
              f"incl. reading the log and rebuilding the geometry), {info['bytes']} bytes")


if __name__ == "__main__":
    main()

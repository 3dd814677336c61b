"""``railcosim scene LOG.mcap --out scene.mcap``: the Foxglove scene (:mod:`cosim.scene`) of a finished railcosim
log, written into an MCAP file of its own (the scene topics, the source's metadata and ``scene`` metadata)."""

from __future__ import annotations

from pathlib import Path

from railcore.safe_files import replacing
from railcore.strict import ConfigError

from .log import LogWriter
from .logread import read_log
from .scene import SceneSettings, SceneStream

__all__ = ["write_scene"]

#: the log topics a scene is made from, and their order at equal log time (loads before states)
_TOPIC_ORDER = {"/cosim/loads": 0, "/cosim/rail_state": 1, "/track/observation": 2, "/vehicle/state": 3}


def _log_stream(log):
    """(topic, t, data) of the messages a scene needs, in log-time order (loads before states at equal t)."""
    items = []
    for topic, rank in _TOPIC_ORDER.items():
        for t_ns, msg in log.messages.get(topic, []):
            items.append((t_ns, rank, topic, msg))
    items.sort(key=lambda x: (x[0], x[1]))
    for t_ns, _, topic, msg in items:
        t = msg.get("t") if isinstance(msg, dict) else None  # the exact time the run logged (log time: ns)
        yield topic, float(t) if isinstance(t, (int, float)) else t_ns * 1e-9, msg


def write_scene(log_path, out_path, settings: SceneSettings | None = None, progress: bool = False) -> dict:
    """``railcosim scene``: the scene of the log ``log_path`` into ``out_path`` (MCAP: the scene topics and the
    source's metadata, plus ``scene`` metadata). Returns {"frames", "messages", "bytes", "vehicle_states"}."""
    log = read_log(log_path, topics=set(_TOPIC_ORDER))
    if not log.messages.get("/cosim/loads"):
        raise ConfigError(f"{log_path}: no /cosim/loads messages, nothing to show (is it a railcosim log?).")
    cfg = settings or SceneSettings()
    has_state = bool(log.messages.get("/vehicle/state"))
    stream = SceneStream.from_scenario(log.scenario, cfg, vehicle_states=has_state)
    out = Path(out_path)
    n = 0
    meta = {"scene": {"source": str(Path(log_path).resolve()), "rate_hz": repr(cfg.rate),
                      "rail_scale": repr(cfg.rail_scale), "force_scale_m_per_N": repr(cfg.force_scale),
                      "bodies_from": "/vehicle/state" if has_state else "/cosim/loads",
                      "geometry_from": "scenario metadata"}}
    for k, v in log.metadata.items():
        if k not in ("scenario", "software"):
            meta[k] = v
    out.parent.mkdir(parents=True, exist_ok=True)
    # a failed run never leaves a half-written scene under the name, and it is never written through a link
    with replacing(out) as tmp, LogWriter(tmp, log.scenario, extra_metadata=meta) as w:
        for topic, t, msg in _log_stream(log):
            for tp, tt, m in stream.feed(topic, t, msg):
                if isinstance(m, dict):
                    w.write(tp, tt, m)
                else:
                    w.write_proto(tp, tt, m)
                n += 1
    return {"frames": stream.frames, "messages": n, "bytes": out.stat().st_size, "vehicle_states": has_state}

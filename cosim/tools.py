"""Log tools: :func:`replay` (re-publish a log over zenoh, like a bag player), :class:`ReplayCollector` (its
subscriber side), :func:`inspect` (summary of a log) and :func:`plot` (standard figures)."""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np

from railcore.safe_files import save_figure

from .errors import CosimTimeout
from .logread import completeness_warning, end_record, read_log
from .zenoh_settings import DEFAULT_PORT, ZenohSettings, zenoh_config

__all__ = ["replay", "ReplayCollector", "inspect", "plot", "replay_key"]


def replay_key(settings: ZenohSettings, session: str, topic: str) -> str:
    return f"{settings.key_prefix}/{session}/replay/{topic.strip('/')}"


def replay(log_path, *, rate: float = 1.0, topics: list[str] | None = None, settings: ZenohSettings | None = None,
           session: str = "replay", wait_subscriber: float = 10.0, progress: bool = False) -> int:
    """Publish the messages of ``log_path`` (all topics or ``topics``) on ``<prefix>/<session>/replay/<topic>``
    (payload: the message's JSON), paced by their log (simulated) time divided by ``rate`` (1 = real time,
    10 = ten times faster, 0 = as fast as possible). The replayer listens like the track does (loopback by
    default). Waits up to ``wait_subscriber`` s for a subscriber, then publishes ``.../replay/_end`` with the
    count. Returns the number of messages published."""
    import zenoh

    zs = settings or ZenohSettings(port=DEFAULT_PORT)
    log = read_log(log_path)
    _warn_incomplete(log)
    msgs = sorted(((t, topic, m) for topic, lst in log.messages.items() if topics is None or topic in topics
                   for t, m in lst), key=lambda x: x[0])
    sess = zenoh.open(zenoh_config(zs, "track"))
    try:
        pubs: dict[str, Any] = {}

        def pub(topic: str):
            if topic not in pubs:
                pubs[topic] = sess.declare_publisher(replay_key(zs, session, topic),
                                                     congestion_control=zenoh.CongestionControl.BLOCK,
                                                     reliability=zenoh.Reliability.RELIABLE)
            return pubs[topic]

        end = pub("_end")
        t_wait = time.monotonic() + wait_subscriber
        while not end.matching_status.matching:
            if time.monotonic() > t_wait:
                raise CosimTimeout(f"replay: no subscriber appeared within {wait_subscriber:g} s")
            time.sleep(0.005)
        for topic in {m[1] for m in msgs}:
            p = pub(topic)
            while not p.matching_status.matching and time.monotonic() < t_wait:
                time.sleep(0.005)
        wall0 = time.monotonic()
        t0 = msgs[0][0] if msgs else 0
        for t, topic, m in msgs:
            if rate > 0:
                delay = (t - t0) * 1e-9 / rate - (time.monotonic() - wall0)
                if delay > 0:
                    time.sleep(delay)
            pub(topic).put(json.dumps(m).encode(), encoding=zenoh.Encoding.APPLICATION_JSON)
        end.put(json.dumps({"count": len(msgs)}).encode())
        time.sleep(0.2)  # let the last samples leave before the session closes
        return len(msgs)
    finally:
        sess.close()


class ReplayCollector:
    """Subscribes to a replay (connecting like the vehicle does) and collects the messages per topic."""

    def __init__(self, topics: list[str], settings: ZenohSettings | None = None, session: str = "replay"):
        import zenoh

        self.zs = settings or ZenohSettings(port=DEFAULT_PORT)
        self.messages: dict[str, list[dict]] = {t: [] for t in topics}
        self._done = threading.Event()
        self.count: int | None = None
        self._sess = zenoh.open(zenoh_config(self.zs, "vehicle"))
        self._subs = [self._sess.declare_subscriber(replay_key(self.zs, session, t), self._cb(t)) for t in topics]
        self._subs.append(self._sess.declare_subscriber(replay_key(self.zs, session, "_end"), self._on_end))

    def _cb(self, topic: str):
        def cb(sample) -> None:
            self.messages[topic].append(json.loads(sample.payload.to_bytes()))
        return cb

    def _on_end(self, sample) -> None:
        self.count = json.loads(sample.payload.to_bytes())["count"]
        self._done.set()

    def wait(self, timeout: float = 60.0) -> dict[str, list[dict]]:
        if not self._done.wait(timeout):
            raise CosimTimeout(f"replay did not finish within {timeout:g} s")
        return self.messages

    def close(self) -> None:
        for s in self._subs:
            s.undeclare()
        self._sess.close()


def _warn_incomplete(log) -> None:
    """Tell the user (stderr) that a log is aborted, not closed or truncated, and up to which time it goes."""
    import sys

    text = completeness_warning(log)
    if text:
        print(text, file=sys.stderr)


def inspect(log_path) -> dict:
    """Summary of a log: completeness, metadata, per-topic message counts and time span, coupling statistics
    and the wall-clock split."""
    log = read_log(log_path)
    path = Path(log_path)
    out: dict[str, Any] = {"path": str(path), "bytes": path.stat().st_size, "complete": log.complete,
                           "truncated_at": log.truncated_at, "end": end_record(log),
                           "mode": log.metadata.get("mode", {}), "software": log.metadata.get("software", {}),
                           "topics": {}}
    for topic, lst in sorted(log.messages.items()):
        ts = [t for t, _ in lst]
        out["topics"][topic] = {"messages": len(lst), "t_first_s": min(ts) * 1e-9, "t_last_s": max(ts) * 1e-9}
    cp = log.topic("/cosim/coupling")
    if cp:
        it = np.array([m["iterations"] for m in cp])
        res = [m["residuals"][-1] for m in cp if m["residuals"]]
        out["coupling"] = {"macro_steps": len(cp), "iterations_mean": float(it.mean()), "iterations_max": int(it.max()),
                           "final_residual_max": float(max(res)) if res else None}
    tm = log.topic("/cosim/timing")
    if tm:
        out["wall_s"] = {k: float(sum(m.get(k, 0.0) for m in tm)) for k in ("vehicle", "track", "exchange",
                                                                            "logging")}
    return out


def plot(log_path, out_dir) -> list[Path]:
    """Standard figures of a log into ``out_dir``: ``wheel_forces.png`` (vertical and horizontal force of each
    wheel on the rail vs its rail arc length), ``rail_displacements.png`` (vertical and lateral rail displacement
    vs time at the observation points) and, for coupled runs, ``coupling.png`` (iterations and residuals)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .logread import loads_history

    log = read_log(log_path)
    _warn_incomplete(log)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = []
    if log.topic("/cosim/loads"):
        L = loads_history(log)
        fig, ax = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
        for w in np.unique(L.wheel):
            idx = np.flatnonzero(L.wheel == w)
            fp = np.where(L.active[:, idx, None], L.f_W[:, idx], 0.0)
            f = fp.sum(axis=1)
            # the wheel's position: its active point carrying the largest force; no contact -> gap in the line
            pick = idx[np.argmax(np.linalg.norm(fp, axis=2), axis=1)]
            s = np.where(L.active[:, idx].any(axis=1), L.s_rail[np.arange(L.m), pick], np.nan)
            lab = f"wheel {w // 2 + 1}{'lr'[w % 2]}"
            ax[0].plot(s, -f[:, 2] * 1e-3, lw=0.8, label=lab)
            ax[1].plot(s, np.hypot(f[:, 0], f[:, 1]) * 1e-3 * np.sign(f[:, 1]), lw=0.8, label=lab)
        ax[0].set_ylabel("vertical load on rail (kN)")
        ax[1].set_ylabel("horizontal load, signed by y_W (kN)")
        ax[1].set_xlabel("rail arc length s_rail (m)")
        ax[0].legend(ncol=4, fontsize=7)
        fig.tight_layout()
        files.append(out / "wheel_forces.png")
        save_figure(fig, files[-1], dpi=120)
        plt.close(fig)
    obs = log.topic("/track/observation")
    if obs and "s_obs" in obs[0]:
        t = np.array([m["t"] for m in obs])
        fig, ax = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
        for name in ("left", "right"):
            u = np.array([m[f"u_W_{name}"] for m in obs])  # (k, n_obs, 3)
            for j, s in enumerate(obs[0]["s_obs"]):
                ax[0].plot(t, u[:, j, 2] * 1e3, lw=0.8, label=f"{name} rail, s = {s:g} m")
                ax[1].plot(t, u[:, j, 1] * 1e3, lw=0.8, label=f"{name} rail, s = {s:g} m")
        ax[0].set_ylabel("vertical u_z (mm)")
        ax[1].set_ylabel("lateral u_y (mm)")
        ax[1].set_xlabel("t (s)")
        ax[0].legend(fontsize=7)
        fig.tight_layout()
        files.append(out / "rail_displacements.png")
        save_figure(fig, files[-1], dpi=120)
        plt.close(fig)
    cp = log.topic("/cosim/coupling")
    if cp:
        fig, ax = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
        t = [m["t"] for m in cp]
        ax[0].plot(t, [m["iterations"] for m in cp], lw=0.8)
        ax[0].set_ylabel("iterations")
        res = [m["residuals"][-1] if m["residuals"] else np.nan for m in cp]
        ax[1].semilogy(t, res, lw=0.8)
        ax[1].set_ylabel("final relative residual")
        ax[1].set_xlabel("t (s)")
        fig.tight_layout()
        files.append(out / "coupling.png")
        save_figure(fig, files[-1], dpi=120)
        plt.close(fig)
    return files

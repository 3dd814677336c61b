"""MCAP logging in a separate process, so that JSON encoding and compression run on the other core while the
coupled participants compute (the logging cost seen by the run is one pickled queue put per macro step).

:class:`ProcessLogWriter` has the interface of :class:`cosim.log.LogWriter` (``write``, ``write_many``,
``flush``, ``close``, ``wall``). The child owns the file and flushes it every ``flush_sim`` simulated seconds; if
the parent dies (even by SIGKILL) the child notices within 0.5 s, finishes the file (summary and footer) and
exits, so the log of a crashed run is complete up to the crash.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import queue
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .log import LogWriter, _ClosingLog, _plain

__all__ = ["ProcessLogWriter"]


def _child(path: str, scenario, kw: dict, q, parent: int) -> None:
    import signal

    # Ctrl-C reaches the whole process group: this process keeps logging until the run closes the log (with the
    # reason "interrupted") or disappears
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    w = LogWriter(path, scenario, **kw)
    end = ("aborted", "the logging process stopped unexpectedly")
    try:
        while True:
            try:
                item = q.get(timeout=0.5)
            except queue.Empty:
                if os.getppid() != parent:  # the parent is gone: finish the file and stop
                    end = ("aborted", "the process of the run disappeared (killed?) before closing its log")
                    break
                continue
            if item is None:
                end = (None, "")
                break
            if item == "flush":
                w.flush()
                continue
            if isinstance(item, tuple) and item[0] == "end":
                end = item[1:]
                if end[0] == "aborted-mark":
                    w.mark_aborted(end[1])
                    end = ("aborted", "the logging process stopped unexpectedly")
                    continue
                break
            for topic, t, data in item:
                w.write(topic, t, data)
    finally:
        w.close(*end) if end[0] else w.close()


class ProcessLogWriter(_ClosingLog):
    """See the module docstring. Same arguments as :class:`cosim.log.LogWriter`."""

    def __init__(self, path: str | Path, scenario: Mapping[str, Any] | None = None, **kw):
        ctx = mp.get_context("spawn")  # no fork of a process holding exudyn/zenoh threads
        self.path = Path(path)
        self._q = ctx.Queue(maxsize=10000)
        self._p = ctx.Process(target=_child, args=(str(path), _plain(scenario or {}), kw, self._q, os.getpid()),
                              name="railcosim-log", daemon=False)
        self._p.start()
        self.wall = 0.0

    def write_many(self, items: list[tuple[str, float, Mapping[str, Any]]]) -> None:
        c = time.perf_counter()
        self._q.put([(topic, float(t), data) for topic, t, data in items])
        self.wall += time.perf_counter() - c

    def write(self, topic: str, t: float, data: Mapping[str, Any]) -> None:
        self.write_many([(topic, t, data)])

    def flush(self) -> None:
        self._q.put("flush")

    def mark_aborted(self, reason: str) -> None:
        self._q.put(("end", "aborted-mark", str(reason)))

    def close(self, status: str | None = None, reason: str = "", timeout: float = 120.0) -> None:
        if self._p is None:
            return
        c = time.perf_counter()
        self._q.put(None if status is None else ("end", status, reason))
        self._p.join(timeout)
        if self._p.is_alive():
            self._p.kill()
        self._p = None
        self.close_wall = time.perf_counter() - c

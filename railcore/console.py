"""Console output of the command-line layer through ``logging``.

Library modules never print: they log through ``logging.getLogger(__name__)``. A command-line entry point calls
:func:`configure` once; then the project's INFO records appear as plain lines (the message only) on stdout --
or on stderr with ``info_stream="stderr"`` -- and WARNING and above on stderr, exactly as the former ``print``
calls did. Without it (a library user, the tests) INFO records go nowhere and warnings reach Python's last-resort
handler on stderr.
"""

from __future__ import annotations

import logging
import sys

__all__ = ["PROJECT_LOGGERS", "configure", "unconfigure"]

#: the loggers of the project's packages (module loggers are their children)
PROJECT_LOGGERS = ("railcore", "track_fe", "contact", "vehicle_mbs", "cosim", "scenarios")


class _StdHandler(logging.StreamHandler):
    """A stream handler that writes to ``sys.stdout`` / ``sys.stderr`` as they are at emit time (so a redirected
    or captured stream gets the output); it passes records below ``below`` and from ``at_least`` on."""

    def __init__(self, name: str, below: int | None = None, at_least: int | None = None):
        super().__init__()
        self._name, self._below, self._at_least = name, below, at_least
        self.setFormatter(logging.Formatter("%(message)s"))

    @property
    def stream(self):
        return getattr(sys, self._name)

    @stream.setter
    def stream(self, value):  # StreamHandler.__init__ assigns it; the stream is looked up at emit time
        pass

    def filter(self, record: logging.LogRecord) -> bool:
        if self._below is not None and record.levelno >= self._below:
            return False
        if self._at_least is not None and record.levelno < self._at_least:
            return False
        return super().filter(record)


def configure(info_stream: str = "stdout", level: int = logging.INFO) -> None:
    """Route the project's log records to the console: ``level`` .. INFO on ``info_stream`` ("stdout" or "stderr"),
    WARNING and above on stderr, as bare messages. Idempotent (a second call replaces the first's handlers)."""
    if info_stream not in ("stdout", "stderr"):
        raise ValueError(f"info_stream must be 'stdout' or 'stderr', got {info_stream!r}")
    for name in PROJECT_LOGGERS:
        logger = logging.getLogger(name)
        for h in [h for h in logger.handlers if isinstance(h, _StdHandler)]:
            logger.removeHandler(h)
        logger.addHandler(_StdHandler(info_stream, below=logging.WARNING))
        logger.addHandler(_StdHandler("stderr", at_least=logging.WARNING))
        logger.setLevel(level)


def unconfigure() -> None:
    """Remove the handlers :func:`configure` added and the levels it set."""
    for name in PROJECT_LOGGERS:
        logger = logging.getLogger(name)
        for h in [h for h in logger.handlers if isinstance(h, _StdHandler)]:
            logger.removeHandler(h)
        logger.setLevel(logging.NOTSET)

"""Progress bar of a long simulated run: simulated time, the car's position, the run's speed and its ETA.

A coupled run over the whole line is ~175 000 macro steps: :class:`SimProgress` takes one ``update(dt_sim)`` per
step (cheap: a float add; the terminal is redrawn by tqdm at most ``mininterval`` s apart) and shows::

    cosim gauss-seidel  23%|####      | 20.15/87.60 s sim, s = 350.8 m [04:05<13:41, 12.2 s wall/s sim]

The speed is shown as the real-time factor (wall seconds per simulated second, the figure of issue 17) over the
last ``window`` s of wall time, so that the ETA follows a load change of the machine; the ETA is tqdm's (its
smoothed rate over the remaining simulated time).
"""

from __future__ import annotations

import time
from collections.abc import Callable

__all__ = ["SimProgress", "sim_progress"]


class SimProgress:
    """tqdm bar over ``total`` s of simulated time; ``position()`` (optional) returns the car's arc length (m).

    ``update(dt)`` advances it by ``dt`` s of simulated time; ``close()`` ends it (also as a context manager)."""

    def __init__(self, total: float, desc: str, position: Callable[[], float] | None = None,
                 mininterval: float = 0.5, window: float = 10.0, **tqdm_kw):
        from tqdm import tqdm

        self.total = float(total)
        self._position = position
        self._window = float(window)
        self._n = 0.0  # accumulated here (tqdm's own n is updated only when the bar is redrawn)
        self._shown = 0.0
        self._next = 0.0
        self._mininterval = float(mininterval)
        self._hist: list[tuple[float, float]] = []  # (wall, simulated) samples of the last ``window`` s
        self.bar = tqdm(total=round(self.total, 6), desc=desc, unit="s sim", mininterval=mininterval,
                        bar_format="{l_bar}{bar}| {n:.2f}/{total:.2f} s sim{postfix} [{elapsed}<{remaining}]",
                        **tqdm_kw)

    def update(self, dt_sim: float) -> None:
        self._n += dt_sim
        now = time.perf_counter()
        if now < self._next:
            return
        self._next = now + self._mininterval
        self._redraw(now)

    def _redraw(self, now: float) -> None:
        hist = self._hist
        hist.append((now, self._n))
        while len(hist) > 2 and now - hist[1][0] > self._window:
            hist.pop(0)
        parts = []
        if self._position is not None:
            try:
                parts.append(f"s = {float(self._position()):.1f} m")
            except Exception:  # a progress bar never ends a run
                pass
        (w0, n0), (w1, n1) = hist[0], hist[-1]
        if n1 > n0 and w1 > w0:
            parts.append(f"{(w1 - w0) / (n1 - n0):.1f} s wall/s sim")
        self.bar.set_postfix_str(", ".join(parts), refresh=False)
        shown = round(min(self._n, self.total), 6)
        if shown > self._shown:
            # tqdm adds the increments up; its n is then set to the rounded total shown (no drift past the end)
            self.bar.n = self._shown
            self.bar.update(shown - self._shown)
            self.bar.n = self._shown = shown
        self.bar.refresh()

    def close(self) -> None:
        self._redraw(time.perf_counter())
        self.bar.close()

    def __enter__(self) -> SimProgress:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def sim_progress(enabled: bool, total: float, desc: str, position: Callable[[], float] | None = None
                 ) -> SimProgress | None:
    """A :class:`SimProgress`, or None when ``enabled`` is false (callers test for None)."""
    return SimProgress(total, desc, position) if enabled else None

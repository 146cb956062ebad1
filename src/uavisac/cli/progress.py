"""Progress of long commands on stderr: a rich bar on a terminal (done of total, a rate,
elapsed, ETA), else plain lines at most every :data:`PLAIN_EVERY_S` seconds."""

from __future__ import annotations

import sys


class ProgressBar:
    """Progress of ``total`` units named ``unit`` with a free-text rate field.

    Use as a context manager; :meth:`update` sets the units done and the rate text.
    """

    def __init__(self, unit: str, total: int, completed: int = 0):
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self._bar = Progress(
            TextColumn(unit), BarColumn(), MofNCompleteColumn(),
            TextColumn("{task.fields[rate]}"), TimeElapsedColumn(), TextColumn("ETA"),
            TimeRemainingColumn(), console=Console(file=sys.stderr), transient=False,
        )
        self._task = self._bar.add_task(unit, total=total, completed=completed, rate="")

    def __enter__(self):
        self._bar.__enter__()
        return self

    def __exit__(self, *exc):
        self._bar.__exit__(*exc)

    def update(self, completed: int, rate: str = "") -> None:
        """Set the units done and the rate text."""
        self._bar.update(self._task, completed=completed, rate=rate)


#: Least seconds between two plain progress lines.
PLAIN_EVERY_S = 10.0


class PlainProgress:
    """Progress as plain lines on stderr (when it is not a terminal: a log, a pipe).

    :meth:`update` prints ``uavisac: progress: DONE of TOTAL UNIT (P %), RATE UNIT/s, ETA
    T`` at most every ``every_s`` seconds (default :data:`PLAIN_EVERY_S`; the first after
    ``every_s``; none at completion, which the command reports itself). The rate is
    measured from the first update on (work resumed from a checkpoint, or done before the
    first report, e.g. compiling, does not count).
    """

    def __init__(self, unit: str, total: int, every_s: float | None = None, clock=None,
                 stream=None):
        import time

        self._unit, self._total = unit, int(total)
        self._every = float(every_s if every_s is not None else PLAIN_EVERY_S)
        self._clock = clock if clock is not None else time.perf_counter
        self._stream = stream
        self._t_start = self._clock()
        self._last_print = self._t_start
        self._base: tuple[int, float] | None = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return None

    def update(self, completed: int, rate: str = "") -> None:
        """Record ``completed`` units done; print a line if ``every_s`` has passed."""
        now = self._clock()
        if self._base is None:  # work starts: the first line comes every_s after this
            self._base = (int(completed), now)
            self._last_print = now
        if now - self._last_print < self._every or completed >= self._total:
            return
        self._last_print = now
        done0, t0 = self._base
        per_s = (completed - done0) / (now - t0) if now > t0 else 0.0
        share = 100.0 * completed / self._total if self._total else 100.0
        text = (f"uavisac: progress: {completed:.4g} of {self._total:.4g} {self._unit} "
                f"({share:.3g} %)")
        if per_s > 0:
            text += (f", {per_s:.3g} {self._unit}/s, ETA "
                     f"{format_seconds((self._total - completed) / per_s)}")
        print(text, file=self._stream if self._stream is not None else sys.stderr,
              flush=True)


def format_seconds(seconds: float) -> str:
    """A duration as ``42 s``, ``3.5 min``, ``2.1 h``, ``3.2 days`` or ``6.3 years``."""
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.2g} min"
    if seconds < 2 * 86_400:
        return f"{seconds / 3600:.2g} h"
    if seconds < 2 * 365 * 86_400:
        return f"{seconds / 86_400:.3g} days"
    return f"{seconds / (365 * 86_400):.3g} years"

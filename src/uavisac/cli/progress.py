"""A rich progress bar on stderr (done of total, a rate, elapsed, ETA) for long commands."""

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

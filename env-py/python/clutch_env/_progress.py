"""The progress bar of the long commands (``tune``, ``fit``, ``evaluate``, ``dataset``): how
far the command is and the best value of its objective so far.

One helper for every command, so that a new one (e.g. an ``oracle``) gets the same bar with
two lines::

    from . import _progress
    _progress.add_argument(parser)                    # --progress-bar / --no-progress-bar
    with _progress.bar(total, "oracle", args.progress_bar, label="best J") as bar:
        for ...:
            bar.update(value=j)                       # one unit done; j a candidate's objective

The bar is drawn (by ``tqdm``, on stderr) only when asked for and stdout is a terminal, so a
command piped into a file or run by a test prints exactly what it printed before; without
``tqdm`` installed it is silent too. ``value`` keeps the lowest value seen (``minimize=False``:
the highest) and shows it beside the bar.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import sys
from typing import Any, Iterator, TextIO


def add_argument(p: argparse.ArgumentParser) -> None:
    """``--progress-bar`` (default) / ``--no-progress-bar``."""
    p.add_argument("--progress-bar", action=argparse.BooleanOptionalAction, default=True,
                   help="show a progress bar with the best objective so far (only when stdout is a terminal)")


def wanted(enabled: bool, stream: TextIO | None = None) -> bool:
    """Whether a bar is drawn: asked for and ``stream`` (stdout) is a terminal."""
    stream = sys.stdout if stream is None else stream
    isatty = getattr(stream, "isatty", None)
    return bool(enabled) and bool(isatty and isatty())


class Progress:
    """A bar of ``total`` units with the best value so far; silent unless ``enabled``."""

    def __init__(self, total: int | None, desc: str, enabled: bool, label: str = "best",
                 minimize: bool = True, file: TextIO | None = None):
        self.best = math.nan
        self.label = label
        self.minimize = minimize
        self._bar: Any = None
        if enabled:
            try:
                from tqdm import tqdm
            except ImportError:  # tqdm comes with the [train], [fit] and [dataset] extras
                return
            self._bar = tqdm(total=total, desc=desc, file=file or sys.stderr, dynamic_ncols=True, leave=True)

    def update(self, n: int = 1, value: float | None = None, note: str | None = None) -> None:
        """``n`` more units done; ``value`` an objective value met on the way."""
        if value is not None and math.isfinite(value):
            if math.isnan(self.best) or (value < self.best if self.minimize else value > self.best):
                self.best = float(value)
        if self._bar is not None:
            if not math.isnan(self.best):
                self._bar.set_postfix_str(f"{self.label} {self.best:.4g}" + (f" ({note})" if note else ""),
                                          refresh=False)
            self._bar.update(n)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
            self._bar = None


@contextlib.contextmanager
def bar(total: int | None, desc: str, enabled: bool = True, label: str = "best", minimize: bool = True,
        file: TextIO | None = None, force: bool = False) -> Iterator[Progress]:
    """A :class:`Progress` for the block, drawn when :func:`wanted` (or ``force``, for tests)."""
    progress = Progress(total, desc, force or wanted(enabled), label, minimize, file)
    try:
        yield progress
    finally:
        progress.close()

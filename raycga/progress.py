"""What a command is doing, for the person waiting on it (tqdm).

On a terminal, each stage is a word on its own line and each count (samples,
frames, runs) a tqdm bar with rate and ETA.  When stderr is not a terminal (a
log, CI, a pipe), the same information comes as plain lines, one per stage and
at most one per :data:`PLAIN_INTERVAL` seconds per count (and the last), with
no carriage returns.

>>> import io
>>> p = Progress(stream=io.StringIO())
>>> p.stage("loading scene.xml")
>>> with p.count(4, "spp", "rendering") as bar:
...     bar.update(2); bar.update(2)
>>> print(p.stream.getvalue().strip())  # doctest: +ELLIPSIS
loading scene.xml
rendering: 4/4 spp, 100%...
"""
from __future__ import annotations

import contextlib
import sys
import time

from tqdm import tqdm

__all__ = ["Progress", "PLAIN_INTERVAL"]

#: Seconds between two plain progress lines of one count (no terminal).
PLAIN_INTERVAL = 2.0


class _PlainCount:
    def __init__(self, stream, total, unit, desc):
        self.stream, self.total, self.unit, self.desc = stream, total, unit, desc
        self.n = 0
        self.t0 = self.last = time.time()

    def update(self, k=1):
        self.n += k
        now = time.time()
        if now - self.last >= PLAIN_INTERVAL or self.n >= self.total:
            self.last = now
            dt = now - self.t0
            pct = 100.0 * self.n / self.total if self.total else 100.0
            eta = dt * (self.total - self.n) / self.n if self.n else float("nan")
            self.stream.write(f"{self.desc}: {self.n}/{self.total} {self.unit}, {pct:.0f}%, "
                              f"{dt:.1f} s" + (f", ETA {eta:.1f} s" if self.n < self.total
                                               else "") + "\n")
            self.stream.flush()

    def close(self):
        pass


class _Silent:
    def update(self, k=1):
        pass

    def close(self):
        pass


class Progress:
    """Stages and counts of one command; ``enabled=False`` says nothing.

    ``stream`` is stderr by default; bars are drawn only when it is a terminal.
    """

    def __init__(self, enabled: bool = True, stream=None):
        self.enabled = enabled
        self.stream = sys.stderr if stream is None else stream
        isatty = getattr(self.stream, "isatty", None)
        self.terminal = bool(isatty and isatty())

    def stage(self, word: str) -> None:
        """Say what starts now (loading, compiling, writing ...)."""
        if not self.enabled:
            return
        if self.terminal:
            tqdm.write(word, file=self.stream)
        else:
            self.stream.write(word + "\n")
            self.stream.flush()

    @contextlib.contextmanager
    def count(self, total: int, unit: str, desc: str):
        """A count of ``total`` ``unit`` (``update(k)`` as they are done): a
        tqdm bar with rate and ETA on a terminal, plain lines otherwise."""
        if not self.enabled:
            bar = _Silent()
        elif self.terminal:
            bar = tqdm(total=total, unit=unit, desc=desc, file=self.stream, leave=True,
                       dynamic_ncols=True, unit_scale=False)
        else:
            bar = _PlainCount(self.stream, total, unit, desc)
        try:
            yield bar
        finally:
            bar.close()

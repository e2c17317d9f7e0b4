"""A progress bar for long studies: tqdm or rich on a terminal, plain lines otherwise.

:class:`Progress` is called with ``(done, total)`` after each finished batch.  A bar (tqdm or
rich, when installed) is drawn only when stderr is a terminal; otherwise (a cluster job's log
file, a pipe) plain lines go to stderr at most every :data:`PLAIN_INTERVAL` seconds (and at the
end), so a log of a long run stays short: tqdm wrote ~13 carriage-return updates per second into
a log file, whatever the policy said (F16 of the field test).  The rate counts the rows done by
this run only, not those a resumed study found on disk.
"""

from __future__ import annotations

import sys
import time
from typing import Any

__all__ = ["PLAIN_INTERVAL", "Progress"]

#: seconds between two plain progress lines
PLAIN_INTERVAL = 10.0


def _is_terminal(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # a replaced or closed stream
        return False


class Progress:
    """Progress of ``total`` samples, ``initial`` of them already done (a resumed study)."""

    def __init__(self, total: int, enabled: bool = True, initial: int = 0, label: str = "samples") -> None:
        self.total, self.enabled, self.label = total, enabled, label
        self._done = initial
        self._t0 = time.perf_counter()
        self._last = -float("inf")
        self._bar: Any = None
        self._initial = initial
        self._kind = "plain"
        if not enabled or not _is_terminal(sys.stderr):
            return
        try:
            from tqdm import tqdm

            self._bar = tqdm(total=total, initial=initial, unit=label[:-1] if label.endswith("s") else label,
                             file=sys.stderr, dynamic_ncols=True)
            self._kind = "tqdm"
        except ImportError:
            try:
                from rich.progress import Progress as RichProgress

                self._bar = RichProgress(transient=False)
                self._bar.start()
                self._task = self._bar.add_task(label, total=total, completed=initial)
                self._kind = "rich"
            except ImportError:
                self._kind = "plain"

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        step, self._done = done - self._done, done
        if self._kind == "tqdm":
            self._bar.update(step)
        elif self._kind == "rich":
            self._bar.update(self._task, completed=done)
        else:
            now = time.perf_counter()
            if now - self._last >= PLAIN_INTERVAL or done >= total:
                self._last = now
                rate = (done - self._initial) / max(now - self._t0, 1e-9)
                print(f"{done}/{total} {self.label} ({100.0 * done / total:.0f} %, {rate:.1f}/s)", file=sys.stderr,
                      flush=True)

    def close(self) -> None:
        """End the bar (a no-op for plain lines)."""
        if self.enabled and self._kind in ("tqdm", "rich"):
            self._bar.close() if self._kind == "tqdm" else self._bar.stop()

"""Progress of long work: what is finished, how many are left, what is being worked on and
about how long the rest takes.

On a terminal (stderr a tty) it is a tqdm bar, redrawn every second, and the stage's own lines
are written above it. Otherwise (a log file, CI) it prints plain lines: the stage's own line
for each finished item, followed by its count and the time left, and a line at least every
``interval`` seconds (default 50 s) while nothing finishes, naming what is in hand, so
that a log never falls silent for a minute.
"""

import sys
import threading
import time

#: Seconds of silence after which a plain-line progress says where it stands. Under a minute:
#: the line is written on the next one-second tick after the interval, later still on a
#: loaded machine (at 60 s, a fresh clone's log of 2026-12-21 12:34 had gaps of 60.5-61.0 s).
HEARTBEAT_SECONDS = 50.0


def duration(seconds):
    """``seconds`` as a person reads them: ``45 s``, ``3 min``, ``1 h 05 min``."""
    seconds = max(0.0, float(seconds))
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 3600:
        return f"{seconds / 60:.0f} min"
    return f"{int(seconds // 3600)} h {int(seconds % 3600 // 60):02d} min"


class Progress:
    """Count ``total`` items of ``what`` (``"outfits"``) as they finish.

    ``log``: where the plain lines go (the stage's ``log``); ``stream``: the terminal test and
    the bar's stream (stderr); ``interval``: seconds of silence before a plain line; ``name``:
    the stage, at the head of every plain line. :meth:`working` tells it what is in hand (a
    callable returning labels, e.g. the garments whose futures are running), so that the
    heartbeat names it. :meth:`watch` gives it a way to learn of items finished inside a task
    that returns later (an outfit's poses, written one by one by a worker). Use as a context
    manager, or call :meth:`close`.
    """

    def __init__(self, total, what, log=print, stream=None, interval=HEARTBEAT_SECONDS, name=None,
                 clock=time.monotonic):
        self.total, self.what, self.done = int(total), what, 0
        self.name = name
        self._log, self._clock = log, clock
        self.stream = stream or sys.stderr
        self.interval = float(interval)
        self.started = self._last = clock()
        self._working = None
        self._watch = None
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self.bar = None
        if self.total > 0 and _is_terminal(self.stream):
            from tqdm import tqdm

            self.bar = tqdm(total=self.total, unit=f" {what}" if what else "it", file=self.stream,
                            desc=name, dynamic_ncols=True, leave=True)
        self._thread = None
        if self.total > 0 and self.interval > 0:
            self._thread = threading.Thread(target=self._beat, name="lgnprep-progress", daemon=True)
            self._thread.start()

    # -- what the stage calls
    def working(self, labels):
        """``labels``: a callable returning the items in hand (strings), read at each heartbeat."""
        self._working = labels

    def watch(self, finished):
        """``finished``: a callable returning the lines of items finished since its last call (it
        counts each item once), called about every second; each line advances the count by one."""
        self._watch = finished

    def log(self, line):
        """Write one of the stage's own lines (above the bar on a terminal)."""
        with self._lock:
            if self.bar is not None:
                self.bar.write(line, file=self.stream)
            else:
                self._log(line)
            self._last = self._clock()

    def advance(self, count=1, line=None):
        """``count`` more items finished; ``line`` (optional) is the stage's line for them,
        written with the count, what is left and the time left appended (plain lines)."""
        with self._lock:
            self.done += count
            if self.bar is not None:
                self.bar.update(count)
                self._postfix()
        if line is not None:
            self.log(line if self.bar is not None else f"{line} ({self.status(finished=True)})")

    def close(self):
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
            self._thread = None
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    # -- what it says
    def left_seconds(self):
        """Estimated seconds to finish: the mean time per finished item so far; None before one."""
        if not self.done:
            return None
        elapsed = self._clock() - self.started
        return elapsed / self.done * (self.total - self.done)

    def in_hand(self):
        if self._working is None:
            return []
        try:
            return [str(label) for label in self._working()]
        except Exception:  # noqa: BLE001 - a label that cannot be read is not worth a crash
            return []

    def status(self, finished=False):
        """``3/12 garments, 9 left, about 6 min left`` (and, unless ``finished``, what is in hand)."""
        left = self.total - self.done
        parts = [f"{self.done}/{self.total} {self.what}"]
        if left:
            parts.append(f"{left} left")
            eta = self.left_seconds()
            parts.append(f"about {duration(eta)} to go" if eta is not None else "no estimate before the first")
        if not finished:
            hand = self.in_hand()
            if hand:
                shown = ", ".join(hand[:4]) + (f" and {len(hand) - 4} more" if len(hand) > 4 else "")
                parts.append(f"working on {shown}")
            parts.append(f"{duration(self._clock() - self.started)} so far")
        return ", ".join(parts)

    def _postfix(self):
        hand = self.in_hand()
        if self.bar is not None and hand:
            self.bar.set_postfix_str(", ".join(hand[:3]), refresh=False)

    def _beat(self):
        tick = 1.0 if self.bar is not None else min(1.0, self.interval)
        while not self._stop.wait(tick):
            self._poll()
            with self._lock:
                if self.bar is not None:
                    self._postfix()
                    self.bar.refresh()
                    continue
                if self.done >= self.total or self._clock() - self._last < self.interval:
                    continue
            self.log(f"  {self.name + ': ' if self.name else ''}{self.status()}")

    def _poll(self):
        if self._watch is None:
            return
        try:
            lines = self._watch()
        except Exception:  # noqa: BLE001 - progress must never take the stage down
            return
        for line in lines:
            self.advance(line=line)


def _is_terminal(stream):
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False


def running_labels(futures):
    """For :meth:`Progress.working`: the labels of ``{label: future}`` whose future runs now."""
    return lambda: [label for label, future in futures.items() if future.running()]

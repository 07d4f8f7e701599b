"""Progress of long work: a counter on the terminal (stderr), silent when not a terminal."""

import sys


class Progress:
    """``done/total what`` redrawn in place on stderr while it is a terminal."""

    def __init__(self, total, what, stream=None):
        self.total, self.what, self.done = total, what, 0
        self.stream = stream or sys.stderr
        self.live = self.stream.isatty() and total > 0

    def advance(self, count=1):
        self.done += count
        if self.live:
            print(f"\r{self.done}/{self.total} {self.what}", end="", file=self.stream, flush=True)

    def close(self):
        if self.live:
            print(file=self.stream, flush=True)
            self.live = False

"""Progress of long stages: plain lines (count, left, time left) off a terminal, a line at least
every interval while nothing finishes, naming what is in hand; a tqdm bar on a terminal; the
serial executor reports after every task, not after all of them."""

import io
import time

from lgnprep.run.executors import SerialExecutor, as_finished, make_executor
from lgnprep.run.progress import Progress, duration


class Clock:
    def __init__(self):
        self.now = 0.0

    def __call__(self):
        return self.now


def test_plain_lines_give_the_count_what_is_left_and_the_time_left():
    lines, clock = [], Clock()
    with Progress(4, "garments", lines.append, stream=io.StringIO(), interval=0, clock=clock) as progress:
        clock.now = 30.0
        progress.advance(line="  shirt_00: done")
        clock.now = 60.0
        progress.advance(line="  skirt_00: done")
    assert lines == ["  shirt_00: done (1/4 garments, 3 left, about 2 min to go)",
                     "  skirt_00: done (2/4 garments, 2 left, about 60 s to go)"]


def test_the_heartbeat_names_what_is_in_hand_when_nothing_finishes():
    lines = []
    progress = Progress(3, "outfits", lines.append, stream=io.StringIO(), interval=0.2, name="combine")
    progress.working(lambda: ["o0001_walk"])
    time.sleep(0.9)
    progress.close()
    beats = [line for line in lines if "working on o0001_walk" in line]
    assert len(beats) >= 2, lines  # one per interval of silence, not one in all
    assert beats[0].startswith("  combine: 0/3 outfits, 3 left, no estimate before the first")
    count = len(lines)
    time.sleep(0.5)
    assert len(lines) == count  # closed: silent


def test_no_heartbeat_while_lines_keep_coming():
    lines = []
    progress = Progress(50, "steps", lines.append, stream=io.StringIO(), interval=0.5)
    for _ in range(10):
        progress.log("step")
        time.sleep(0.1)
    progress.close()
    assert lines == ["step"] * 10


def test_a_watch_counts_items_finished_inside_a_task_that_has_not_returned():
    lines, finished = [], ["  o0000_rest ok", "  o0000_walk ok"]
    progress = Progress(3, "outfits", lines.append, stream=io.StringIO(), interval=30)

    def watch():  # one new item per call, then nothing
        return [finished.pop(0)] if finished else []

    progress.watch(watch)
    time.sleep(3.5)
    progress.close()
    assert progress.done == 2
    assert lines[0].startswith("  o0000_rest ok (1/3 outfits, 2 left") and lines[1].startswith("  o0000_walk ok (2/3")


def test_a_terminal_gets_a_bar_and_the_lines_above_it():
    class Terminal(io.StringIO):
        def isatty(self):
            return True

    screen, lines = Terminal(), []
    with Progress(2, "shards", lines.append, stream=screen, name="sample-fields") as progress:
        progress.advance(line="[1/2] fields-00000-of-00002.h5: 3 outfits")
        progress.advance(line="[2/2] fields-00001-of-00002.h5: 3 outfits")
    text = screen.getvalue()
    assert lines == []  # written above the bar, on the terminal
    assert "[1/2] fields-00000-of-00002.h5" in text and "sample-fields" in text and "2/2" in text


def test_the_serial_executor_reports_each_task_before_the_next_runs():
    ran, seen = [], []

    def task(name):
        ran.append(name)
        return name.upper()

    with make_executor(1) as executor:
        assert isinstance(executor, SerialExecutor)
        for label, future in as_finished(executor, [(n, task, (n,)) for n in "abc"]):
            seen.append((label, future.result(), list(ran)))
    assert seen == [("a", "A", ["a"]), ("b", "B", ["a", "b"]), ("c", "C", ["a", "b", "c"])]


def test_the_task_in_hand_is_named_while_the_serial_executor_runs_it():
    named, progress = [], Progress(1, "garments", lambda line: None, stream=io.StringIO(), interval=0)

    def task():
        named.append(progress.in_hand())

    with make_executor(1) as executor:
        for _, future in as_finished(executor, [("coat_long_00", task, ())], progress):
            future.result()
    progress.close()
    assert named == [["coat_long_00"]]


def test_a_pool_yields_as_tasks_finish():
    with make_executor(2) as executor:
        tasks = [("slow", time.sleep, (1.0,)), ("fast", time.sleep, (0.0,))]
        order = [label for label, future in as_finished(executor, tasks) if future.result() is None]
    assert order == ["fast", "slow"]


def test_durations_read_as_a_person_reads_them():
    assert [duration(s) for s in (4, 89, 95, 3599, 3900)] == ["4 s", "89 s", "2 min", "60 min", "1 h 05 min"]

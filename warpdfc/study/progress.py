"""Progress of a sweep on stderr: cases done/total, current case, simulated time, steps/s, ETA.

Lines are throttled to about one per `interval` seconds. On a terminal the line is updated in
place (carriage return); otherwise each update is a plain line, so logs stay readable.
"""
from __future__ import annotations

import sys
import time


def _hms(seconds: float) -> str:
    if seconds != seconds or seconds == float("inf"):  # NaN or unknown
        return "?"
    s = int(round(seconds))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


class Progress:
    """Reports a sweep's progress.

    Args:
        total: number of cases to run in this invocation (skipped ones not counted).
        work: simulated seconds to run in total (sum of the cases' durations).
        stream: where to write (stderr).
        enabled: False prints nothing but `message` lines.
        interval: seconds between throttled updates.
        clock: monotonic clock, for tests.
    """

    def __init__(self, total: int, work: float, *, stream=None, enabled=True, interval=2.0, clock=time.monotonic):
        self.total, self.work = total, float(work)
        self.stream = stream if stream is not None else sys.stderr
        self.enabled, self.interval, self.clock = enabled, interval, clock
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self.start = clock()
        self.done = 0
        self.work_done = 0.0  # simulated seconds of finished cases
        self.case_id, self.duration, self.sim_time = None, 0.0, 0.0
        self.case_start, self.steps = self.start, 0
        self.last = -float("inf")
        self.pending = False  # a tty line is showing, to be ended before a message

    def start_case(self, case_id: str, duration: float):
        self.case_id, self.duration = case_id, float(duration)
        self.sim_time, self.steps, self.case_start = 0.0, 0, self.clock()

    def step(self, sim_time: float, steps: int):
        """The engine's progress callback."""
        self.sim_time, self.steps = float(sim_time), int(steps)
        self._show()

    def finish_case(self, duration: float):
        self.done += 1
        self.work_done += float(duration)
        self.case_id, self.sim_time, self.steps = None, 0.0, 0
        self._show(force=self.done == self.total)

    def message(self, text: str):
        """A line printed even when progress is disabled (a failed case, say)."""
        self._end_line()
        print(text, file=self.stream, flush=True)

    def close(self):
        self._end_line()

    def line(self) -> str:
        now = self.clock()
        elapsed = now - self.start
        parts = [f"[{self.done}/{self.total}]"]
        if self.case_id is not None:
            parts.append(f"case {self.case_id}")
            parts.append(f"t={self.sim_time:.4g}/{self.duration:.4g} s")
            case_wall = now - self.case_start
            if case_wall > 0 and self.steps:
                parts.append(f"{self.steps / case_wall:.0f} steps/s")
        done = self.work_done + self.sim_time
        if done > 0 and elapsed > 0:
            eta = (self.work - done) * elapsed / done
        else:
            eta = float("nan")
        parts.append(f"elapsed {_hms(elapsed)}")
        parts.append(f"ETA {_hms(max(eta, 0.0)) if self.done < self.total else '0:00:00'}")
        return "  ".join(parts)

    def _show(self, force=False):
        if not self.enabled:
            return
        now = self.clock()
        if not force and now - self.last < self.interval:
            return
        self.last = now
        text = self.line()
        if self.tty:
            self.stream.write("\r" + text + "\x1b[K")
            self.stream.flush()
            self.pending = True
        else:
            print(text, file=self.stream, flush=True)

    def _end_line(self):
        if self.pending:
            self.stream.write("\n")
            self.stream.flush()
            self.pending = False

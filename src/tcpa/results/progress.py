"""Progress on stderr that reads well: one live line rewritten in place when stderr is a
terminal, plain lines (one per event, grep-able) when it is not (a pipe, CI, a test).

`RunProgress` is the observer of `tcpa run` (`tcpa.simulate(progress=True)`): after every
converged increment, the step, the temperature reached and its target, the load or force, the
stroke, the increments, Newton's iterations, the contact state, the elapsed and the estimated
remaining time. `StudyProgress` is the `log` of `tcpa study`: one bar over all variants with the
counts done, running, reused and failed, the per-variant lines printed above it."""

from __future__ import annotations

import math
import os
import shutil
import sys
import threading
import time
from typing import Callable, TextIO

__all__ = ["RunProgress", "StudyProgress", "duration", "is_live"]

_CLEAR = "\r\x1b[2K"  #: carriage return, then ANSI erase-line
_STEP_NAMES = {1: "load", 2: "heat", 3: "cool"}


def is_live(stream) -> bool:
    """Whether a stream is a terminal a live line can be rewritten on (not TERM=dumb)."""
    try:
        tty = bool(stream.isatty())
    except (AttributeError, ValueError, OSError):
        return False
    return tty and os.environ.get("TERM", "") != "dumb"


def duration(seconds: float) -> str:
    """'12s', '4m05s', '1h02m'."""
    s = max(0, int(round(seconds)))
    if s < 60:
        return f"{s}s"
    if s < 3600:
        return f"{s // 60}m{s % 60:02d}s"
    return f"{s // 3600}h{s % 3600 // 60:02d}m"


class _Line:
    """A stream with one live line: `show` rewrites it, `print` puts a line above it, `end`
    leaves it on screen and moves to a new line. Not live: `print` only, `show` does nothing."""

    def __init__(self, stream: TextIO | None, live: bool | None, width: int | None):
        self.stream = stream if stream is not None else sys.stderr
        self.live = is_live(self.stream) if live is None else bool(live)
        self.width = width
        self.current: str | None = None  #: the live line on screen
        self.lock = threading.Lock()

    def _fit(self, text: str) -> str:
        width = self.width or shutil.get_terminal_size((120, 24)).columns
        return text if len(text) < width else text[:max(1, width - 2)] + "…"  # no wrapping

    def show(self, text: str) -> None:
        if not self.live:
            return
        with self.lock:
            self.current = self._fit(text)
            self.stream.write(_CLEAR + self.current)
            self.stream.flush()

    def print(self, text: str) -> None:
        with self.lock:
            if self.live and self.current is not None:
                self.stream.write(_CLEAR + text + "\n" + self.current)
            else:
                self.stream.write(text + "\n")
            self.stream.flush()

    def end(self) -> None:
        with self.lock:
            if self.live and self.current is not None:
                self.stream.write("\n")
                self.stream.flush()
            self.current = None


class RunProgress:
    """Observer: the progress of one run on stderr (or `stream`). live (default: whether the
    stream is a terminal): one line rewritten after every converged increment, ended with a
    newline at `finish`; else one plain line per increment:

        step 2  T =   45.00 °C  P = 0.2 N  L = 12.34567 mm  stroke  12.345 %  Newton  4  [  63.1 s]

    The remaining time is estimated from the rate of the current step since it started in this
    session: the temperature's in heating (with a cooling step at the same rate, if any), the
    load factor's in the load step (then the load step's remainder). clock: the time source
    (RunContext.started is on its scale); width: the terminal's columns (default: asked)."""

    def __init__(self, stream: TextIO | None = None, live: bool | None = None,
                 clock: Callable[[], float] = time.perf_counter, width: int | None = None):
        self.out = _Line(stream, live, width)
        self.clock = clock
        self.run = None
        self.ref: tuple[float, float] | None = None  #: (time, value) where the current step started
        self.last_step: int | None = None
        self.t_last = 0.0  #: clock at the last increment (or the start)

    @property
    def live(self) -> bool:
        return self.out.live

    def write(self, msg: str) -> None:
        """A message line (the model's size, resuming), above the live line if there is one."""
        self.out.print(msg)

    def start(self, run) -> None:
        self.run = run
        self.t_last = self.clock()
        records = run.recorder.records
        self.last_step = records[-1]["step"] if records else None  # a resumed run's
        self.ref = None

    def _step_start(self, step: int) -> float:
        ld = self.run.config.loading
        return {1: 0.0, 2: ld.T0, 3: ld.T_end}[step]

    def on_increment(self, inc) -> None:
        now = self.clock()
        if inc.step != self.last_step:  # a step began at the last increment (or the start)
            self.ref = (self.t_last, self._step_start(inc.step))
        elif self.ref is None:  # resumed within a step: its rate is measured from here on
            self.ref = (now, inc.value)
        self.last_step, self.t_last = inc.step, now
        rec = self.run.recorder.records[-1]
        if self.live:
            self.out.show(self.line(inc, rec, now))
        else:
            self.out.print(self.plain(inc, rec, now))

    def finish(self, result) -> None:
        self.out.end()

    # ------------------------------------------------------------------ the two formats
    def _stroke(self, rec) -> float:
        L_loaded = self.run.recorder.L_loaded
        return math.nan if L_loaded is None else -100.0 * ((rec["length"] - L_loaded) / L_loaded)

    def plain(self, inc, rec, now: float) -> str:
        """The line of a non-terminal stream (the plain format of earlier versions)."""
        s = self._stroke(rec)
        stroke = f"{s:7.3f} %" if s == s else "    –    "
        force = (f"F = {rec['force']:.4g} N" if self.run.config.loading.mode == "isometric"
                 else f"P = {inc.load:.4g} N")
        return (f"  step {inc.step}  T = {inc.temperature:7.2f} °C  {force}  "
                f"L = {rec['length']:.5f} mm  stroke {stroke}  Newton {inc.status.iterations:2d}  "
                f"[{now - self.run.started:6.1f} s]")

    def remaining(self, inc, now: float) -> float | None:
        """Estimated seconds left (None: no rate yet): of the run while heating or cooling, of
        the load step while loading."""
        if self.ref is None:
            return None
        t0, x0 = self.ref
        dt, dx = now - t0, abs(inc.value - x0)
        if dt <= 0 or dx <= 0:
            return None
        rate = dx / dt
        ld = self.run.config.loading
        if inc.step == 1:
            left = 1.0 - inc.value
        elif inc.step == 2:
            left = abs(ld.T_end - inc.value) + (abs(ld.T_end - ld.T0) if ld.cycle else 0.0)
        else:
            left = abs(inc.value - ld.T0)
        return max(0.0, left) / rate

    def line(self, inc, rec, now: float) -> str:
        """The live line."""
        ld = self.run.config.loading
        parts = [f"tcpa {_STEP_NAMES.get(inc.step, f'step {inc.step}')}"]
        if inc.step == 1:
            parts[0] += f" {100 * inc.value:3.0f} %"
        parts.append(f"T {inc.temperature:.2f}/{ld.T_end:g} °C")
        parts.append(f"F {rec['force']:.4g} N" if ld.mode == "isometric" else f"P {inc.load:.4g} N")
        s = self._stroke(rec)
        parts.append(f"stroke {s + 0.0:.3f} %" if s == s else "stroke –")  # no '-0.000
        parts.append(f"inc {len(self.run.recorder.records)}")
        parts.append(f"Newton {inc.status.iterations}")
        if "contact_points" in self.run.recorder.extra:  # the model has contact columns
            n, gap = rec["contact_points"], rec.get("min_gap", math.nan)
            parts.append(f"contact {int(n) if n == n else '–'} pts"
                         + (f", gap {gap:.3g} mm" if gap == gap and math.isfinite(gap) else ""))
        when = f"{duration(now - self.run.started)} elapsed"
        left = self.remaining(inc, now)
        if left is not None:
            when += f", ~{duration(left)} left" + (" in load" if inc.step == 1 else "")
        parts.append(when)
        return "  ".join(parts)


class StudyProgress:
    """The `log` of a study (`tcpa.studies.run_studies`): called with a message, it prints a
    line (above the bar when live); `begin(total)`, `submitted()`, `finished(status, ran)` and
    `close()` keep the bar over all variants:

        tcpa study [########------------]  8/20  done 5  running 4  reused 3  failed 0  2m10s

    Not live (default: stderr is not a terminal) the messages are printed as plain lines and
    there is no bar. With live, the bar's clock ticks every `tick` seconds between events."""

    def __init__(self, stream: TextIO | None = None, live: bool | None = None,
                 clock: Callable[[], float] = time.perf_counter, width: int | None = None,
                 tick: float | None = 1.0, write: Callable[[str], None] | None = None,
                 label: str = "tcpa study"):
        self.out = _Line(stream, live, width)
        self.label = label  #: the bar's first words
        self.write = write  #: plain lines go here instead of the stream (not live)
        self.clock, self.tick = clock, tick
        self.total = 0
        self.counts = {"done": 0, "running": 0, "reused": 0, "failed": 0}
        self.t0 = clock()
        self._stop: threading.Event | None = None
        self._thread: threading.Thread | None = None

    @property
    def live(self) -> bool:
        return self.out.live

    def __call__(self, msg: str) -> None:
        if self.write is not None and not self.live:
            self.write(msg)
        else:
            self.out.print(msg)

    def begin(self, total: int) -> None:
        self.total = total  # the clock runs from the construction (the study's start)
        self.counts = dict.fromkeys(self.counts, 0)
        self.redraw()
        if self.live and self.tick and self._stop is None:
            self._stop = threading.Event()
            self._thread = threading.Thread(target=self._ticker, args=(self._stop,), daemon=True,
                                            name="tcpa-study-bar")
            self._thread.start()

    def _ticker(self, stop: threading.Event) -> None:
        while not stop.wait(self.tick):
            self.redraw()

    def submitted(self, n: int = 1) -> None:
        self.counts["running"] += n
        self.redraw()

    def finished(self, status: str, ran: bool = False) -> None:
        """A variant is in: status 'done', 'resumed' (counted done), 'reused' or 'failed';
        ran: it was submitted (so it no longer runs)."""
        if ran:
            self.counts["running"] = max(0, self.counts["running"] - 1)
        key = "done" if status == "resumed" else status
        self.counts[key] = self.counts.get(key, 0) + 1
        self.redraw()

    def bar(self, width: int = 20) -> str:
        c = self.counts
        n = c["done"] + c["reused"] + c["failed"]
        fill = round(width * n / self.total) if self.total else width
        return (f"{self.label} [{'#' * fill}{'-' * (width - fill)}] {n:2d}/{self.total}  "
                f"done {c['done']}  running {c['running']}  reused {c['reused']}  "
                f"failed {c['failed']}  {duration(self.clock() - self.t0)}")

    def redraw(self) -> None:
        if self.live and self.total:
            self.out.show(self.bar())

    def close(self) -> None:
        """Stop the ticker; leave the bar's last state on screen, the cursor on a new line."""
        if self._stop is not None:
            self._stop.set()
            self._thread.join(timeout=5.0)
            self._stop = self._thread = None
        self.redraw()
        self.out.end()

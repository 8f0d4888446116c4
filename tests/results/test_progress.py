"""The progress of a run and of a study: a live line on a terminal (rewritten with \\r and
erase-line, ended with a newline), the plain lines of a pipe (the format tests and scripts read)."""

import io
import re
from types import SimpleNamespace

import pytest

import tcpa
from tcpa.results import RunContext
from tcpa.results.progress import RunProgress, StudyProgress, duration

CLEAR = "\r\x1b[2K"


class Stream(io.StringIO):
    def __init__(self, tty: bool):
        super().__init__()
        self.tty = tty

    def isatty(self):
        return self.tty


class Clock:
    def __init__(self, t=0.0):
        self.t = t

    def __call__(self):
        return self.t


def _context(contact=True, mode="isotonic", cycle=False):
    iso = {"loading.load": 0.0, "loading.prestrain": 0.01} if mode == "isometric" else {}
    cfg = tcpa.Config.default().replace(**{"loading.T0": 20.0, "loading.T_end": 120.0,
                                           "loading.mode": mode, "loading.cycle": cycle, **iso})
    recorder = SimpleNamespace(records=[], L_loaded=None,
                               extra=("contact_force", "contact_points", "min_gap") if contact else ())
    return RunContext(model=None, config=cfg, key="k", recorder=recorder, started=0.0)


def _drive(progress, run, clock, events):
    """events: (time, step, value, length, iterations[, contact points, min gap]): the
    recorder's record and the increment the stepping would hand to its observers."""
    progress.start(run)
    for t, step, value, length, iters, *contact in events:
        clock.t = t
        T = 20.0 if step == 1 else value
        P = 0.2 * value if step == 1 else 0.2
        rec = dict(step=step, temperature=T, load=P, length=length, rotation_deg=0.0,
                   newton_iterations=iters, force=P + 0.01)
        if contact and run.recorder.extra:
            rec.update(contact_force=0.0, contact_points=float(contact[0]), min_gap=contact[1])
        run.recorder.records.append(rec)
        if step == 1 and value == 1.0:
            run.recorder.L_loaded = length
        inc = SimpleNamespace(step=step, value=value, temperature=T, load=P,
                              status=SimpleNamespace(iterations=iters))
        progress.on_increment(inc)
    progress.finish(None)


EVENTS = [(0.5, 1, 0.5, 10.5, 3, 0, 0.012), (1.0, 1, 1.0, 11.0, 2, 0, 0.011),
          (26.0, 2, 45.0, 10.8, 4, 3, 0.0021), (51.0, 2, 70.0, 10.6, 5, 12, -0.0004)]


def test_plain_lines_keep_the_format_scripts_read():
    out, clock = Stream(tty=False), Clock()
    p = RunProgress(out, clock=clock)
    assert not p.live
    p.write("tcpa: 10 nodes, 1 elements, 30 DOF (mesh 0.0 s, setup 0.0 s)")
    _drive(p, _context(), clock, EVENTS)
    assert out.getvalue() == (
        "tcpa: 10 nodes, 1 elements, 30 DOF (mesh 0.0 s, setup 0.0 s)\n"
        "  step 1  T =   20.00 °C  P = 0.1 N  L = 10.50000 mm  stroke     –      Newton  3  [   0.5 s]\n"
        "  step 1  T =   20.00 °C  P = 0.2 N  L = 11.00000 mm  stroke  -0.000 %  Newton  2  [   1.0 s]\n"
        "  step 2  T =   45.00 °C  P = 0.2 N  L = 10.80000 mm  stroke   1.818 %  Newton  4  [  26.0 s]\n"
        "  step 2  T =   70.00 °C  P = 0.2 N  L = 10.60000 mm  stroke   3.636 %  Newton  5  [  51.0 s]\n")
    assert "\r" not in out.getvalue() and "\x1b" not in out.getvalue()


def test_plain_lines_of_an_isometric_test_give_the_force():
    out, clock = Stream(tty=False), Clock()
    _drive(RunProgress(out, clock=clock), _context(mode="isometric"), clock, EVENTS[:2])
    assert "F = 0.21 N" in out.getvalue().splitlines()[1] and "P =" not in out.getvalue()


def test_live_line_is_one_line_rewritten_in_place_with_every_field():
    out, clock = Stream(tty=True), Clock()
    p = RunProgress(out, clock=clock, width=300)
    assert p.live
    p.write("tcpa: 10 nodes, 1 elements, 30 DOF (mesh 0.0 s, setup 0.0 s)")
    _drive(p, _context(), clock, EVENTS)
    text = out.getvalue()
    head, rest = text.split("\n", 1)
    assert head == "tcpa: 10 nodes, 1 elements, 30 DOF (mesh 0.0 s, setup 0.0 s)"  # unchanged
    assert rest.endswith("\n") and rest.count("\n") == 1  # one logical line, ended at the finish
    frames = rest[:-1].split(CLEAR)
    assert frames[0] == "" and len(frames) == 1 + len(EVENTS)  # each increment rewrites it
    last = frames[-1]
    assert last.startswith("tcpa heat  T 70.00/120 °C  P 0.2 N  stroke 3.636 %  inc 4  Newton 5  "
                           "contact 12 pts, gap -0.0004 mm  51s elapsed, ~")
    assert frames[1].startswith("tcpa load  50 %  T 20.00/120 °C") and "stroke –" in frames[1]
    assert "left in load" in frames[1]


def _left(frame):
    m = re.search(r"~(?:(\d+)m)?(\d+)s left", frame)
    assert m, frame
    return 60 * int(m.group(1) or 0) + int(m.group(2))


def test_remaining_time_follows_the_heating_rate():
    # 1 s of loading, then heating at 1 °C/s: at 70 °C half of 20 → 120 °C is done after 50 s
    # of heating, and 50 s are left
    out, clock = Stream(tty=True), Clock()
    _drive(RunProgress(out, clock=clock, width=300), _context(contact=False), clock, EVENTS)
    frames = out.getvalue().strip().split(CLEAR)
    assert _left(frames[-1]) == pytest.approx(50, abs=1)
    assert _left(frames[-2]) == pytest.approx(75, abs=1)  # at 45 °C, after 25 s
    assert _left(frames[1]) == pytest.approx(0.5, abs=1)  # half the load in 0.5 s: the load step's rest
    assert "contact" not in frames[-1]  # no contact columns: no contact state
    # a cooling step to come doubles what is left of the temperature path
    out, clock = Stream(tty=True), Clock()
    _drive(RunProgress(out, clock=clock, width=300), _context(contact=False, cycle=True), clock, EVENTS)
    assert _left(out.getvalue().strip().split(CLEAR)[-1]) == pytest.approx(150, abs=1)


def test_live_line_fits_the_terminal():
    out, clock = Stream(tty=True), Clock()
    _drive(RunProgress(out, clock=clock, width=40), _context(), clock, EVENTS)
    assert all(len(f) < 40 for f in out.getvalue().strip("\n").split(CLEAR))


def test_duration():
    assert [duration(s) for s in (0.4, 12, 65, 3725)] == ["0s", "12s", "1m05s", "1h02m"]


def _study_events(bar):
    bar("tcpa study: 4 variants of 1 studies on 2 workers (1 threads each)")
    bar.begin(4)
    bar.finished("reused")
    bar("  mini/a: reused  [1/4, 0 s]")
    bar.submitted()
    bar.submitted()
    bar.submitted()
    bar.finished("done", ran=True)
    bar("  mini/b: done in 3.0 s  [2/4, 3 s]")
    bar.finished("failed", ran=True)
    bar("  mini/c: failed in 4.0 s — boom  [3/4, 4 s]")
    bar.close()
    bar("tcpa study: done in 5.0 s")


def test_study_bar_counts_done_running_reused_failed():
    out, clock = Stream(tty=True), Clock()
    bar = StudyProgress(out, clock=clock, width=300, tick=None)
    clock.t = 0.0
    _study_events(bar)
    text = out.getvalue()
    assert "tcpa study [#####---------------]  1/4  done 0  running 0  reused 1  failed 0" in text
    assert "done 0  running 3  reused 1  failed 0" in text
    assert "tcpa study [###############-----]  3/4  done 1  running 1  reused 1  failed 1" in text
    # the log lines stand above the bar, each on its own line; the bar ends with a newline
    assert text.startswith("tcpa study: 4 variants of 1 studies on 2 workers (1 threads each)\n" + CLEAR)
    assert CLEAR + "  mini/c: failed in 4.0 s — boom  [3/4, 4 s]\ntcpa study [" in text
    assert text.endswith("failed 1  0s\ntcpa study: done in 5.0 s\n")


def test_study_without_a_terminal_prints_the_plain_lines_only():
    out = Stream(tty=False)
    _study_events(StudyProgress(out, tick=None))
    assert out.getvalue() == ("tcpa study: 4 variants of 1 studies on 2 workers (1 threads each)\n"
                              "  mini/a: reused  [1/4, 0 s]\n  mini/b: done in 3.0 s  [2/4, 3 s]\n"
                              "  mini/c: failed in 4.0 s — boom  [3/4, 4 s]\ntcpa study: done in 5.0 s\n")
    lines = []
    _study_events(StudyProgress(Stream(tty=True), write=lines.append, live=False))  # a log function
    assert lines[1] == "  mini/a: reused  [1/4, 0 s]" and len(lines) == 5


def test_study_bar_ticks_between_events():
    import time

    out, clock = Stream(tty=True), Clock()
    bar = StudyProgress(out, clock=clock, width=300, tick=0.01)
    bar.begin(2)
    bar.submitted()
    clock.t = 65.0
    deadline = time.monotonic() + 5
    while "1m05s" not in out.getvalue() and time.monotonic() < deadline:
        time.sleep(0.01)
    ticked = out.getvalue()  # redrawn by the ticker, not by an event
    bar.close()
    assert "running 1  reused 0  failed 0  1m05s" in ticked
    assert out.getvalue().endswith("\n")

"""Progress off a terminal: a plain line every few seconds (runs done, rate, ETA), nothing for a short job."""

from __future__ import annotations

import io

from colony_abm.batch import progress


class Clock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


def test_a_line_every_few_seconds_with_the_runs_done_the_rate_and_the_eta():
    out, clock = io.StringIO(), Clock()
    with progress.Lines(1000, 0, "cascade", every=5.0, file=out, clock=clock) as lines:
        for _ in range(12):  # 10 runs a second
            clock.now += 1.0
            lines.update(10)
    assert out.getvalue().splitlines() == [
        "cascade: 50/1000 runs (5.0 %), 10.0 runs/s, ETA 1 min 35 s",
        "cascade: 100/1000 runs (10.0 %), 10.0 runs/s, ETA 1 min 30 s",
        "cascade: 120/1000 runs (12.0 %), 10.0 runs/s, ETA 1 min 28 s",  # the last, on closing
    ]


def test_a_resumed_job_s_rate_counts_only_this_session_s_runs():
    out, clock = io.StringIO(), Clock()
    lines = progress.Lines(100, 60, "job", every=1.0, file=out, clock=clock)
    clock.now += 4.0
    lines.update(8)
    assert out.getvalue() == "job: 68/100 runs (68.0 %), 2.0 runs/s, ETA 16 s\n"


def test_a_job_shorter_than_the_interval_writes_nothing():
    out, clock = io.StringIO(), Clock()
    with progress.Lines(10, 0, "short", every=5.0, file=out, clock=clock) as lines:
        clock.now += 2.0
        lines.update(10)
    assert out.getvalue() == ""


def test_off_a_terminal_the_default_is_lines_and_false_shows_nothing(monkeypatch):
    monkeypatch.setattr("sys.stderr", io.StringIO())  # not a terminal
    assert isinstance(progress.bar(10, 0, "x"), progress.Lines)
    assert progress.bar(10, 0, "x", enabled=False).disable


def test_a_postfix_as_tqdm_takes_one_is_shown_after_the_counts():
    out, clock = io.StringIO(), Clock()
    with progress.Lines(100, 0, "tune", every=5.0, file=out, clock=clock) as lines:
        lines.set_postfix_str("trial 3: 1.25; best 1.2 (trial 1)", refresh=False)
        clock.now += 5.0
        lines.update(20)
    assert out.getvalue().splitlines()[0] == ("tune: 20/100 runs (20.0 %), 4.0 runs/s, ETA 20 s; "
                                              "trial 3: 1.25; best 1.2 (trial 1)")

"""The speed check's choice of CPU: per-CPU idle shares from /proc/stat counters (proc(5))."""

from __future__ import annotations

import pytest

from reproduce.grid.idle_cpu import cpu_ticks, idle_shares, idlest_cpu

# user nice system idle iowait irq softirq steal guest guest_nice
BEFORE = """cpu  300 0 30 300 10 0 0 0 0 0
cpu0 100 0 10 100 10 0 0 0 0 0
cpu1 200 0 20 200 0 0 0 0 0 0
intr 12345 0 0
ctxt 999
"""
# cpu0 then ran 90 busy ticks and 10 idle (1 of them iowait); cpu1 10 busy and 90 idle
AFTER = """cpu  400 0 30 399 11 0 0 0 0 0
cpu0 190 0 10 109 11 0 0 0 0 0
cpu1 210 0 20 290 0 0 0 0 0 0
intr 12399 0 0
"""


def test_ticks_are_read_per_cpu_and_the_summary_line_is_skipped():
    assert cpu_ticks(BEFORE) == {0: (110, 220), 1: (200, 420)}


def test_idle_share_is_idle_plus_iowait_over_all_ticks_between_readings():
    shares = idle_shares(cpu_ticks(BEFORE), cpu_ticks(AFTER))
    assert shares == {0: pytest.approx(10 / 100), 1: pytest.approx(90 / 100)}
    assert idle_shares({0: (5, 9)}, {0: (5, 9)}) == {0: 1.0}  # no tick passed


def test_the_idlest_allowed_cpu_is_chosen(tmp_path, monkeypatch):
    path = tmp_path / "stat"
    texts = iter([BEFORE, AFTER])

    def sleep(_s):
        path.write_text(next(texts))
    path.write_text(next(texts))
    monkeypatch.setattr("reproduce.grid.idle_cpu.time.sleep", sleep)
    assert idlest_cpu({0, 1}, path=str(path)) == 1
    path.write_text(BEFORE)
    texts = iter([AFTER])
    assert idlest_cpu({0}, path=str(path)) == 0  # only cpu0 allowed
    assert idlest_cpu({3, 5}, path=str(tmp_path / "missing")) == 3  # unreadable: the lowest

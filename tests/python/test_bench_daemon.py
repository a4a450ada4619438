"""softarm bench --daemon's figures from the bus (softarm.bench.daemon.pair_frames, the
latency table and the target line), on hand-made receive times with known answers.

The run itself (a 60 s wall-clock daemon against the plant) is a benchmark, not a
test; what is tested here is that its arithmetic says what happened.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from softarm.bench import daemon as bench

MS = 1_000_000  # ns


def test_each_frame_pairs_with_the_first_command_that_used_it():
    r = bench.Results()
    t0 = 1_800_000_000_000 * 1000  # ns on CLOCK_REALTIME
    published = [(t0, 100), (t0 + 4 * MS, 104), (t0 + 4 * MS + 5, 104),  # a duplicate datagram: once
                 (t0 + 8 * MS, 108)]                                    # never used
    commands = [
        (t0 + 60_000, (t0 + 100_000) // 1000, 100),           # early: on the wire before its deadline
        (t0 + 1 * MS + 20_000, (t0 + 1 * MS) // 1000, 100),   # later use of the same frame: ignored
        (t0 + 4 * MS + 700_000, (t0 + 4 * MS + 650_000) // 1000, 104),  # waited for a deadline
        (t0 + 9 * MS, (t0 + 9 * MS) // 1000, 0),              # no frame yet
    ]
    bench.pair_frames(r, published, commands)
    assert r.frames == 3 and r.frames_used == 2
    assert sorted(r.latencies_ns.tolist()) == [60_000, 700_000]
    assert r.early_ns.tolist() == [60_000]
    assert r.waits_ns.tolist() == [650_000] and r.tick_parts_ns.tolist() == [50_000]


def test_a_command_seen_before_its_frame_does_not_pair():
    r = bench.Results()
    bench.pair_frames(r, [(5 * MS, 7)], [(4 * MS, 3_000, 7)])
    assert r.frames == 1 and r.frames_used == 0 and r.latencies_ns.size == 0


def _results(latencies_us, overruns: int, ticks: int) -> bench.Results:
    r = bench.Results()
    r.latencies_ns = np.array(latencies_us, dtype=np.int64) * 1000
    r.early_ns = r.latencies_ns[: len(latencies_us) // 2]
    r.waits_ns = r.tick_parts_ns = np.empty(0, dtype=np.int64)
    r.status = SimpleNamespace(overruns=overruns)
    return r


def test_the_target_line_says_met_only_when_every_figure_is_within_it():
    quick = [60] * 990 + [200] * 10  # p50 60, p99 200 µs
    assert "**met**" in bench._target_line(_results(quick, 1, 10_000), 10_000)
    slow_tail = [60] * 980 + [900] * 20  # p99 900 µs
    assert "**not met**" in bench._target_line(_results(slow_tail, 1, 10_000), 10_000)
    assert "**not met**" in bench._target_line(_results([120] * 1000, 0, 10_000), 10_000)  # p50
    assert "**not met**" in bench._target_line(_results(quick, 11, 10_000), 10_000)  # 0.11 % missed


def test_the_latency_table_parts_early_ticks_and_splits_only_without_them():
    r = _results([60, 70, 80, 90], 0, 100)
    r.waits_ns = np.array([50_000, 60_000], dtype=np.int64)
    r.tick_parts_ns = np.array([30_000, 30_000], dtype=np.int64)
    text = "\n".join(bench._latency_table(r))
    assert "before its tick's deadline (2 frames)" in text and "after it (2 frames)" in text
    assert "waiting for the next tick" not in text
    r.early_ns = np.empty(0, dtype=np.int64)
    text = "\n".join(bench._latency_table(r))
    assert "waiting for the next tick" in text and "before its tick's deadline" not in text

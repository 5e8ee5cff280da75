"""Chunk sizes: guided toward the end, never so small that the round trip dominates."""

from __future__ import annotations

import itertools

import pytest

from colony_abm.batch.chunking import MAX_CHUNK, MAX_FLOOR, Chunking, round_trip
from colony_abm.batch.executors import SerialExecutor


def _take(chunking: Chunking, todo: int) -> list[int]:
    sizes = []
    for size in chunking.sizes():
        sizes.append(min(size, todo - sum(sizes)))
        if sum(sizes) >= todo:
            return sizes
    raise AssertionError("unreachable")


def test_guided_chunks_shrink_toward_the_end_and_cover_every_run():
    sizes = _take(Chunking(1000, 2), 1000)
    assert sum(sizes) == 1000
    assert sizes[0] == MAX_CHUNK and sizes[-1] == 1
    assert all(a >= b for a, b in itertools.pairwise(sizes))


def test_before_any_chunk_comes_back_the_floor_is_one():
    assert Chunking(100, 2, latency=0.012).floor == 1


def test_the_floor_keeps_the_round_trip_at_two_percent_of_a_chunk():
    chunking = Chunking(200, 2, latency=0.012)
    chunking.observe(10, 0.4)  # 40 ms a run: a 12 ms round trip needs 15 runs to be 2 %
    assert chunking.floor == 15
    sizes = _take(chunking, 200)
    assert min(sizes[:-1]) == 15 and sum(sizes) == 200  # only the last may be cut short


def test_a_fast_executor_keeps_guided_chunks_down_to_one():
    chunking = Chunking(200, 2, latency=0.0005)
    chunking.observe(10, 0.4)
    assert chunking.floor == 1
    assert _take(chunking, 200)[-1] == 1


def test_very_short_runs_on_a_slow_executor_stop_at_the_largest_floor():
    chunking = Chunking(10_000, 2, latency=1.0)
    chunking.observe(100, 0.001)
    assert chunking.floor == MAX_FLOOR


def test_a_fixed_size_overrides_the_rules():
    chunking = Chunking(10, 2, latency=1.0, fixed=3)
    chunking.observe(1, 0.001)
    assert _take(chunking, 10) == [3, 3, 3, 1]
    with pytest.raises(ValueError, match="positive integer"):
        Chunking(10, 2, fixed=0)


def test_the_round_trip_of_the_serial_executor_is_measured():
    assert 0.0 <= round_trip(SerialExecutor()) < 0.01

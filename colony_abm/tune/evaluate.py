"""A trial's runs of the colony: split over the executor's workers, gathered into one result."""

from __future__ import annotations

from concurrent.futures import Executor

from colony_abm.batch.experiment import Output, Run
from colony_abm.batch.worker import Chunk, ChunkResult, run_chunk
from colony_abm.config import Scenario


class ColonyEvaluator:
    """Runs a trial's runs of ``base`` (their factors are scenario overrides) on ``executor``."""

    def __init__(self, base: Scenario, executor: Executor, workers: int) -> None:
        self.base, self.executor, self.workers = base, executor, max(1, workers)

    def __call__(self, runs: list[Run]) -> ChunkResult:
        size = -(-len(runs) // self.workers)
        futures = [self.executor.submit(run_chunk, Chunk(self.base, Output(), runs[i:i + size]))
                   for i in range(0, len(runs), size)]
        merged = ChunkResult()
        for future in futures:
            result = future.result()
            merged.rows += result.rows
            merged.errors += result.errors
            merged.seconds += result.seconds
            if result.stopped:
                raise KeyboardInterrupt  # a worker was stopped: the trial is redone on resume
        merged.rows.sort(key=lambda row: row["run"])
        return merged

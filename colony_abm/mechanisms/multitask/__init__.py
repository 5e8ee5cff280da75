"""Allocation among several tasks: an idle robot chooses idle or one of K tasks.

The contract (:mod:`.contract`) extends the single-task one to K tasks; one
module per mechanism: the negative-feedback game (:mod:`.negative_feedback`,
its equilibrium in :mod:`.equilibrium`), per-task response thresholds
(:mod:`.response_threshold`), the positive-feedback game
(:mod:`.positive_feedback`) and the central assignment to tasks
(:mod:`.centralised`); :mod:`.check` is the public checker of the contract.
"""

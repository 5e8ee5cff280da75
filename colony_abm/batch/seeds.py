"""Run keys and run seeds: what names a run, and the rule that seeds it.

A run is named by its *key*: its factor values and its replicate index, as
compact JSON with the factor names sorted, e.g.
``{"recruit.count":3,"robots.count":12,"replicate":7}``. The key does not
depend on the order factors are listed in, on which worker runs it, or when.

The seed rule: the key is hashed (SHA-256) into eight 32-bit words, and

    child = SeedSequence(root_seed, spawn_key=words)
    seed  = the first 64-bit word of child.generate_state, shifted to 63 bits

The run's generator is then ``default_rng(SeedSequence(seed))``, exactly what
``colony_abm.run(scenario, seed=seed)`` and ``colony-abm run --seed SEED``
build, so any row of a summary table can be replayed on its own from its
``seed`` column. Because the child comes from the key and not from a
position (``spawn(n)``), a run keeps its seed when replicates are added,
when factor levels are added, and when the runs are reordered; it changes
when its own factor values, its replicate index or the root seed change
(adding a new factor changes every key, since a key names all the factors).

Common random numbers: an experiment may name factors that do not enter the
seed (``common_random_numbers = ["mechanism", "tuning"]``). The key still
names every factor (it stays unique), but the seed is computed from the
*seed key*, the key without those factors, so runs that differ only in them
share their seed: the same source layout and the same stream of draws from
the start. With no such factors the seed key is the key (today's rule, so
existing stores keep their seeds).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Collection, Mapping
from typing import Any

import numpy as np

REPLICATE = "replicate"


def run_key(factors: Mapping[str, Any], replicate: int) -> str:
    """The stable key of a run: sorted factor values plus the replicate index, as JSON."""
    named = {name: factors[name] for name in sorted(factors)}
    named[REPLICATE] = int(replicate)
    return json.dumps(named, separators=(",", ":"), sort_keys=False, ensure_ascii=True)


def seed_key(factors: Mapping[str, Any], replicate: int, common: Collection[str] = ()) -> str:
    """The key the seed is computed from: the run key without the ``common`` factors."""
    return run_key({k: v for k, v in factors.items() if k not in common}, replicate)


def key_words(key: str) -> tuple[int, ...]:
    """The key hashed into eight 32-bit words (a SeedSequence spawn key)."""
    digest = hashlib.sha256(key.encode("utf-8")).digest()
    return tuple(int.from_bytes(digest[i:i + 4], "little") for i in range(0, 32, 4))


def run_seed(root_seed: int, key: str) -> int:
    """The 63-bit integer seed of the run named ``key`` under ``root_seed``."""
    child = np.random.SeedSequence(root_seed, spawn_key=key_words(key))
    return int(child.generate_state(1, np.uint64)[0] >> np.uint64(1))


def stream(root_seed: int, purpose: str) -> np.random.Generator:
    """A generator for one experiment-level purpose (e.g. scrambling a Sobol design)."""
    return np.random.default_rng(np.random.SeedSequence(root_seed, spawn_key=key_words(purpose)))

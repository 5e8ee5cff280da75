"""Values remembered for the very object they were computed from (a batch reuses one scenario per design point).

Rules: a memo maps ``id(obj)`` to ``(obj, value)``, so holding the object keeps its id from being
reused while remembered, and an equal but distinct object never gets another's value; the last
``kept`` objects are remembered, the oldest forgotten first.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

V = TypeVar("V")


def by_identity(memo: dict[int, tuple[Any, Any]], obj: Any, compute: Callable[[], V], kept: int = 16) -> V:
    """``compute()``, remembered in ``memo`` for this very ``obj`` (see the module's rules)."""
    hit = memo.get(id(obj))
    if hit is not None and hit[0] is obj:
        return hit[1]
    value = compute()
    if len(memo) >= kept:
        memo.pop(next(iter(memo)), None)  # the oldest (None: another thread took it first)
    memo[id(obj)] = (obj, value)
    return value

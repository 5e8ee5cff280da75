"""The progress bar of a batch: runs done, rate and ETA, on stderr when it is a terminal."""

from __future__ import annotations

import sys

from tqdm import tqdm


def bar(total: int, initial: int, label: str, enabled: bool | None = None) -> tqdm:
    """A bar over ``total`` runs of which ``initial`` were already done; quiet off a terminal."""
    if enabled is None:
        enabled = sys.stderr.isatty()
    return tqdm(total=total, initial=initial, desc=label, unit="run", disable=not enabled,
                file=sys.stderr, dynamic_ncols=True, smoothing=0.1)

"""What a matplotlib Axes holds, as plain data: two drawings compare equal when they drew the same."""

from __future__ import annotations

import numpy as np
from matplotlib.axes import Axes


def drawn(ax: Axes) -> list[tuple]:
    """Every line, collection and patch of ``ax`` (kind, data, colour), in drawing order; texts left out."""
    out: list[tuple] = []
    for line in ax.get_lines():
        out.append(("line", np.asarray(line.get_xydata()).round(9).tolist(), str(line.get_color()),
                    line.get_label()))
    for collection in ax.collections:
        out.append(("collection", np.asarray(collection.get_offsets()).round(9).tolist(),
                    np.asarray(collection.get_facecolor()).round(6).tolist()))
    for patch in ax.patches:
        where = patch.get_patch_transform().transform(patch.get_path().vertices)  # data coordinates
        out.append(("patch", type(patch).__name__, np.asarray(where).round(6).tolist(),
                    np.asarray(patch.get_facecolor()).round(6).tolist()))
    return out

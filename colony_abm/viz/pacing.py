"""Why a click while playing could stall the page, and the rule that prevents it.

Mesa's play thread loops: sleep ``play_interval``, step, ``force_update()``.
The update renders in the play thread itself, unless another thread holds the
render lock: then reacton only marks that a new pass is needed, and the
thread that holds the lock renders it. A click (Recruit, a slider) renders
in the thread that handles it. If a pass of the page (two matplotlib
figures: about 0.1 to 0.3 s) takes longer than the play thread's sleep plus
a step (50 ms plus a few), the play thread marks a new pass during every pass
of the clicking thread, which renders on and on: time stands still on the
page, and after 100 passes reacton raises "Too many renders triggered ...
another thread changes state during every render pass" (issue 18's stall;
reproduced in tests/test_viz_page.py by clicking while playing).

The rule: a step waits until no other thread is rendering the page
(:func:`wait_for_render`, on reacton's render lock). The clicking thread's
pass then ends with no new mark, it lets the lock go, and the play thread
goes on stepping and rendering by itself. The page does not play slower:
the play thread only waits while a pass it would have had to wait for anyway
is drawn.
"""

from __future__ import annotations

import threading

import reacton.core

RenderLock = threading.Lock


def render_lock() -> RenderLock | None:
    """The render lock of the page being rendered now (call it from a component), or None outside one."""
    rc = reacton.core.get_render_context(required=False)
    return getattr(rc, "thread_lock", None)


def wait_for_render(lock: RenderLock | None) -> None:
    """Return once no thread holds ``lock`` (at once if None; never holds it)."""
    if lock is not None:
        with lock:
            pass

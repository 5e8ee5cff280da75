"""The bad-input contract, as a helper the tests share.

A command given bad input exits 2 (or 3 where ``--resume`` completes the
work), prints exactly one line on stderr starting ``colony-abm: error:`` (or
naming the stop), prints no traceback and writes nothing.
"""

from __future__ import annotations

import os
from pathlib import Path

from colony_abm.commands.main import main


def snapshot(root: Path) -> dict[str, int]:
    """Every path under ``root`` with its size (a link counted as itself)."""
    out = {}
    for folder, dirs, files in os.walk(root):
        for name in dirs + files:
            path = Path(folder) / name
            out[str(path.relative_to(root))] = path.lstat().st_size if not path.is_dir() else -1
    return out


def refused(argv: list[str], capsys, root: Path, status: int = 2) -> str:
    """Run the command in-process; assert the contract; return the one line."""
    before = snapshot(root)
    got = main(argv)
    captured = capsys.readouterr()
    err = captured.err
    assert got == status, f"{argv}: exit {got}, stderr {err!r}"
    assert err.count("\n") == 1 and err.endswith("\n"), f"{argv}: not one line: {err!r}"
    assert "Traceback" not in err + captured.out
    assert err.startswith("colony-abm: ")
    assert snapshot(root) == before, f"{argv}: wrote {set(snapshot(root)) ^ set(before)}"
    return err

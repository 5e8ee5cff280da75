"""Modules executed at first use: a stand-in in ``sys.modules`` until an attribute is read.

A package's ``__init__`` may import subpackages that none of this project's runs call (Mesa's
imports its grids and continuous spaces, and through them SciPy's spatial module): a process
that must start fast can put a stand-in for each into ``sys.modules`` first (:func:`defer`).
The rules:

- ``import a.b`` and ``import a.b as c`` bind the stand-in without executing it (the import
  system finds it in ``sys.modules`` and reads only its ``__spec__`` and ``__name__``);
- reading any other attribute (``a.b.X``, ``from a.b import X``, importing a submodule
  ``a.b.c``, which reads ``__path__``) executes the module's code once, in the stand-in itself,
  which becomes an ordinary module: what it holds is what a plain import gives;
- a module already imported, or one that cannot be found, is left alone;
- with ``alone=True``, a deferred package's submodules import on their own, without running the
  package's ``__init__`` (its ``__path__`` is set at once): for a package whose one extension
  module is wanted early (Numba's check that BLAS exists imports ``scipy.linalg.cython_blas``,
  and with it all of ``scipy.linalg``).
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
import types
from collections.abc import Iterable
from typing import Any


class _Deferred(types.ModuleType):
    """A module whose code runs the first time one of its attributes is missing (see the module's rules)."""

    def __getattr__(self, attr: str) -> Any:
        spec: Any = self.__spec__  # set by defer(), with its loader
        self.__class__ = types.ModuleType  # type: ignore[assignment]  # from now on an ordinary module
        if spec.submodule_search_locations is not None:
            self.__path__ = spec.submodule_search_locations
        spec._initializing = True  # as the import system marks a module being executed
        try:
            spec.loader.exec_module(self)
        finally:
            spec._initializing = False
        return getattr(self, attr)


def defer(package: str, names: Iterable[str], alone: bool = False) -> list[str]:
    """Put a stand-in for each submodule ``package.name`` into ``sys.modules``; the names deferred.

    ``package`` itself is found but not imported (its ``__init__`` runs later, at its own import);
    ``alone``: the submodules of a deferred package import without it (the module's rules).
    """
    parent = importlib.util.find_spec(package)
    if parent is None or parent.submodule_search_locations is None:
        return []
    done = []
    for name in names:
        full = f"{package}.{name}"
        if full in sys.modules:
            continue
        spec = importlib.machinery.PathFinder.find_spec(full, list(parent.submodule_search_locations))
        if spec is None or spec.loader is None:
            continue
        module = importlib.util.module_from_spec(spec)
        if not alone:
            module.__dict__.pop("__path__", None)  # a submodule's import reads it: that executes the package
        module.__class__ = _Deferred
        sys.modules[full] = module
        done.append(full)
    return done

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
- a top-level package is deferred the same way (:func:`defer_package`: pandas in a batch's
  forkserver, whose workers build no table unless the batch keeps them);
- with ``alone=True``, a deferred package's submodules import on their own, without running the
  package's ``__init__`` (its ``__path__`` is set at once): for a package whose one extension
  module is wanted early (Numba's check that BLAS exists imports ``scipy.linalg.cython_blas``,
  and with it all of ``scipy.linalg``).
"""

from __future__ import annotations

import importlib.abc
import importlib.machinery
import importlib.util
import sys
import types
from collections.abc import Iterable
from typing import Any, ClassVar


class _Deferred(types.ModuleType):
    """A module whose code runs the first time one of its attributes is missing (see the module's rules)."""

    def __getattr__(self, attr: str) -> Any:
        spec: Any = self.__spec__  # set by defer(), with its loader
        self.__class__ = types.ModuleType  # type: ignore[assignment]  # from now on an ordinary module
        if spec.submodule_search_locations is not None:
            self.__path__ = spec.submodule_search_locations
        before = set(sys.modules)
        spec._initializing = True  # as the import system marks a module being executed
        try:
            spec.loader.exec_module(self)
        finally:
            spec._initializing = False
        if attr == "__path__":  # a submodule's import: the module it was importing may be among these
            _Imported.names.update(set(sys.modules) - before)
        return getattr(self, attr)


class _Imported(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """The import system's second import of a submodule that the deferred package's own code imported.

    Importing ``a.b`` while ``a`` is a stand-in reads ``a.__path__`` after the import system has looked
    ``a.b`` up in ``sys.modules``: ``a`` then runs, and may import ``a.b`` itself, and the import system
    would run ``a.b`` a second time (a second module, a second copy of its classes). First on
    ``sys.meta_path``, this finder hands such a name back as the module already loaded, once.
    """

    names: ClassVar[set[str]] = set()  # imported while a stand-in ran for a submodule's import, not yet asked for

    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> importlib.machinery.ModuleSpec | None:
        if fullname not in self.names or fullname not in sys.modules:
            return None
        self.names.discard(fullname)
        return importlib.machinery.ModuleSpec(fullname, self, loader_state=sys.modules[fullname].__spec__)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        return sys.modules[spec.name]

    def exec_module(self, module: types.ModuleType) -> None:
        spec: Any = module.__spec__  # this finder's, which the import system has just set
        module.__spec__ = spec.loader_state  # its own spec back


def _guard() -> None:
    """Put :class:`_Imported` first on ``sys.meta_path`` (once)."""
    if not any(isinstance(finder, _Imported) for finder in sys.meta_path):
        sys.meta_path.insert(0, _Imported())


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
        if _stand_in(full, spec, alone):
            done.append(full)
    return done


def defer_package(name: str) -> bool:
    """Put a stand-in for the top-level package ``name`` into ``sys.modules``; whether it was deferred.

    Its ``__init__`` runs at the first read of one of its attributes, ``__path__`` included (importing
    any of its submodules reads it).
    """
    if name in sys.modules or "." in name:
        return False
    return _stand_in(name, importlib.machinery.PathFinder.find_spec(name), alone=False)


def _stand_in(full: str, spec: importlib.machinery.ModuleSpec | None, alone: bool) -> bool:
    """The module of ``spec`` as a stand-in under ``full`` in ``sys.modules``; False if it cannot be found."""
    if spec is None or spec.loader is None:
        return False
    module = importlib.util.module_from_spec(spec)
    if not alone:
        module.__dict__.pop("__path__", None)  # a submodule's import reads it: that executes the package
    module.__class__ = _Deferred
    sys.modules[full] = module
    _guard()
    return True

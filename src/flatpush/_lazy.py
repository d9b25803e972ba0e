"""Attributes of a package that import their modules on first use (PEP 562).

``import flatpush`` then costs numpy and little else; scipy, shapely, CasADi and the
planner load when a name that needs them is first used.

A package's public names are listed once, in its stub ``__init__.pyi``, as re-exports
(``from .paths import BSplinePath as BSplinePath``). Type checkers read the stub; at run
time :func:`lazy_package` reads the same lines, loads each name's module when the name is
first asked for, and gives the package's ``__all__``.

Some names are a function in a module of the same name (``flatpush.simulate``,
``flatpush.planning.replan``). Importing such a module binds it as the package's
attribute, which would hide the function; the package keeps the function instead, as an
eager ``from .simulate import simulate`` does.
"""

from __future__ import annotations

import ast
import importlib
import sys
import types
from collections.abc import Mapping
from pathlib import Path
from typing import Any

__all__ = ["lazy_package", "stub_exports"]


class _LazyPackage(types.ModuleType):
    """A package module whose listed names load on first use."""

    _lazy_names: Mapping[str, str]

    def __getattr__(self, name: str) -> Any:
        module = self._lazy_names.get(name)
        if module is None:
            raise AttributeError(f"module {self.__name__!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module, self.__name__), name)
        super().__setattr__(name, value)
        return value

    def __setattr__(self, name: str, value: Any) -> None:
        if isinstance(value, types.ModuleType) and self._lazy_names.get(name) == f".{name}":
            value = getattr(value, name)  # the function, not its module of the same name
        super().__setattr__(name, value)

    def __dir__(self) -> list[str]:
        return sorted({*super().__dir__(), *self._lazy_names})


def stub_exports(stub: str | Path) -> dict[str, str]:
    """The names a package stub re-exports, each with its module relative to the package:
    every ``from .module import name as name`` (or ``..module``, a sibling package's) of
    ``stub``."""
    tree = ast.parse(Path(stub).read_text(encoding="utf-8"))
    out: dict[str, str] = {}
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and node.level >= 1 and node.module:
            for alias in node.names:
                if alias.asname == alias.name:  # a stub re-exports only ``name as name``
                    out[alias.name] = "." * node.level + node.module
    return out


def lazy_package(package: str) -> list[str]:
    """Make ``package`` (already in ``sys.modules``) load the names of its stub
    ``__init__.pyi`` when each is first asked for; those it holds already (imported
    eagerly) stay. Returns the names, sorted, for the package's ``__all__``."""
    module = sys.modules[package]
    names = stub_exports(Path(str(module.__file__)).with_suffix(".pyi"))
    lazy = {name: where for name, where in names.items() if name not in module.__dict__}
    module.__class__ = _LazyPackage
    object.__setattr__(module, "_lazy_names", lazy)
    return sorted(names)

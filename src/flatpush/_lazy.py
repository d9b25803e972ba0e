"""Attributes of a package that import their modules on first use (PEP 562).

``import flatpush`` then costs numpy and little else; scipy, shapely, CasADi and the
planner load when a name that needs them is first used.

Some names are a function in a module of the same name (``flatpush.simulate``,
``flatpush.planning.replan``). Importing such a module binds it as the package's
attribute, which would hide the function; the package keeps the function instead, as an
eager ``from .simulate import simulate`` does.
"""

from __future__ import annotations

import importlib
import sys
import types
from collections.abc import Mapping
from typing import Any

__all__ = ["lazy_package"]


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


def lazy_package(package: str, names: Mapping[str, str]) -> None:
    """Make ``package`` (already in ``sys.modules``) load ``names[name]``, a module relative
    to it, when ``name`` is first asked for."""
    module = sys.modules[package]
    module.__class__ = _LazyPackage
    object.__setattr__(module, "_lazy_names", dict(names))

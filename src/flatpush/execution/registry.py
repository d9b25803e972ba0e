"""The controllers by name: what ``flatpush execute --controller`` accepts."""

from __future__ import annotations

from ..errors import InvalidInputError
from .controllers import Controller, FlatnessController, HybridController, OpenLoop, TVLQRController
from .flat_mpc import FlatMPCController
from .mpc import MPCController

__all__ = ["CONTROLLER_NAMES", "DEFAULT_CONTROLLER", "make_controller"]

_CONTROLLERS: dict[str, type[Controller]] = {
    MPCController.name: MPCController,
    OpenLoop.name: OpenLoop,
    FlatnessController.name: FlatnessController,
    TVLQRController.name: TVLQRController,
    HybridController.name: HybridController,
    FlatMPCController.name: FlatMPCController,
}

#: Names accepted by :func:`make_controller` (and ``flatpush execute --controller``).
CONTROLLER_NAMES: tuple[str, ...] = tuple(_CONTROLLERS)

#: The controller of ``flatpush execute`` and :func:`~flatpush.execution.execute.execute`.
DEFAULT_CONTROLLER = MPCController.name


def make_controller(name: str) -> Controller:
    """A controller by name, with its default settings.

    Parameters
    ----------
    name : str
        One of :data:`CONTROLLER_NAMES`.

    Examples
    --------
    >>> make_controller("flatness").name
    'flatness'
    >>> make_controller("pid")
    Traceback (most recent call last):
    ...
    flatpush.errors.InvalidInputError: controller: expected one of mpc, open_loop, flatness, tvlqr, hybrid, flat_mpc, got 'pid'
    """
    if name not in _CONTROLLERS:
        raise InvalidInputError(f"controller: expected one of {', '.join(CONTROLLER_NAMES)}, got {name!r}")
    return _CONTROLLERS[name]()

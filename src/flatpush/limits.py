"""Limits on the pusher's motion: speed, turn rate and their accelerations."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

from ._validate import check_array, check_positive
from .errors import InvalidInputError

__all__ = ["DRIVES", "Drive", "Limits"]

Drive = Literal["unicycle", "holonomic"]
#: How the pusher moves: a unicycle drives along its heading and turns at a bounded rate; a
#: holonomic disk moves in any direction, with no heading.
DRIVES: tuple[Drive, ...] = ("unicycle", "holonomic")


@dataclass(frozen=True)
class Limits:
    """Limits on the pusher's unicycle inputs ``(v_p, omega_p)`` and their time rates.

    The one limits type of flatpush: step 2 times paths under them, the joint stage and
    the verification check them, and the controllers saturate their commands to them.
    A scenario's :attr:`PusherSpec.limits <flatpush.scenario.PusherSpec.limits>`
    gives them.

    A holonomic pusher (:meth:`holonomic`) has no heading: its velocity ``(xdot_p, ydot_p)``
    may turn at any rate, so ``max_turn_rate`` is infinite, and ``max_accel`` bounds its
    whole acceleration vector, ``sqrt((d v_p / dt)^2 + (v_p omega_p)^2)``, with ``v_p``
    its speed and ``omega_p`` the turn rate of its velocity.

    Parameters
    ----------
    max_speed : float
        ``|v_p| <= max_speed`` [m/s], > 0.
    max_turn_rate : float
        ``|omega_p| <= max_turn_rate`` [rad/s], > 0.
    max_accel : float, optional
        ``|d v_p / dt| <= max_accel`` [m/s^2], > 0; None for no limit.
    max_angular_accel : float, optional
        ``|d omega_p / dt| <= max_angular_accel`` [rad/s^2], > 0; None for no limit.
    drive : {'unicycle', 'holonomic'}
        How the pusher moves (:data:`DRIVES`).

    Examples
    --------
    >>> Limits(2.0, 1.5).has_accel_limits
    False
    >>> lim = Limits(2.0, 1.0, max_accel=1.0)
    >>> lim.has_accel_limits
    True
    >>> lim.saturate([3.0, -2.0], previous=[0.5, 0.0], dt=0.1).tolist()
    [0.6, -1.0]
    >>> Limits.holonomic(2.0, 4.0).max_turn_rate
    inf
    """

    max_speed: float
    max_turn_rate: float
    max_accel: float | None = None
    max_angular_accel: float | None = None
    drive: Drive = "unicycle"

    def __post_init__(self) -> None:
        if self.drive not in DRIVES:
            raise InvalidInputError(f"drive: expected 'unicycle' or 'holonomic', got {self.drive!r}")
        object.__setattr__(self, "max_speed", check_positive("max_speed", self.max_speed))
        if self.is_holonomic:
            for name, value, free in (
                ("max_turn_rate", self.max_turn_rate, math.inf),
                ("max_angular_accel", self.max_angular_accel, None),
            ):
                if value != free:
                    raise InvalidInputError(
                        f"{name}: expected none for a holonomic pusher (it has no heading), got {value!r}"
                    )
        else:
            object.__setattr__(self, "max_turn_rate", check_positive("max_turn_rate", self.max_turn_rate))
        for name in ("max_accel", "max_angular_accel"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, check_positive(name, value))

    @classmethod
    def holonomic(cls, max_speed: float, max_accel: float | None = None) -> Limits:
        """The limits of a holonomic disk: its speed [m/s] and the length of its
        acceleration vector [m/s^2] (None for no limit)."""
        return cls(max_speed, math.inf, max_accel, None, "holonomic")

    @property
    def is_holonomic(self) -> bool:
        """Whether the pusher is a holonomic disk."""
        return self.drive == "holonomic"

    def scaled(self, factor: float) -> Limits:
        """The limits with every bound multiplied by ``factor`` > 0."""

        def times(value: float | None) -> float | None:
            return None if value is None else factor * value

        return Limits(
            factor * self.max_speed,
            factor * self.max_turn_rate,
            times(self.max_accel),
            times(self.max_angular_accel),
            self.drive,
        )

    @property
    def has_accel_limits(self) -> bool:
        """Whether any acceleration limit is set (then the reachability pass is needed)."""
        return self.max_accel is not None or self.max_angular_accel is not None

    def saturate(
        self,
        command: npt.ArrayLike,
        previous: npt.ArrayLike | None = None,
        dt: float | None = None,
        allow_reverse: bool = False,
    ) -> NDArray[np.float64]:
        """Clip ``(v_p, omega_p)`` to the limits; the rate bounds need ``previous`` and ``dt``.

        ``v_p >= 0`` unless ``allow_reverse`` (a detached pusher may back up).
        """
        u = np.array(command, dtype=np.float64).reshape(2)
        lo_v = -self.max_speed if allow_reverse else 0.0
        lo = np.array([lo_v, -self.max_turn_rate])
        hi = np.array([self.max_speed, self.max_turn_rate])
        if previous is not None and dt is not None:
            prev = np.asarray(previous, dtype=np.float64).reshape(2)
            for j, rate in enumerate((self.max_accel, self.max_angular_accel)):
                if rate is not None:
                    lo[j] = max(lo[j], prev[j] - rate * dt)
                    hi[j] = min(hi[j], prev[j] + rate * dt)
                    if lo[j] > hi[j]:  # previous outside the box: move towards it at the rate
                        lo[j] = hi[j] = float(np.clip(prev[j], lo[j], hi[j]))
        return np.clip(u, lo, hi)

    def violations(
        self, commands: npt.ArrayLike, dt: float, pushing: npt.ArrayLike | None = None, tol: float = 1e-9
    ) -> int:
        """Number of commands (rows of an (n, 2) array) beyond a limit, rates included.

        Where ``pushing`` (one flag per row) is given, a negative ``v_p`` while in contact
        (pulling) counts too; a detached pusher may back up.
        """
        u = check_array("commands", commands, last_dim=2).reshape(-1, 2)
        scale = 1.0 + tol
        bad = (np.abs(u[:, 0]) > self.max_speed * scale) | (np.abs(u[:, 1]) > self.max_turn_rate * scale)
        if pushing is not None:
            bad |= (u[:, 0] < -tol) & np.asarray(pushing, dtype=bool).reshape(-1)
        step = np.diff(u, axis=0, prepend=u[:1])
        for j, rate in enumerate((self.max_accel, self.max_angular_accel)):
            if rate is not None:
                bad |= np.abs(step[:, j]) > rate * dt * scale + tol
        return int(np.count_nonzero(bad))

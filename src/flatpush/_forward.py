"""Forward-mode derivatives of vectorised numpy expressions (dual numbers).

The flat maps of :mod:`flatpush.flatness` are written once for any backend that provides
arithmetic, ``sqrt``, ``sin``, ``cos`` and ``arctan2``. :class:`Dual` is such a backend: it
carries values of shape ``(N,)`` together with their derivatives with respect to ``m``
seed variables, shape ``(m, N)``, so one evaluation of a formula on N samples gives its
value and its Jacobian at every sample. The sequential convex programs of the planner
linearise the flat maps this way at every iterate, at the cost of a few numpy operations
on ``(m, N)`` arrays per term.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = ["Dual", "ops", "seeded", "value", "jacobian"]


class Dual:
    """Values ``v`` (shape ``(N,)``) with derivatives ``d`` (shape ``(m, N)``)."""

    __slots__ = ("d", "v")
    __array_priority__ = 1000.0  # numpy scalars and arrays defer to Dual's operators

    def __init__(self, v: NDArray[np.float64], d: NDArray[np.float64]) -> None:
        self.v = v
        self.d = d

    def __add__(self, other: Any) -> Dual:
        if isinstance(other, Dual):
            return Dual(self.v + other.v, self.d + other.d)
        return Dual(self.v + other, self.d)

    __radd__ = __add__

    def __sub__(self, other: Any) -> Dual:
        if isinstance(other, Dual):
            return Dual(self.v - other.v, self.d - other.d)
        return Dual(self.v - other, self.d)

    def __rsub__(self, other: Any) -> Dual:
        return Dual(other - self.v, -self.d)

    def __neg__(self) -> Dual:
        return Dual(-self.v, -self.d)

    def __mul__(self, other: Any) -> Dual:
        if isinstance(other, Dual):
            return Dual(self.v * other.v, self.d * other.v + other.d * self.v)
        return Dual(self.v * other, self.d * other)

    __rmul__ = __mul__

    def __truediv__(self, other: Any) -> Dual:
        if isinstance(other, Dual):
            inv = 1.0 / other.v
            q = self.v * inv
            return Dual(q, (self.d - other.d * q) * inv)
        return Dual(self.v / other, self.d / other)

    def __rtruediv__(self, other: Any) -> Dual:
        q = other / self.v
        return Dual(q, -self.d * (q / self.v))

    def __pow__(self, exponent: float) -> Dual:
        p = self.v ** (exponent - 1.0)
        return Dual(p * self.v, self.d * (exponent * p))


class _Ops:
    """The functions :func:`flatpush.flatness.flat_expressions` asks of its backend."""

    @staticmethod
    def sqrt(x: Dual) -> Dual:
        r = np.sqrt(x.v)
        return Dual(r, x.d * (0.5 / r))

    @staticmethod
    def sin(x: Dual) -> Dual:
        return Dual(np.sin(x.v), x.d * np.cos(x.v))

    @staticmethod
    def cos(x: Dual) -> Dual:
        return Dual(np.cos(x.v), x.d * -np.sin(x.v))

    @staticmethod
    def arctan2(y: Dual, x: Dual) -> Dual:
        r2 = x.v * x.v + y.v * y.v
        return Dual(np.arctan2(y.v, x.v), (y.d * x.v - x.d * y.v) / r2)


#: The backend namespace of :class:`Dual` (pass as ``ops``).
ops = _Ops()


def seeded(columns: NDArray[np.float64]) -> list[Dual]:
    """Independent variables: one :class:`Dual` per row of ``columns`` (shape ``(m, N)``),
    each with unit derivative along its own seed."""
    m, n = columns.shape
    eye = np.eye(m)
    return [Dual(columns[i], np.repeat(eye[i][:, None], n, axis=1)) for i in range(m)]


def value(x: Dual | float) -> NDArray[np.float64] | float:
    """The value of a :class:`Dual` (a constant as it is)."""
    return x.v if isinstance(x, Dual) else x


def jacobian(x: Dual, m: int, n: int) -> NDArray[np.float64]:
    """The derivatives of ``x`` as an ``(m, n)`` array (zeros for a constant)."""
    return x.d if isinstance(x, Dual) else np.zeros((m, n))

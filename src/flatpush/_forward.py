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

__all__ = ["Dual", "jacobian", "ops", "seeded", "value"]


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


class Dual2:
    """Values ``v`` (shape ``(N,)``) with first derivatives ``d`` (shape ``(m, N)``) and
    second derivatives ``h`` (shape ``(m, m, N)``, or None where they are all zero, as for
    the seeds) with respect to ``m`` seed variables."""

    __slots__ = ("d", "h", "v")
    __array_priority__ = 1000.0

    def __init__(self, v: NDArray[np.float64], d: NDArray[np.float64], h: NDArray[np.float64] | None) -> None:
        self.v = v
        self.d = d
        self.h = h

    def hessian(self) -> NDArray[np.float64]:
        """``h``, zeros where it is None."""
        m, n = self.d.shape
        return np.zeros((m, m, n)) if self.h is None else self.h

    def _chain(self, f: NDArray[np.float64], f1: NDArray[np.float64], f2: NDArray[np.float64]) -> Dual2:
        """``g(self)`` for a function with value ``f`` and derivatives ``f1``, ``f2``."""
        h = _outer(self.d, self.d) * f2
        if self.h is not None:
            h += self.h * f1
        return Dual2(f, self.d * f1, h)

    def __add__(self, other: Any) -> Dual2:
        if isinstance(other, Dual2):
            return Dual2(self.v + other.v, self.d + other.d, _sum(self.h, other.h))
        return Dual2(self.v + other, self.d, self.h)

    __radd__ = __add__

    def __sub__(self, other: Any) -> Dual2:
        if isinstance(other, Dual2):
            return Dual2(
                self.v - other.v, self.d - other.d, _sum(self.h, None if other.h is None else -other.h)
            )
        return Dual2(self.v - other, self.d, self.h)

    def __rsub__(self, other: Any) -> Dual2:
        return Dual2(other - self.v, -self.d, None if self.h is None else -self.h)

    def __neg__(self) -> Dual2:
        return Dual2(-self.v, -self.d, None if self.h is None else -self.h)

    def __mul__(self, other: Any) -> Dual2:
        if isinstance(other, Dual2):
            cross = _outer(self.d, other.d)
            h = cross + cross.transpose(1, 0, 2)
            if self.h is not None:
                h += self.h * other.v
            if other.h is not None:
                h += other.h * self.v
            return Dual2(self.v * other.v, self.d * other.v + other.d * self.v, h)
        return Dual2(self.v * other, self.d * other, None if self.h is None else self.h * other)

    __rmul__ = __mul__

    def reciprocal(self) -> Dual2:
        inv = 1.0 / self.v
        return self._chain(inv, -inv * inv, 2.0 * inv * inv * inv)

    def __truediv__(self, other: Any) -> Dual2:
        if isinstance(other, Dual2):
            return self * other.reciprocal()
        return Dual2(self.v / other, self.d / other, None if self.h is None else self.h / other)

    def __rtruediv__(self, other: Any) -> Dual2:
        return self.reciprocal() * other

    def __pow__(self, exponent: float) -> Dual2:
        p2 = self.v ** (exponent - 2.0)
        p1 = p2 * self.v
        return self._chain(p1 * self.v, exponent * p1, exponent * (exponent - 1.0) * p2)


def _sum(a: NDArray[np.float64] | None, b: NDArray[np.float64] | None) -> NDArray[np.float64] | None:
    """``a + b`` where None stands for zeros."""
    if a is None:
        return b
    return a if b is None else a + b


def _outer(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """``a_i b_j`` per sample, shape (m, m, N), from shapes (m, N)."""
    return a[:, None, :] * b[None, :, :]


class _Ops2:
    """The backend namespace of :class:`Dual2`."""

    @staticmethod
    def sqrt(x: Dual2) -> Dual2:
        r = np.sqrt(x.v)
        return x._chain(r, 0.5 / r, -0.25 / (r * x.v))

    @staticmethod
    def sin(x: Dual2) -> Dual2:
        s = np.sin(x.v)
        return x._chain(s, np.cos(x.v), -s)

    @staticmethod
    def cos(x: Dual2) -> Dual2:
        c = np.cos(x.v)
        return x._chain(c, -np.sin(x.v), -c)

    @staticmethod
    def arctan2(y: Dual2, x: Dual2) -> Dual2:
        r2 = x.v * x.v + y.v * y.v
        fy, fx = x.v / r2, -y.v / r2
        r4 = r2 * r2
        fyy, fxx, fxy = -2.0 * x.v * y.v / r4, 2.0 * x.v * y.v / r4, (y.v * y.v - x.v * x.v) / r4
        d = y.d * fy + x.d * fx
        h = _outer(y.d, y.d) * fyy + _outer(x.d, x.d) * fxx + (_outer(x.d, y.d) + _outer(y.d, x.d)) * fxy
        if y.h is not None:
            h += y.h * fy
        if x.h is not None:
            h += x.h * fx
        return Dual2(np.arctan2(y.v, x.v), d, h)


#: The backend namespace of :class:`Dual2` (pass as ``ops``).
ops2 = _Ops2()


def seeded2(columns: NDArray[np.float64]) -> list[Dual2]:
    """Independent variables with second derivatives: one :class:`Dual2` per row of
    ``columns`` (shape ``(m, N)``)."""
    return [Dual2(x.v, x.d, None) for x in seeded(columns)]

"""Cumulative integrals of smooth scalar functions on an interval, and their inverses."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray

_X, _W = np.polynomial.legendre.leggauss(8)

Integrand = Callable[[NDArray[np.float64]], NDArray[np.float64]]


class CumulativeIntegral:
    """``F(x) = int_{x_0}^{x} f`` by 8-point Gauss-Legendre on cells between ``edges``.

    Put every point where ``f`` is not smooth among the edges; then ``F`` is accurate to
    rounding for smooth pieces. ``inverse`` solves ``F(x) = y`` for increasing ``F`` (``f > 0``).
    """

    def __init__(self, integrand: Integrand, edges: npt.ArrayLike) -> None:
        self.f = integrand
        self.edges = np.unique(np.asarray(edges, dtype=np.float64))
        cells = self._gauss(self.edges[:-1], self.edges[1:])
        self.table = np.concatenate([[0.0], np.cumsum(cells)])

    def _gauss(self, start: NDArray[np.float64], stop: NDArray[np.float64]) -> NDArray[np.float64]:
        half = 0.5 * (stop - start)
        nodes = 0.5 * (start + stop)[:, None] + half[:, None] * _X[None, :]
        values = np.asarray(self.f(nodes), dtype=np.float64).reshape(nodes.shape)
        return (values @ _W) * half

    @property
    def total(self) -> float:
        """The integral over the whole interval."""
        return float(self.table[-1])

    def __call__(self, x: npt.ArrayLike) -> NDArray[np.float64]:
        xs = np.clip(np.asarray(x, dtype=np.float64), self.edges[0], self.edges[-1])
        flat = xs.ravel()
        i = np.clip(np.searchsorted(self.edges, flat, side="right") - 1, 0, self.edges.size - 2)
        return (self.table[i] + self._gauss(self.edges[i], flat)).reshape(xs.shape)

    def inverse(self, y: npt.ArrayLike, iterations: int = 8) -> NDArray[np.float64]:
        """x with ``F(x) = y`` (Newton's method from linear interpolation of the table)."""
        target = np.clip(np.asarray(y, dtype=np.float64), 0.0, self.total)
        x = np.interp(target, self.table, self.edges)
        lo, hi = self.edges[0], self.edges[-1]
        for _ in range(iterations):
            slope = np.asarray(self.f(x), dtype=np.float64)
            step = np.where(slope > 0, (self(x) - target) / np.where(slope > 0, slope, 1.0), 0.0)
            x = np.clip(x - step, lo, hi)
        return x

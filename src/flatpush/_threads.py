"""BLAS on one thread while planning.

The planner's matrices have a few hundred rows at most: a second BLAS thread gains little
on them, and where other work loads the machine (a batch's other worker, say) BLAS
threads that wait for a core make each small product several times slower.
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from functools import cache
from typing import Any

from threadpoolctl import ThreadpoolController

__all__ = ["one_blas_thread"]


@cache
def _controller() -> ThreadpoolController:
    """The thread pools of the libraries loaded at the first call (numpy's and scipy's
    BLAS are loaded with the planner)."""
    return ThreadpoolController()


def one_blas_thread() -> AbstractContextManager[Any]:
    """A context in which BLAS runs on one thread; the pools' sizes are restored on exit."""
    return _controller().limit(limits=1, user_api="blas")

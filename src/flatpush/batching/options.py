"""What every input of a batch is run with: planning, execution and drawing options."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from ..errors import InvalidInputError
from ..execution.session import SIMULATOR_NAMES

__all__ = ["BatchOptions"]


@dataclass(frozen=True)
class BatchOptions:
    """The options of a batch; they are part of each input's content hash.

    Attributes
    ----------
    execute : bool
        Also execute each input as ``flatpush execute`` does (planned with the execution
        margins, the default controller against open loop, its default settings) and write
        the execution's files.
    sim : str
        The simulator of the executions, ``'model'`` or ``'mujoco'``.
    refine : bool
        Plan with ``refine=True`` (path and timing optimised jointly; slower).
    plots : bool
        Also write the PNG plots (``plan.png``, ``profiles.png``, ``execution.png``).

    Examples
    --------
    >>> BatchOptions(execute=True).to_dict()
    {'execute': True, 'sim': 'model', 'refine': False, 'plots': False}
    >>> BatchOptions(sim="bullet")
    Traceback (most recent call last):
        ...
    flatpush.errors.InvalidInputError: sim: expected 'model' or 'mujoco', got 'bullet'
    """

    execute: bool = False
    sim: str = "model"
    refine: bool = False
    plots: bool = False

    def __post_init__(self) -> None:
        if self.sim not in SIMULATOR_NAMES:
            raise InvalidInputError(
                f"sim: expected {' or '.join(repr(n) for n in SIMULATOR_NAMES)}, got {self.sim!r}"
            )
        for name in ("execute", "refine", "plots"):
            if not isinstance(getattr(self, name), bool):
                raise InvalidInputError(f"{name}: expected True or False, got {getattr(self, name)!r}")

    def to_dict(self) -> dict[str, Any]:
        """The options as a JSON-ready mapping (as ``batch.json`` records them)."""
        return asdict(self)

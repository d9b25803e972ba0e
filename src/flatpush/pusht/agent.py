"""The environment's agent: a kinematic disk that a PD law drives towards the action.

Each step holds the action ``u`` for ``substeps`` substeps of ``dt``; each substep sets
``v += (k_p (u - p) - k_v v) dt`` and then ``p += v dt``. The law is linear, so the
positions at the substeps and the velocity at the step's end are affine in ``(p, v, u)``,
per axis. :meth:`AgentModel.action` inverts it: the action whose step ends nearest a
target position and velocity, which is how the targets make up for the PD lag.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

__all__ = ["AgentModel"]


@dataclass(frozen=True)
class AgentModel:
    """The agent's response over one environment step.

    Parameters
    ----------
    k_p : float
        Position gain [1/s^2].
    k_v : float
        Velocity gain [1/s].
    dt : float
        Substep [s].
    substeps : int
        Substeps per environment step.
    """

    k_p: float = 100.0
    k_v: float = 20.0
    dt: float = 0.01
    substeps: int = 10
    #: Row i: the coefficients of (p, v, u) in the position after substep i + 1.
    positions_matrix: NDArray[np.float64] = field(init=False, repr=False)
    #: The coefficients of (p, v, u) in the velocity at the step's end.
    velocity_row: NDArray[np.float64] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        state = np.eye(3)[:2]  # rows p, v; columns: coefficients of (p0, v0, u)
        rows = []
        for _ in range(self.substeps):
            v = state[1] + (self.k_p * (np.array([0.0, 0.0, 1.0]) - state[0]) - self.k_v * state[1]) * self.dt
            p = state[0] + v * self.dt
            state = np.stack([p, v])
            rows.append(p)
        object.__setattr__(self, "positions_matrix", np.array(rows))
        object.__setattr__(self, "velocity_row", state[1].copy())

    @property
    def step_time(self) -> float:
        """One environment step [s]."""
        return self.dt * self.substeps

    def substep_positions(
        self, p: NDArray[np.float64], v: NDArray[np.float64], u: NDArray[np.float64]
    ) -> NDArray[np.float64]:
        """The agent's positions after each substep, shape (substeps, 2)."""
        m = self.positions_matrix
        return m[:, :1] * p + m[:, 1:2] * v + m[:, 2:3] * u

    def end_state(
        self, p: NDArray[np.float64], v: NDArray[np.float64], u: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The position and velocity at the step's end."""
        pos = self.substep_positions(p, v, u)[-1]
        vel = self.velocity_row @ np.stack([p, v, u])
        return pos, vel

    def action(
        self,
        p: NDArray[np.float64],
        v: NDArray[np.float64],
        target: NDArray[np.float64],
        target_velocity: NDArray[np.float64],
    ) -> NDArray[np.float64]:
        """The action whose step ends nearest ``target`` [px] at ``target_velocity`` [px/s].

        Least squares on the end position and on the end velocity times one step, so a
        step's worth of velocity error weighs as much as the same distance.
        """
        a_p, b_p, g_p = self.positions_matrix[-1]
        a_v, b_v, g_v = self.velocity_row
        tau = self.step_time
        rest_p = target - a_p * p - b_p * v
        rest_v = (target_velocity - a_v * p - b_v * v) * tau
        return np.asarray((g_p * rest_p + g_v * tau * rest_v) / (g_p**2 + (g_v * tau) ** 2))

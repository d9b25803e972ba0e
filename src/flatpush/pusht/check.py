"""The model against the environment: each step's block motion, predicted from the agent's.

The agent's path within a step follows exactly from its position, its velocity and the
action (:class:`~flatpush.pusht.agent.AgentModel`), and its velocity from the actions since
the reset, where it is 0. :func:`step_errors` runs the quasi-static model on that path
(:func:`~flatpush.pusht.pushes.pushed_by`) from each observed pose and compares the pose
it predicts with the next observed one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from . import tee
from .agent import AgentModel
from .pushes import pushed_by, wrap

__all__ = ["StepErrors", "step_errors"]


@dataclass(frozen=True)
class StepErrors:
    """The model's one-step prediction errors over the steps in which the block moved.

    Attributes
    ----------
    position : ndarray, shape (k,)
        Distance [px] between the predicted and the observed centre.
    angle : ndarray, shape (k,)
        Angle [rad] between the predicted and the observed headings.
    motion : ndarray, shape (k,)
        How far [px] the centre moved in each of those steps.
    """

    position: NDArray[np.float64]
    angle: NDArray[np.float64]
    motion: NDArray[np.float64]


def step_errors(
    observations: NDArray[np.float64], actions: NDArray[np.float64], refine: int = 10
) -> StepErrors:
    """The model's predictions of an episode's steps against its observations.

    Parameters
    ----------
    observations : ndarray, shape (steps + 1, 5)
        The episode's observations, the reset's first.
    actions : ndarray, shape (steps, 2)
        The actions sent.
    refine : int
        Points per substep of the agent's path (linear in between).
    """
    agent = AgentModel()
    vertices = tee.tee_outline().vertices - np.array(tee.CENTER)
    velocity = np.zeros(2)
    position, angle, motion = [], [], []
    for k, action in enumerate(np.asarray(actions, dtype=np.float64)):
        p = observations[k][:2]
        substeps = agent.substep_positions(p, velocity, action)
        corners = np.vstack([p, substeps])
        path = np.concatenate(
            [np.linspace(corners[i], corners[i + 1], refine, endpoint=False) for i in range(len(substeps))]
            + [substeps[-1:]]
        )
        before = tee.center_pose(observations[k][2:5])
        after = tee.center_pose(observations[k + 1][2:5])
        moved = float(np.hypot(*(after[:2] - before[:2])))
        if moved > 1e-2 or abs(float(wrap(after[2] - before[2]))) > 1e-4:
            predicted = pushed_by(before, vertices, path, tee.AGENT_RADIUS, tee.BETA)
            position.append(float(np.hypot(*(predicted[:2] - after[:2]))))
            angle.append(abs(float(wrap(predicted[2] - after[2]))))
            motion.append(moved)
        velocity = agent.end_state(p, velocity, action)[1]
    return StepErrors(np.array(position), np.array(angle), np.array(motion))

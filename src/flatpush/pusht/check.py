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
from shapely.geometry import Point

from ..model import wrap_angle
from . import tee
from .agent import AgentModel
from .pushes import pushed_by

__all__ = ["StepErrors", "outside_the_model", "step_errors"]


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
    step : ndarray of int, shape (k,)
        Their indices in the episode.
    """

    position: NDArray[np.float64]
    angle: NDArray[np.float64]
    motion: NDArray[np.float64]
    step: NDArray[np.int64]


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
    position, angle, motion, steps = [], [], [], []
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
        if moved > 1e-2 or abs(float(wrap_angle(after[2] - before[2]))) > 1e-4:
            predicted = pushed_by(before, vertices, path, tee.AGENT_RADIUS, tee.BETA)
            position.append(float(np.hypot(*(predicted[:2] - after[:2]))))
            angle.append(abs(float(wrap_angle(predicted[2] - after[2]))))
            motion.append(moved)
            steps.append(k)
        velocity = agent.end_state(p, velocity, action)[1]
    return StepErrors(np.array(position), np.array(angle), np.array(motion), np.array(steps, dtype=np.int64))


def outside_the_model(observations: NDArray[np.float64], step: int) -> bool:
    """Whether a step has what the model leaves out: the T at a wall, or the agent inside it.

    At the reset the agent can start overlapping the T, which the engine then pushes apart;
    a wall stops the T, which the model of a free slider does not.
    """
    for obs in observations[step : step + 2]:
        t = tee.world_polygon(obs[2:5])
        x0, y0, x1, y1 = t.bounds
        w = tee.WALL_BOX
        if min(x0 - w[0], y0 - w[1], w[2] - x1, w[3] - y1) < 1.0:
            return True
    return (
        step == 0
        and tee.world_polygon(observations[0][2:5]).distance(Point(observations[0][:2])) < tee.AGENT_RADIUS
    )

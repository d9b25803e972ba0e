"""``flatpush pusht``: episodes of Push-T in closed loop, their records and a summary.

Each episode runs the environment as shipped, through ``gymnasium.make``, ``reset(seed=...)``
and ``step(action)`` only; the controller reads the observation and the info dict and
nothing else. The actions sent are written exactly (shortest round-trip decimals), so
:func:`replay` sends them again to a fresh environment from the same seed and gets the same
episode. GIFs are drawn from the observations.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from ..errors import InvalidInputError
from . import tee
from .episode import ControllerSettings, PushTController

__all__ = [
    "ENV_ID",
    "EXTRA_MESSAGE",
    "PUBLISHED",
    "RESULT_COLUMNS",
    "EpisodeResult",
    "Figures",
    "Replayed",
    "make_env",
    "parse_seeds",
    "read_actions",
    "replay",
    "require_extra",
    "require_extras",
    "run_episode",
    "run_seeds",
    "write_gif",
]

ENV_ID = "gym_pusht/PushT-v0"
EXTRA_MESSAGE = "flatpush pusht needs the 'pusht' extra: pip install 'flatpush[pusht]'"
#: The columns of ``results.csv``, in order.
RESULT_COLUMNS = (
    "seed",
    "success",
    "steps",
    "max_coverage",
    "final_coverage",
    "plans",
    "plan_wall_s",
    "wall_s",
)
#: Learned policies on the same environment (success = coverage > 0.95), with their sources.
PUBLISHED = (
    ("Diffusion Policy (LeRobot)", "63.8%", "0.959", "model card lerobot/diffusion_pusht, 500 episodes"),
    ("VQ-BeT (LeRobot)", "63.8%", "0.895", "model card lerobot/vqbet_pusht, 500 episodes"),
    ("ACT", "66.7%", "-", "community model cards on the Hugging Face Hub"),
)


def require_extra() -> None:
    """Raise ImportError with :data:`EXTRA_MESSAGE` unless gymnasium and gym-pusht import."""
    try:
        import gym_pusht  # noqa: F401
        import gymnasium  # noqa: F401
    except ImportError as exc:
        raise ImportError(EXTRA_MESSAGE) from exc


def make_env() -> Any:
    """A fresh Push-T environment with state observations."""
    require_extra()
    import warnings

    import gymnasium

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import gym_pusht  # noqa: F401  (registers the environment)

    return gymnasium.make(ENV_ID, obs_type="state")


def parse_seeds(text: str) -> list[int]:
    """``"A-B"`` (inclusive) or ``"A"`` as a list of seeds.

    Raises
    ------
    InvalidInputError
        Naming ``--seeds`` and the expected form.
    """
    parts = text.split("-")
    expected = f"--seeds: expected A-B or A with whole numbers 0 <= A <= B, got {text!r}"
    if len(parts) not in (1, 2) or not all(p.isdigit() for p in parts):
        raise InvalidInputError(expected)
    first, last = int(parts[0]), int(parts[-1])
    if last < first:
        raise InvalidInputError(expected)
    return list(range(first, last + 1))


@dataclass
class EpisodeResult:
    """One episode: its outcome, what was sent and what was seen.

    Attributes
    ----------
    seed : int
    success : bool
        Whether the environment reported success (coverage above 0.95).
    steps : int
        Environment steps taken.
    max_coverage, final_coverage : float
        The best and the last coverage of the goal.
    plans : int
        Plans made.
    plan_wall_s, wall_s : float
        Wall time [s] spent planning, and on the whole episode.
    actions : ndarray, shape (steps, 2)
        The actions sent [px].
    observations : ndarray, shape (steps + 1, 5)
        The observations, the reset's first.
    records : list of dict
        The plans: the step each was made at, its status, pose errors and segments.
    """

    seed: int
    success: bool
    steps: int
    max_coverage: float
    final_coverage: float
    plans: int
    plan_wall_s: float
    wall_s: float
    actions: NDArray[np.float64] = field(repr=False)
    observations: NDArray[np.float64] = field(repr=False)
    records: list[dict[str, Any]] = field(repr=False)

    def row(self) -> dict[str, Any]:
        """The episode's row of ``results.csv``."""
        return {k: getattr(self, k) for k in RESULT_COLUMNS}


def run_episode(seed: int, settings: ControllerSettings | None = None) -> EpisodeResult:
    """Run one episode of the environment from ``seed`` in closed loop."""
    env = make_env()
    controller = PushTController(settings)
    t0 = time.perf_counter()
    obs, info = env.reset(seed=seed)
    observations, actions, coverages = [np.asarray(obs, float)], [], []
    success = False
    for step in range(tee.MAX_STEPS):
        action = controller.act(obs, info, step)
        obs, _, terminated, truncated, info = env.step(action)
        actions.append(action)
        observations.append(np.asarray(obs, float))
        coverages.append(float(info["coverage"]))
        success = bool(info["is_success"])
        if terminated or truncated:
            break
    env.close()
    return EpisodeResult(
        seed=seed,
        success=success,
        steps=len(actions),
        max_coverage=max(coverages),
        final_coverage=coverages[-1],
        plans=len(controller.plans),
        plan_wall_s=controller.plan_wall,
        wall_s=time.perf_counter() - t0,
        actions=np.array(actions),
        observations=np.array(observations),
        records=controller.plans,
    )


class Replayed(NamedTuple):
    """What a replay of an episode's actions gave."""

    success: bool
    steps: int
    final_coverage: float


def replay(seed: int, actions: NDArray[np.float64]) -> Replayed:
    """Send ``actions`` to a fresh environment from ``seed``, stopping where the episode ends."""
    env = make_env()
    env.reset(seed=seed)
    success, coverage, steps = False, 0.0, 0
    for action in np.asarray(actions, dtype=np.float64):
        _, _, terminated, truncated, info = env.step(action)
        steps += 1
        success, coverage = bool(info["is_success"]), float(info["coverage"])
        if terminated or truncated:
            break
    env.close()
    return Replayed(success, steps, coverage)


def _write_actions(path: Path, actions: NDArray[np.float64]) -> None:
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["step", "x", "y"])
        for i, (x, y) in enumerate(actions):
            w.writerow([i, repr(float(x)), repr(float(y))])


def read_actions(path: Path) -> NDArray[np.float64]:
    """The actions of an ``actions.csv``, shape (steps, 2)."""
    with Path(path).open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    return np.array([[float(r["x"]), float(r["y"])] for r in rows]).reshape(-1, 2)


def _write_episode(folder: Path, result: EpisodeResult) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    _write_actions(folder / "actions.csv", result.actions)
    body = {
        **result.row(),
        "goal_pose": list(tee.GOAL),
        "observations": result.observations.tolist(),
        "plans": result.records,
    }
    (folder / "episode.json").write_text(json.dumps(body, indent=1) + "\n")


def _tee_points(origin: NDArray[np.float64], scale: float) -> list[list[tuple[float, float]]]:
    x, y, th = (float(v) for v in origin)
    c, s = math.cos(th), math.sin(th)
    return [
        [((x + c * px - s * py) * scale, (y + s * px + c * py) * scale) for px, py in part]
        for part in tee.PARTS
    ]


def write_gif(path: Path, result: EpisodeResult, size: int = 256) -> None:
    """An animated GIF of an episode, drawn from its observations and actions (10 frames/s).

    The walls are light grey, the goal T green, the block grey, the agent blue and the
    action a red cross.
    """
    from PIL import Image, ImageDraw

    scale = size / tee.ACTION_BOX[2]
    frames = []
    for i, obs in enumerate(result.observations):
        image = Image.new("RGB", (size, size), "white")
        draw = ImageDraw.Draw(image)
        lo, hi = tee.WALL_BOX[0] - 2.0, tee.WALL_BOX[2] + 2.0  # the walls' centre lines
        draw.rectangle(
            (lo * scale, lo * scale, hi * scale, hi * scale),
            outline=(211, 211, 211),
            width=max(1, round(4 * scale)),
        )
        for part in _tee_points(np.array(tee.GOAL), scale):
            draw.polygon(part, fill=(144, 238, 144))
        for part in _tee_points(obs[2:5], scale):
            draw.polygon(part, fill=(119, 136, 153))
        r = tee.AGENT_RADIUS * scale
        ax, ay = obs[0] * scale, obs[1] * scale
        draw.ellipse((ax - r, ay - r, ax + r, ay + r), fill=(65, 105, 225))
        if i < len(result.actions):
            ux, uy = result.actions[i] * scale
            draw.line((ux - 4, uy, ux + 4, uy), fill=(220, 20, 60))
            draw.line((ux, uy - 4, ux, uy + 4), fill=(220, 20, 60))
        frames.append(image)  # drawn as the environment renders: y down the image
    frames[0].save(path, save_all=True, append_images=frames[1:], duration=100, loop=0)


@dataclass(frozen=True)
class Figures:
    """What a set of episodes achieved: the figures of ``summary.md`` and of the benchmark.

    Attributes
    ----------
    episodes, solved : int
    mean_max_coverage : float
    median_steps, p90_steps : float
        Environment steps to success, over the solved episodes (NaN if none).
    median_plan_wall_s, median_wall_s : float
        Per episode, planning and in all [s].
    """

    episodes: int
    solved: int
    mean_max_coverage: float
    median_steps: float
    p90_steps: float
    median_plan_wall_s: float
    median_wall_s: float

    @classmethod
    def of(cls, results: Sequence[EpisodeResult]) -> Figures:
        steps = np.array([r.steps for r in results if r.success], dtype=float)
        return cls(
            episodes=len(results),
            solved=sum(r.success for r in results),
            mean_max_coverage=float(np.mean([r.max_coverage for r in results])),
            median_steps=float(np.median(steps)) if steps.size else math.nan,
            p90_steps=float(np.percentile(steps, 90)) if steps.size else math.nan,
            median_plan_wall_s=float(np.median([r.plan_wall_s for r in results])),
            median_wall_s=float(np.median([r.wall_s for r in results])),
        )


def _summary(results: Sequence[EpisodeResult], seeds: str) -> str:
    f = Figures.of(results)
    lines = [
        "# flatpush on Push-T",
        "",
        f'Seeds {seeds} of `{ENV_ID}` (gym-pusht 0.1.8, `obs_type="state"`), the environment as shipped.',
        "",
        "| method | success | mean max coverage | median steps to success | p90 steps | median planning per episode |",
        "|---|---|---|---|---|---|",
        f"| flatpush (this run) | {f.solved}/{f.episodes} ({100 * f.solved / f.episodes:.1f}%) "
        f"| {f.mean_max_coverage:.4f} | {f.median_steps:.0f} | {f.p90_steps:.0f} | {f.median_plan_wall_s:.2f} s |",
    ]
    for name, rate, coverage, _ in PUBLISHED:
        lines.append(f"| {name} | {rate} | {coverage} | - | - | - |")
    lines += ["", "Sources of the published figures:", ""]
    lines += [f"- {name}: {source}." for name, _, _, source in PUBLISHED]
    lines += ["", "Seeds changed between gym-pusht releases: compare rates, not episodes.", ""]
    return "\n".join(lines)


def require_extras(workers: bool) -> None:
    """Raise ImportError unless the ``pusht`` extra (and, for ``workers``, the ``batch`` extra) imports."""
    require_extra()
    if workers:
        from ..batching.runner import require_extra as require_batch

        require_batch()


def run_seeds(
    seeds: Sequence[int],
    output: Path,
    gifs: int = 0,
    workers: int | None = None,
    say: Callable[[str], object] = print,
    settings: ControllerSettings | None = None,
) -> list[EpisodeResult]:
    """Run an episode per seed and write ``output``'s files.

    Parameters
    ----------
    seeds : sequence of int
    output : Path
        Gets ``results.csv``, ``summary.md`` and ``seed-N/`` (``actions.csv``,
        ``episode.json``, and ``episode.gif`` for the first ``gifs`` seeds).
    gifs : int
        How many of the first seeds get a GIF.
    workers : int, optional
        Run the episodes on a local Dask cluster of this many processes (the ``batch``
        extra); in this process when omitted.
    say : callable
        Gets a line of progress per episode.
    settings : ControllerSettings, optional

    Raises
    ------
    ImportError
        Before anything is written, where the ``pusht`` extra (or, with ``workers``, the
        ``batch`` extra) is missing.
    """
    require_extras(workers is not None)
    seeds = list(seeds)
    output = Path(output)
    output.mkdir(parents=True, exist_ok=True)
    results: list[EpisodeResult] = []

    def done(result: EpisodeResult) -> None:
        results.append(result)
        _write_episode(output / f"seed-{result.seed}", result)
        if seeds.index(result.seed) < gifs:
            write_gif(output / f"seed-{result.seed}" / "episode.gif", result)
        outcome = (
            f"success in {result.steps} steps" if result.success else f"not solved in {result.steps} steps"
        )
        say(
            f"[{len(results)}/{len(seeds)}] seed {result.seed}: {outcome}, max coverage "
            f"{result.max_coverage:.3f}, {result.plans} plans, planning {result.plan_wall_s:.2f} s"
        )

    if workers is None:
        for seed in seeds:
            done(run_episode(seed, settings))
    else:
        from dask.distributed import as_completed

        from ..batching.runner import _client

        with _client(workers, None) as client:
            futures = client.map(run_episode, seeds, settings=settings, pure=False)
            for future in as_completed(futures):
                done(future.result())
    results.sort(key=lambda r: r.seed)
    with (output / "results.csv").open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(RESULT_COLUMNS))
        w.writeheader()
        for r in results:
            row = r.row()
            row.update(
                success=int(r.success),
                max_coverage=f"{r.max_coverage:.6f}",
                final_coverage=f"{r.final_coverage:.6f}",
                plan_wall_s=f"{r.plan_wall_s:.4f}",
                wall_s=f"{r.wall_s:.4f}",
            )
            w.writerow(row)
    label = f"{seeds[0]}-{seeds[-1]}" if len(seeds) > 1 else str(seeds[0])
    (output / "summary.md").write_text(_summary(results, label))
    return results

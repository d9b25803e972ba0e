"""flatpush on Push-T (gym-pusht 0.1.8) against the same controller without PD-lag compensation.

Run from the repository's root: ``.venv/bin/python -m bench.pusht [--seeds 0-99] [--workers 2]``.

1. **flatpush**: ``flatpush pusht``'s episodes (:func:`flatpush.pusht.runner.run_seeds`) on
   the seeds, every parameter fixed before they run; then each episode's actions are sent
   again to a fresh environment from the same seed (:func:`~flatpush.pusht.runner.replay`),
   and a success counts only where the replay succeeds too, in the same number of steps.
2. **Peer, in the same run**: the same planner and controller sending each step's target
   position itself as the action, without making up for the agent's PD lag.
3. **The model against the environment**: every step of flatpush's episodes in which the
   block moved, predicted by the quasi-static model run on the agent's own path
   (:func:`flatpush.pusht.check.step_errors`) and compared with the next observation.

Reports the success rate, the mean max coverage, the steps to success (median and 90th
percentile, against the 300 allowed) and the planning wall time per episode, next to the
published figures of learned policies. Writes ``bench/results/pusht.md`` (revision, machine
and date in its first line) and the GIF of the first seed's episode,
``bench/results/pusht_episode.gif``, which the docs page shows as ``docs/pusht-episode.gif``.
"""

from __future__ import annotations

import argparse
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np

from bench.provenance import measured_by
from flatpush.pusht.check import outside_the_model, step_errors
from flatpush.pusht.episode import ControllerSettings
from flatpush.pusht.runner import (
    PUBLISHED,
    EpisodeResult,
    Figures,
    parse_seeds,
    replay,
    run_seeds,
    write_gif,
)

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "bench" / "results"


def _row(name: str, results: list[EpisodeResult], confirmed: int | None) -> str:
    f = Figures.of(results)
    replayed = "-" if confirmed is None else f"{confirmed}/{f.episodes}"

    def steps(value: float) -> str:
        return "-" if np.isnan(value) else f"{value:.0f}"

    return (
        f"| {name} | {f.solved}/{f.episodes} | {replayed} | {f.mean_max_coverage:.4f} "
        f"| {steps(f.median_steps)} | {steps(f.p90_steps)} | {f.median_plan_wall_s:.2f} s "
        f"| {f.median_wall_s:.2f} s |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", default="0-99")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    seeds = parse_seeds(args.seeds)
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        ours = run_seeds(seeds, Path(tmp) / "flatpush", workers=args.workers, say=lambda line: None)
        wall = time.perf_counter() - t0
        confirmed = 0
        for r in ours:
            again = replay(r.seed, r.actions)
            confirmed += int(r.success and again.success and again.steps == r.steps)
        peer = run_seeds(
            seeds,
            Path(tmp) / "peer",
            workers=args.workers,
            say=lambda line: None,
            settings=ControllerSettings(compensate_lag=False),
        )
    failed = [r.seed for r in ours if not r.success]
    checks = [step_errors(r.observations, r.actions) for r in ours]
    position = np.concatenate([c.position for c in checks])
    angle = np.concatenate([c.angle for c in checks])
    motion = np.concatenate([c.motion for c in checks])
    left_out = np.concatenate(
        [
            [outside_the_model(r.observations, int(k)) for k in c.step]
            for r, c in zip(ours, checks, strict=True)
        ]
    ).astype(bool)
    lines = [
        "# Push-T: flatpush against the same controller without PD-lag compensation",
        "",
        measured_by(f"python -m bench.pusht --seeds {args.seeds} --workers {args.workers}"),
        "",
        f"Seeds {args.seeds} of `gym_pusht/PushT-v0` (gym-pusht 0.1.8, state observations), the environment "
        "as shipped; success is the environment's own (coverage > 0.95). `replayed` counts the successes "
        "whose actions, sent again to a fresh environment from the same seed, succeed in the same number "
        f"of steps. Wall time of flatpush's {len(seeds)} episodes on {args.workers} worker processes: {wall:.0f} s.",
        "",
        "| method | success | replayed | mean max coverage | median steps to success | p90 steps "
        "| median planning per episode | median episode wall |",
        "|---|---|---|---|---|---|---|---|",
        _row("flatpush", ours, confirmed),
        _row("same, no PD-lag compensation", peer, None),
    ]
    lines += [
        f"| {name} (published) | {rate} | - | {coverage} | - | - | - | - |"
        for name, rate, coverage, _ in PUBLISHED
    ]
    lines += [
        "",
        "Published figures: " + "; ".join(f"{name}: {source}" for name, _, _, source in PUBLISHED) + ".",
    ]
    lines += ["", f"Seeds not solved by flatpush: {', '.join(map(str, failed)) if failed else 'none'}.", ""]
    lines += [
        "## The model against the environment",
        "",
        f"Over the {position.size} steps of flatpush's episodes in which the block moved (median motion "
        f"{np.median(motion):.2f} px of the centre per step), the quasi-static model run on the agent's "
        "path from each observed pose predicts the next observed pose within:",
        "",
        "| steps | | median | 90th percentile | max |",
        "|---|---|---|---|---|",
    ]
    for label, keep in (
        (f"all {position.size}", np.ones_like(left_out)),
        (f"the {np.count_nonzero(~left_out)} without a wall or the agent inside the T", ~left_out),
        (f"the {np.count_nonzero(left_out)} with the T at a wall or the agent starting inside it", left_out),
    ):
        if not keep.any():
            continue
        p, a = position[keep], angle[keep]
        lines.append(
            f"| {label} | centre [px] | {np.median(p):.3f} | {np.percentile(p, 90):.3f} | {p.max():.3f} |"
        )
        lines.append(f"| | angle [rad] | {np.median(a):.5f} | {np.percentile(a, 90):.5f} | {a.max():.5f} |")
    lines += [
        "",
        "The model is of a free slider pushed from outside: a wall that stops the T, and an agent that "
        "starts overlapping it (the engine pushes the two apart), are outside it.",
        "",
    ]
    RESULTS.mkdir(parents=True, exist_ok=True)
    (RESULTS / "pusht.md").write_text("\n".join(lines))
    gif = RESULTS / "pusht_episode.gif"
    write_gif(gif, ours[0])
    shutil.copyfile(gif, ROOT / "docs" / "pusht-episode.gif")
    print("\n".join(lines))


if __name__ == "__main__":
    main()

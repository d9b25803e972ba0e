"""The output directory of ``flatpush plan``: the plan's own files and its drawings.

The plan's two files, ``trajectory.csv`` and ``plan.json``, are written and read by
:meth:`flatpush.planning.result.Plan.save` and :meth:`~flatpush.planning.result.Plan.load`;
this module adds the plots, the animation and the interactive viewer, which sit at the
edge of the package with the command line.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .planning.result import Plan

__all__ = ["PLOT_DPI", "write_plan_outputs"]

#: Resolution of the plots that ``flatpush plan`` writes [dots per inch].
PLOT_DPI = 100


def write_plan_outputs(
    plan: Plan, outdir: str | Path, animate: bool = False, plots: bool = True, html: bool = False
) -> list[Path]:
    """Write ``trajectory.csv``, ``plan.json``, ``plan.png``, ``profiles.png``, and on
    request ``plan.gif`` and ``plan.html``.

    Parameters
    ----------
    plan : Plan
        A successful plan.
    outdir : str or Path
        Created if missing.
    animate : bool
        Also write the animation ``plan.gif`` (with ``plots``).
    plots : bool
        Write the two PNG plots (and the animation); without, the CSV and the JSON only.
    html : bool
        Also write the interactive viewer ``plan.html`` (:mod:`flatpush.viewer`).

    Returns
    -------
    list of Path
        The files written.
    """
    out = Path(outdir)
    written = plan.save(out)
    if plots:
        from .plotting import animate_plan, plot_plan, plot_plan_profiles, save_figure

        ax = plot_plan(plan)
        written.append(save_figure(ax.get_figure(), out / "plan.png", dpi=PLOT_DPI))  # type: ignore[arg-type]
        written.append(save_figure(plot_plan_profiles(plan), out / "profiles.png", dpi=PLOT_DPI))
        if animate:
            written.append(animate_plan(plan, out / "plan.gif"))
    if html:
        from .viewer import write_viewer

        written.append(write_viewer(out))
    return written

"""The output directories of ``flatpush plan`` and ``flatpush execute``: the files and drawings.

The plan's two files, ``trajectory.csv`` and ``plan.json``, are written and read by
:meth:`flatpush.planning.result.Plan.save` and :meth:`~flatpush.planning.result.Plan.load`,
an execution's two, ``execution.csv`` and ``execution.json``, by
:func:`flatpush.execution.write_execution`; this module adds the plots, the animation and
the interactive viewer, which sit at the edge of the package with the command line.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .execution.session import ExecutionSession
    from .planning.result import Plan

__all__ = ["PLOT_DPI", "write_execution_outputs", "write_plan_outputs"]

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


def write_execution_outputs(
    session: ExecutionSession, plan: Plan, outdir: str | Path, plots: bool = True
) -> list[Path]:
    """Write ``execution.csv``, ``execution.json``, the executed plan's ``trajectory.csv`` and
    ``plan.json`` (for the viewer), and ``execution.png``: what ``flatpush execute`` writes.

    Parameters
    ----------
    session : ExecutionSession
        The runs of :func:`flatpush.execution.execute_plan`.
    plan : Plan
        The plan that was executed.
    outdir : str or Path
        Created if missing.
    plots : bool
        Write ``execution.png``, the runs drawn against the plan among the obstacles.

    Returns
    -------
    list of Path
        The files written.
    """
    from .execution.execute import write_execution

    out = Path(outdir)
    written = write_execution(session.main, out, session.record)
    written += plan.save(out)
    if plots:
        from .plotting import plot_execution, save_figure

        what = session.settings
        fig = plot_execution(
            list(session.runs),
            plan.scenario.obstacles,
            title=f"{what.controller} vs open loop ({what.simulator})",
        )
        written.append(save_figure(fig, out / "execution.png"))
    return written

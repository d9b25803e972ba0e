"""Command-line interface: ``flatpush <command> [options]``.

The CLI is thin: it parses arguments, calls the library and reports what it wrote. Each
command is a pair of functions, ``_add_<name>(subparsers)`` registering its options and
``cmd_<name>(args) -> int`` running it; :data:`COMMANDS` lists the registrars, so a new
command is one more pair and one more entry.

Every flag's value is checked by argparse (``choices`` or a ``type`` function) before
anything is read or written. Exit codes (:data:`EXIT_CODES`, also in ``--help``): 0 on
success, 2 for invalid input (including usage errors and an output directory that is an
existing file or cannot be written; the message is printed as ``error: <message>`` on
stderr, without a traceback, and nothing is written), 3 when no feasible plan exists (the
message says which step failed and why), 4 when ``execute``'s run does not reach the goal,
1 for a missing optional extra (MuJoCo, the batch's Dask) and any other flatpush error;
``batch`` returns 0 once the batch ran (each input's outcome is in its row) and 130 when
interrupted.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn, TypeVar

import numpy as np

from ._validate import check_output_dir
from ._version import __version__
from .errors import FlatpushError, InvalidInputError

if TYPE_CHECKING:
    from .planning.planner import PlannerOptions
    from .planning.result import Plan
    from .scenario import Margins, Scenario

__all__ = [
    "COMMANDS",
    "build_parser",
    "cmd_batch",
    "cmd_demo",
    "cmd_execute",
    "cmd_figures",
    "cmd_plan",
    "cmd_pusht",
    "cmd_view",
    "main",
]

_T = TypeVar("_T")

EXIT_OK = 0
EXIT_FAILURE = 1
EXIT_INVALID_INPUT = 2
#: ``flatpush execute``: the run did not reach the goal within tolerance.
EXIT_NOT_REACHED = 4
#: Interrupted by Ctrl-C (128 + SIGINT, as a shell reports it).
EXIT_INTERRUPTED = 130
EXIT_INFEASIBLE = 3

#: The exit codes, as ``--help`` lists them.
EXIT_CODES = (
    "exit codes: 0 success; 2 invalid input (nothing written); 3 no feasible plan; "
    "4 execute: the goal not reached; 1 a missing extra (MuJoCo, Dask) or another failure; "
    "130 batch: interrupted (a rerun resumes)"
)


class _Parser(argparse.ArgumentParser):
    """An ArgumentParser whose usage errors print ``error: ...`` and exit with code 2."""

    def error(self, message: str) -> NoReturn:
        self.print_usage(sys.stderr)
        self.exit(EXIT_INVALID_INPUT, f"error: {message}\n")


def cmd_figures(args: argparse.Namespace) -> int:
    """Write the paper's figures as PNG files and print each path written."""
    from .figures import make_figures

    for path in make_figures(args.output, names=args.only or None, dpi=args.dpi):
        print(path)
    return EXIT_OK


def _add_figures(subparsers: argparse._SubParsersAction[_Parser]) -> None:
    from .figures import FIGURE_NAMES

    parser = subparsers.add_parser(
        "figures",
        help="write the paper's figures as PNG files",
        description="Recompute the figures of the paper (sections 2 to 4.2 and the appendices) and "
        "write them as PNG files: " + ", ".join(FIGURE_NAMES) + ".",
    )
    parser.add_argument(
        "-o",
        "--output",
        metavar="DIR",
        default="flatpush-figures",
        help="output directory, created if missing (default: %(default)s)",
    )
    parser.add_argument(
        "--only",
        nargs="+",
        metavar="NAME",
        help="write only these figures (file names, with or without .png)",
    )
    parser.add_argument(
        "--dpi",
        type=_integer_at_least(10),
        default=130,
        help="resolution in dots per inch (default: %(default)s)",
    )
    parser.set_defaults(func=cmd_figures)


def _checked(convert: Callable[[str], _T], valid: Callable[[_T], bool], expected: str) -> Callable[[str], _T]:
    """An argparse type: ``convert(text)`` where it converts and is ``valid``, else refused
    with ``expected``."""

    def parse(text: str) -> _T:
        try:
            value = convert(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
        if not valid(value):
            raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
        return value

    return parse


def _number(
    expected: str, low: float = 0.0, high: float = np.inf, closed: bool = False
) -> Callable[[str], float]:
    """An argparse type: a finite number above ``low`` (or at it, ``closed``) and at most
    ``high``."""
    return _checked(
        float, lambda v: bool(np.isfinite(v) and (v >= low if closed else v > low) and v <= high), expected
    )


def _integer_at_least(minimum: int) -> Callable[[str], int]:
    """An argparse type: an integer >= ``minimum``."""
    return _checked(int, lambda v: v >= minimum, f"an integer >= {minimum}")


def _add_margin_options(parser: argparse.ArgumentParser, default: str) -> None:
    for flag, what in (("--contact-margin", "of |c| <= a/2"), ("--limit-margin", "of every pusher limit")):
        parser.add_argument(
            flag,
            metavar="SHARE",
            type=_number("a share in [0, 0.9]", 0.0, 0.9, closed=True),
            default=None,
            help=f"share {what} the plan leaves free for feedback, in [0, 0.9] (default: {default})",
        )


def _margins(args: argparse.Namespace, scenario: Scenario | None = None) -> Margins | None:
    """The margins of ``--contact-margin`` and ``--limit-margin`` (the other one from
    ``scenario``'s margins, or 0), or None when neither is given."""
    from .scenario import Margins

    if args.contact_margin is None and args.limit_margin is None:
        return None
    base = scenario.margins if scenario is not None else Margins()
    return Margins(
        base.contact if args.contact_margin is None else args.contact_margin,
        base.limits if args.limit_margin is None else args.limit_margin,
    )


def _run_plan(
    scenario: Scenario,
    output: str,
    animate: bool,
    options: PlannerOptions | None = None,
    refine: bool = False,
    plots: bool = True,
    html: bool = False,
) -> int:
    from .planning.planner import plan

    def progress(line: str) -> None:
        print(line, flush=True)

    result = plan(scenario, options, progress=progress, refine=refine)
    if not result.success:
        print(f"error: no feasible plan ({result.status}): {result.message}", file=sys.stderr)
        return EXIT_INFEASIBLE
    _warn_of_replay(result, options)
    from .io import write_plan_outputs

    written = write_plan_outputs(result, output, animate and plots, plots, html)
    for path in written:
        print(f"wrote {path}")
    print(result.message)
    return EXIT_OK


def _warn_of_replay(result: Plan, options: PlannerOptions | None) -> None:
    """Say on stderr, with the numbers, where the rows of trajectory.csv do not replay
    their motion within the tolerances (a coarse ``--rate`` or ``--samples``)."""
    report = result.verification
    if report is None:
        return
    how = "the default rows" if options is None else options.sampling.describe()
    for entry in report.replay:
        e = entry.error
        if e.ok:
            continue
        print(
            f"warning: trajectory.csv at {how}: the rows of the push on face {entry.face} "
            f"({entry.t_start:.3f}-{entry.t_end:.3f} s) replay eq. (dk) from row to row to within "
            f"{e.position:.3g} m and {e.heading:.3g} rad, {e.position / e.position_tolerance:.3g}x and "
            f"{e.heading / e.heading_tolerance:.3g}x the tolerances ({e.position_tolerance:.3g} m, "
            f"{e.heading_tolerance:.3g} rad)"
            + (
                ""
                if options is None or options.sampling.automatic
                else "; without --rate and --samples the rows keep them"
            ),
            file=sys.stderr,
        )


def cmd_plan(args: argparse.Namespace) -> int:
    """Plan the push of a scenario file and write its outputs."""
    from .planning.planner import PlannerOptions
    from .scenario import load_scenario

    options = PlannerOptions(method=args.method)
    if args.time_limit is not None:
        options = replace(options, time_limit=args.time_limit)
    if args.refine_levels is not None:
        options = replace(options, refine_levels=args.refine_levels)
    if args.joint_classes is not None:
        options = replace(options, joint_classes=args.joint_classes)
    if args.refine_budget is not None:
        options = replace(options, refine_time_limit=args.refine_budget)
    if args.refine_iterations is not None:
        options = replace(options, refine_max_iter=args.refine_iterations)
    options = replace(options, sample_rate=args.rate, n_samples=args.samples)
    scenario = load_scenario(args.scenario)
    margins = _margins(args, scenario)
    if margins is not None:
        scenario = scenario.with_margins(margins)
    print(f"scenario {args.scenario}: {len(scenario.obstacles)} obstacle(s)", flush=True)
    refine = args.refine or bool(args.refine_levels)
    return _run_plan(scenario, args.output, args.animate, options, refine, plots=args.plots, html=args.html)


def _add_plan(subparsers: argparse._SubParsersAction[_Parser]) -> None:
    parser = subparsers.add_parser(
        "plan",
        help="plan the fastest collision-free push of a scenario file",
        description="Two-step planning (shortest flat path, then its fastest timing) with verification. "
        "Exit codes: 0 success, 2 invalid input, 3 no feasible plan, 1 other failures.",
    )
    parser.add_argument("scenario", metavar="SCENARIO", help="scenario file (.yaml, .yml or .json)")
    parser.add_argument("-o", "--output", metavar="DIR", required=True, help="output directory")
    parser.add_argument("--animate", action="store_true", help="also write plan.gif")
    rows = parser.add_mutually_exclusive_group()
    rows.add_argument(
        "--rate",
        metavar="HZ",
        type=_number("a finite number of Hz > 0"),
        default=None,
        help="rows of trajectory.csv at this rate, from t = 0, and one at T (default: uniform rows, "
        "as many as a replay of eq. (dk) from row to row needs to stay within 1e-4 of the slider's "
        "size and 1e-3 rad, at least 1001)",
    )
    rows.add_argument(
        "--samples",
        metavar="N",
        type=_integer_at_least(2),
        default=None,
        help="this many rows of trajectory.csv, uniform on [0, T] (default: as for --rate)",
    )
    parser.add_argument(
        "--plots",
        action=argparse.BooleanOptionalAction,
        default=True,
        help="write plan.png and profiles.png; --no-plots writes trajectory.csv and plan.json only "
        "(no PNG plots, no animation) (default: plots)",
    )
    parser.add_argument(
        "--html",
        action="store_true",
        help="also write plan.html, an interactive viewer that opens offline in a browser",
    )
    parser.add_argument(
        "--time-limit",
        metavar="SECONDS",
        type=_number("a finite number of seconds > 0"),
        default=None,
        help="wall-clock budget of the whole plan; when it runs out, the best verified plan so far, "
        "or exit 3 with status time_limit (default: PlannerOptions.time_limit)",
    )
    parser.add_argument(
        "--method",
        choices=("scp", "ipopt"),
        default="scp",
        help="solver of the path optimisations: sequential convex programming or IPOPT (default: %(default)s)",
    )
    parser.add_argument(
        "--refine",
        action="store_true",
        help="optimise path and timing jointly after the two-step plan (slower; kept only if faster)",
    )
    _add_margin_options(parser, "the scenario's margins, or 0")
    parser.add_argument(
        "--joint-classes",
        metavar="N",
        type=_integer_at_least(1),
        default=None,
        help="run the joint stage on up to N homotopy classes, not only the one whose step-1 path "
        "has the fastest rough timing: slower, and often faster pushes where given headings and "
        "turn rates bind (default: PlannerOptions.joint_classes)",
    )
    parser.add_argument(
        "--refine-levels",
        metavar="N",
        type=_integer_at_least(0),
        default=None,
        help="refine N more times on ever finer splines, a knot inserted in every span each time, "
        "while T improves and the budget lasts (implies --refine when N > 0; default: "
        "PlannerOptions.refine_levels)",
    )
    parser.add_argument(
        "--refine-budget",
        metavar="SECONDS",
        type=_number("a finite number of seconds > 0"),
        default=None,
        help="a wall-clock budget of the whole refinement, with --refine (default: none; the refinement "
        "stops at --refine-iterations or --time-limit)",
    )
    parser.add_argument(
        "--refine-iterations",
        metavar="N",
        type=_integer_at_least(1),
        default=None,
        help="IPOPT iterations of the whole refinement, with --refine; unlike the wall-clock budget it "
        "stops at the same point on any machine (default: PlannerOptions.refine_max_iter)",
    )
    parser.set_defaults(func=cmd_plan)


def cmd_demo(args: argparse.Namespace) -> int:
    """Plan the built-in default scenario and write every output, animation included."""
    from .scenario import default_scenario

    print(
        "built-in scenario after the paper's experiment: (0, 0) -> (8, 8), a = b = 1 m, r = 0.2 m", flush=True
    )
    return _run_plan(default_scenario(), args.output, animate=True)


def _add_demo(subparsers: argparse._SubParsersAction[_Parser]) -> None:
    parser = subparsers.add_parser(
        "demo",
        help="plan the built-in default scenario and write every output",
        description="Plan the built-in scenario (after the paper's experiment) and write the trajectory, "
        "plan.json, the plots and the animation.",
    )
    parser.add_argument(
        "-o",
        "--output",
        metavar="DIR",
        default="flatpush-demo",
        help="output directory (default: %(default)s)",
    )
    parser.set_defaults(func=cmd_demo)


def _animate_execution(args: argparse.Namespace, scenario: Scenario, run: Any, sim: object | None) -> Path:
    """``execution.gif``: MuJoCo's offscreen rendering of its run, else a matplotlib drawing."""
    from .execution.mujoco_render import render_gif
    from .execution.mujoco_sim import MujocoSimulator

    path = Path(args.output) / "execution.gif"
    speedup = max(1.0, run.metrics.duration / 20.0)  # at most ~20 s of video
    if isinstance(sim, MujocoSimulator):
        rendered = render_gif(sim, path, speedup=speedup)
    else:  # the model simulator: draw its recorded poses in a MuJoCo world of the scenario
        history = np.column_stack([run.t, run.slider, run.pusher])
        rendered = render_gif(
            MujocoSimulator(scenario), path, speedup=speedup, history=history, backend="matplotlib"
        )
    print(f"animation: {rendered.backend} backend ({rendered.message})")
    return Path(rendered.path)


def _plan_for_execution(args: argparse.Namespace) -> Plan:
    """The saved plan of ``--plan`` (checked against SCENARIO where both are given), or a
    plan of SCENARIO made for execution: with margins, and capped at MuJoCo's quasi-static
    speed with ``--sim mujoco``; each choice said on stdout."""
    from .execution.setup import plan_for_execution, quasi_static_speed
    from .planning.result import Plan
    from .scenario import load_scenario

    if args.plan is not None:
        saved = Plan.load(args.plan)
        if args.scenario is not None and load_scenario(args.scenario) != saved.scenario:
            raise InvalidInputError(
                f"--plan: the plan in {args.plan} was made for another scenario than {args.scenario}"
            )
        return saved
    scenario = load_scenario(args.scenario)
    cap = None
    if args.sim == "mujoco":
        cap = quasi_static_speed(min(scenario.slider.width, scenario.slider.length))
        if cap < scenario.pusher.limits.max_speed:
            print(
                f"--sim mujoco: pusher speed capped at {cap:.3g} m/s, where MuJoCo's "
                "push of this slider is quasi-static",
                flush=True,
            )
    return plan_for_execution(
        scenario, _margins(args, scenario), cap, say=lambda line: print(line, flush=True)
    )


def _quasi_static_time_scale(plan: Plan, time_scale: float) -> float:
    """``time_scale``, lowered (and said so) where the pusher would push faster than
    MuJoCo's quasi-static speed for the slider."""
    from .execution.setup import quasi_static_speed, quasi_static_time_scale

    slower = quasi_static_time_scale(plan, time_scale)
    if slower < time_scale:
        body = plan.scenario.body_model()
        print(
            f"--sim mujoco: the plan runs at time scale {slower:.3g}, so that the pusher stays below "
            f"{quasi_static_speed(min(body.width, body.length)):.3g} m/s, where MuJoCo's push of this "
            "slider is quasi-static",
            flush=True,
        )
    return slower


def _mujoco_world(scenario: Any) -> Any:
    """The MuJoCo world of a scenario, or None (said on stderr) where MuJoCo is missing;
    building the world imports mujoco."""
    try:
        from .execution.mujoco_sim import MujocoSimulator

        return MujocoSimulator(scenario)
    except ImportError as exc:
        print(
            f"error: --sim mujoco: the MuJoCo backend is not available ({exc}); "
            "install it with: pip install 'flatpush[mujoco]'",
            file=sys.stderr,
        )
        return None


def cmd_execute(args: argparse.Namespace) -> int:
    """Plan (or read a plan), execute it in a simulator with and without feedback, write the record."""
    from .execution import ExecutionSettings, GoalTolerance, execute_plan
    from .io import write_execution_outputs

    tolerance = GoalTolerance(args.goal_tolerance, args.heading_tolerance)
    if args.true_beta is not None and args.sim != "model":
        raise InvalidInputError("--true-beta: only applies to --sim model")
    if args.scenario is None and args.plan is None:
        raise InvalidInputError("SCENARIO: expected a scenario file or --plan DIR")
    margins = _margins(args)  # checked before anything is read
    if args.plan is not None and margins is not None:
        raise InvalidInputError("--contact-margin, --limit-margin: apply when planning, not with --plan")
    result = _plan_for_execution(args)
    if not result.success:
        print(f"error: no feasible plan ({result.status}): {result.message}", file=sys.stderr)
        return EXIT_INFEASIBLE
    scenario = result.scenario
    print(
        f"{'plan ' + args.plan if args.plan else 'planned ' + args.scenario}: T = {result.T:.4g} s, "
        f"{result.extent}",
        flush=True,
    )
    time_scale = args.time_scale
    if args.sim == "mujoco":
        if _mujoco_world(scenario) is None:
            return EXIT_FAILURE
        time_scale = _quasi_static_time_scale(result, time_scale)
    settings = ExecutionSettings(
        controller=args.controller,
        simulator=args.sim,
        rate=args.rate,
        input_noise=args.noise,
        seed=args.seed,
        time_scale=time_scale,
        tolerance=tolerance,
        true_beta=args.true_beta,
        true_friction=args.true_friction,
    )
    session = execute_plan(result, scenario, settings)
    runs, verdict = session.runs, session.verdict
    written = write_execution_outputs(session, result, args.output)
    if args.animate:
        written.append(_animate_execution(args, scenario, session.main, session.simulator))
    if args.html:
        from .viewer import write_viewer

        written.append(write_viewer(args.output))
    for path in written:
        print(f"wrote {path}")
    for run in runs:
        m = run.metrics
        replans = sum(1 for seg in run.segments if seg["kind"] == "replan")
        print(
            f"{run.controller}: final position error {m.final_position_error:.4g} m, heading error "
            f"{m.final_heading_error:.4g} rad, max path deviation {m.max_deviation:.4g} m, "
            f"{m.contact_losses} contact loss(es), {m.limit_violations} limit violation(s), "
            f"{m.obstacle_contacts} obstacle contact(s), {replans} replan(s) of the rest, {m.duration:.4g} s"
        )
    print(f"status: {verdict.status}: {verdict.reason}", file=sys.stderr)
    return EXIT_OK if verdict.reached else EXIT_NOT_REACHED


def _beta(text: str) -> str | float:
    """``--true-beta``'s value: a model's name, or beta [m]."""
    if text in ("uniform", "limit_surface"):
        return text
    value = float(text)
    if not np.isfinite(value):
        raise ValueError(text)
    return value


def _add_execute(subparsers: argparse._SubParsersAction[_Parser]) -> None:
    from .execution import CONTROLLER_NAMES, DEFAULT_CONTROLLER
    from .execution.verdict import HEADING_TOLERANCE, POSITION_TOLERANCE

    parser = subparsers.add_parser(
        "execute",
        help="execute a plan in a simulator, with feedback, against open loop",
        description="Plan SCENARIO (or read a plan with --plan DIR), execute it with the chosen controller "
        "and open loop under the same input noise, and write execution.csv, execution.json and "
        "execution.png. Controllers: " + ", ".join(CONTROLLER_NAMES) + ". Every run ends with a status "
        "(reached, stalled, contact_lost, collided, timeout, transit_blocked) in execution.json and on "
        "stderr. A plan that switches faces runs segment by segment, in either simulator; where a push "
        "ends off its planned end pose, the rest is planned again from where the slider is. Exit codes: "
        "0 goal reached, 4 goal not reached, 2 invalid input, 3 no feasible plan, 1 a missing extra "
        "(MuJoCo) or another failure.",
    )
    parser.add_argument(
        "scenario", metavar="SCENARIO", nargs="?", help="scenario file (.yaml, .yml or .json)"
    )
    parser.add_argument("-o", "--output", metavar="DIR", required=True, help="output directory")
    parser.add_argument("--plan", metavar="DIR", help="execute the plan saved by 'flatpush plan -o DIR'")
    parser.add_argument(
        "--controller",
        choices=CONTROLLER_NAMES,
        default=DEFAULT_CONTROLLER,
        help="controller (default: %(default)s)",
    )
    _add_margin_options(parser, "the scenario's margins, or DEFAULT_MARGINS of flatpush.execution.setup")
    parser.add_argument(
        "--sim", choices=("model", "mujoco"), default="model", help="simulator (default: %(default)s)"
    )
    parser.add_argument(
        "--animate",
        action="store_true",
        help="also write execution.gif (MuJoCo's offscreen renderer where a GL context exists, else matplotlib)",
    )
    parser.add_argument(
        "--noise",
        metavar="SIGMA",
        type=_number("a finite number >= 0", closed=True),
        default=0.0,
        help="std. dev. of the noise on v_p [m/s] and omega_p [rad/s] per control period (default: 0)",
    )
    parser.add_argument(
        "--seed", metavar="N", type=_integer_at_least(0), default=None, help="seed of the noise"
    )
    parser.add_argument(
        "--rate",
        metavar="HZ",
        type=_number("a finite number of Hz > 0"),
        default=50.0,
        help="measurement and control rate (default: 50)",
    )
    parser.add_argument(
        "--time-scale",
        metavar="S",
        type=_number("a number in (0, 1]", 0.0, 1.0),
        default=1.0,
        help="run the plan slower by this factor in (0, 1] (default: 1, as planned: the plan's margins "
        "leave feedback its share of every limit)",
    )
    parser.add_argument(
        "--html",
        action="store_true",
        help="also write execution.html, an interactive viewer of the plan against the execution",
    )
    parser.add_argument(
        "--goal-tolerance",
        metavar="M",
        type=_number("a finite number > 0"),
        default=None,
        help="largest final distance to the goal that counts as reached [m] (default: "
        f"{100 * POSITION_TOLERANCE:g}%% of the slider's smaller side)",
    )
    parser.add_argument(
        "--heading-tolerance",
        metavar="RAD",
        type=_number("a finite number > 0"),
        default=HEADING_TOLERANCE,
        help=f"largest final heading error where the goal gives a heading [rad] (default: {HEADING_TOLERANCE})",
    )
    parser.add_argument(
        "--true-beta",
        metavar="BETA",
        type=_checked(
            _beta, lambda b: isinstance(b, str) or b > 0, "'uniform', 'limit_surface' or a finite number > 0"
        ),
        default=None,
        help="beta of the simulated slider (uniform, limit_surface or a number; default: the plan's)",
    )
    parser.add_argument(
        "--true-friction",
        metavar="MU",
        type=_number("a finite number >= 0", closed=True),
        default=0.0,
        help="friction coefficient of the simulated pusher-slider contact, in either simulator "
        "(default: 0, the frictionless contact the plan assumes)",
    )
    parser.set_defaults(func=cmd_execute)


def cmd_view(args: argparse.Namespace) -> int:
    """Write the interactive viewer of a plan or execution directory."""
    from .viewer import write_viewer

    print(f"wrote {write_viewer(args.directory, args.output)}")
    return EXIT_OK


def _add_view(subparsers: argparse._SubParsersAction[_Parser]) -> None:
    parser = subparsers.add_parser(
        "view",
        help="write the interactive HTML viewer of a saved plan or execution",
        description="Write DIR/plan.html for a directory of 'flatpush plan', or DIR/execution.html "
        "(plan against execution) for one of 'flatpush execute': a self-contained page that opens "
        "offline. Exit codes: 0 written, 2 not such a directory.",
    )
    parser.add_argument("directory", metavar="DIR", help="directory written by 'flatpush plan' or 'execute'")
    parser.add_argument(
        "-o", "--output", metavar="FILE", default=None, help="the HTML file (default: in DIR)"
    )
    parser.set_defaults(func=cmd_view)


def cmd_batch(args: argparse.Namespace) -> int:
    """Plan (and execute) many scenarios on Dask's workers; write their folders and the table."""
    from .batching import BatchInterrupted, require_extra, run_batch

    try:
        require_extra()
    except ImportError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    if args.sim is not None and not args.execute:
        raise InvalidInputError("--sim: only applies with --execute")
    if args.workers is not None and args.scheduler is not None:
        raise InvalidInputError(
            "--workers: only applies without --scheduler (the cluster has its own workers)"
        )
    try:
        report = run_batch(
            args.inputs,
            args.output,
            workers=args.workers,
            scheduler=args.scheduler,
            execute=args.execute,
            sim=args.sim or "model",
            refine=args.refine,
            plots=args.plots,
        )
    except (BatchInterrupted, KeyboardInterrupt) as exc:
        done = (
            f"{exc.done} of {exc.total} inputs done and kept; " if isinstance(exc, BatchInterrupted) else ""
        )
        print(f"interrupted: {done}run the same command again to resume", file=sys.stderr)
        return EXIT_INTERRUPTED
    print(report.summary())
    for name in ("results.parquet", "results.csv"):
        print(f"wrote {report.output / name}")
    return EXIT_OK


def _add_batch(subparsers: argparse._SubParsersAction[_Parser]) -> None:
    parser = subparsers.add_parser(
        "batch",
        help="plan many scenarios in parallel, locally or on a Dask cluster, resumably",
        description="Plan every input on Dask's workers (a local cluster of one worker process per core "
        "by default) and write, under DIR, one folder per input with the files of 'flatpush plan' "
        "(and of 'flatpush execute' with --execute) and the table DIR/results.parquet and "
        "DIR/results.csv, one row per input. Running it again skips the inputs already done with the "
        "same options. Exit codes: 0 the batch ran (each input's outcome is in its row), 2 invalid "
        "input or a DIR that is a file or cannot be written (nothing written), 1 the 'batch' extra "
        "missing or no scheduler reached, 130 interrupted (a rerun resumes). Needs the 'batch' extra.",
    )
    parser.add_argument(
        "inputs",
        metavar="INPUTS",
        nargs="+",
        help="scenario files, folders of them (*.yaml, *.yml, *.json), or random:N_OBSTACLES:SEED_FROM-SEED_TO "
        "(random fields, seeds inclusive; random:N_OBSTACLES:SEED for one)",
    )
    parser.add_argument("-o", "--output", metavar="DIR", required=True, help="output directory")
    parser.add_argument(
        "--workers",
        metavar="N",
        type=_integer_at_least(1),
        default=None,
        help="worker processes of the local cluster, one thread each (default: one per core)",
    )
    parser.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        default=None,
        help="address of a running Dask scheduler (e.g. tcp://host:8786) whose workers run the tasks; "
        "DIR must be a folder they can all write",
    )
    parser.add_argument(
        "--execute",
        action="store_true",
        help="also execute each plan as 'flatpush execute' does (hybrid controller against open loop)",
    )
    parser.add_argument(
        "--sim",
        choices=("model", "mujoco"),
        default=None,
        help="simulator of the executions, with --execute (default: model)",
    )
    parser.add_argument(
        "--refine",
        action="store_true",
        help="optimise path and timing jointly after the two-step plan (slower; kept only if faster)",
    )
    parser.add_argument(
        "--plots",
        action=argparse.BooleanOptionalAction,
        default=False,
        help="write the PNG plots of each input (default: no plots, for throughput)",
    )
    parser.set_defaults(func=cmd_batch)


def cmd_pusht(args: argparse.Namespace) -> int:
    """Run Push-T episodes in closed loop and write their records."""
    from .pusht.runner import parse_seeds, require_extras, run_seeds

    seeds = parse_seeds(args.seeds)
    try:
        require_extras(args.workers is not None)
    except ImportError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    results = run_seeds(seeds, Path(args.output), gifs=args.gif, workers=args.workers)
    solved = sum(r.success for r in results)
    print(f"solved {solved} of {len(results)} episodes")
    for name in ("results.csv", "summary.md"):
        print(f"wrote {Path(args.output) / name}")
    return EXIT_OK if solved == len(results) else EXIT_NOT_REACHED


def _add_pusht(subparsers: argparse._SubParsersAction[_Parser]) -> None:
    parser = subparsers.add_parser(
        "pusht",
        help="solve Push-T (gym-pusht) in closed loop from the model, episode by episode",
        description="Run episodes of gym_pusht/PushT-v0 as shipped: build the model of each episode "
        "from its first observation, plan a push over the T's faces and close the loop at the "
        "environment's 10 Hz until it reports success or the episode ends. Writes DIR/results.csv "
        "(one row per seed), DIR/summary.md and DIR/seed-N/ (actions.csv, episode.json, and "
        "episode.gif with --gif). Exit codes: 0 every episode solved, 4 some not solved, 2 invalid "
        "input (nothing written), 1 the 'pusht' extra (or, with --workers, the 'batch' extra) missing.",
    )
    parser.add_argument(
        "--seeds", metavar="A-B", default="0-99", help="the episodes' seeds, inclusive (default: 0-99)"
    )
    parser.add_argument(
        "-o", "--output", metavar="DIR", default="pusht", help="output directory (default: pusht)"
    )
    parser.add_argument(
        "--gif", metavar="N", type=_integer_at_least(0), default=0, help="write GIFs of the first N episodes"
    )
    parser.add_argument(
        "--workers",
        metavar="N",
        type=_integer_at_least(1),
        default=None,
        help="run the episodes on N local worker processes (the 'batch' extra; default: in this process)",
    )
    parser.set_defaults(func=cmd_pusht)


#: Registrars of the subcommands, in the order ``--help`` lists them.
COMMANDS: list[Callable[[argparse._SubParsersAction[_Parser]], None]] = [
    _add_plan,
    _add_demo,
    _add_figures,
    _add_execute,
    _add_view,
    _add_batch,
    _add_pusht,
]


def _check_output(args: argparse.Namespace) -> None:
    """Refuse, before any work, an output directory that is an existing file or cannot be
    written (``view -o`` names a file: its folder is checked)."""
    output = getattr(args, "output", None)
    if output is None:
        return
    if args.command == "view":
        if Path(output).is_dir():
            raise InvalidInputError(
                f"-o/--output: expected an HTML file, got {output!r}, an existing directory"
            )
        check_output_dir("-o/--output", Path(output).parent)
    else:
        check_output_dir("-o/--output", output)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every subcommand of :data:`COMMANDS`."""
    parser = _Parser(
        prog="flatpush",
        description="Plan and execute pushing manipulation with differential flatness.",
        epilog=EXIT_CODES,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True, parser_class=_Parser)
    for register in COMMANDS:
        register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name; ``sys.argv[1:]`` by default.

    Returns
    -------
    int
        0 on success, 2 for invalid input, 3 when no feasible plan exists, 4 when
        ``execute``'s run does not reach the goal, 130 when ``batch`` is interrupted, 1 for
        a missing extra and other failures (:data:`EXIT_CODES`).

    Examples
    --------
    >>> main(["figures", "--only", "nonexistent"])
    2
    """
    parser = build_parser()
    try:
        args = parser.parse_args(None if argv is None else list(argv))
    except SystemExit as exc:  # --help and --version (code 0) and usage errors (code 2)
        if exc.code is None:
            return EXIT_OK
        return exc.code if isinstance(exc.code, int) else EXIT_INVALID_INPUT
    try:
        _check_output(args)
        return int(args.func(args))
    except InvalidInputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_INVALID_INPUT
    except FlatpushError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except OSError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_FAILURE


if __name__ == "__main__":
    raise SystemExit(main())

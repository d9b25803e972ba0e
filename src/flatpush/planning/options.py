"""The planner's settings."""

from __future__ import annotations

from dataclasses import dataclass

from .._validate import check_int, check_positive
from ..errors import InvalidInputError
from ..trajectory import MAX_TABLE_ROWS, Sampling

__all__ = ["METHODS", "PlannerOptions"]

#: The solvers of the planner's path optimisations (:attr:`PlannerOptions.method`).
METHODS = ("scp", "ipopt")


@dataclass(frozen=True)
class PlannerOptions:
    """Settings of the planner.

    Attributes
    ----------
    n_grid : int
        Grid intervals of step 1 (the geometry is verified on 10x as many samples).
    n_timing : int
        Grid cells of step 2 (the limits are verified on 10x as many time samples).
    max_candidates : int
        Homotopy classes tried at most in step 1.
    n_samples : int or None
        Rows of the output trajectory (``trajectory.csv``), uniform in time on [0, T];
        None (the default) for as many as a replay of eq. (dk) from each row to the next
        needs to stay within its tolerances (:class:`~flatpush.trajectory.Sampling`).
    sample_rate : float or None
        Rows of the output trajectory at this rate [Hz] instead, from t = 0, and one at T.
    max_repairs : int
        Re-solves of a path on a finer grid, with margins, when verification of the
        geometry fails between grid points or step 2 finds the path stopping or turning
        back there.
    method : {'scp', 'ipopt'}
        How step 1 is solved: ``'scp'`` by sequential convex programming on the free
        control points (:mod:`flatpush.planning.path.shortest`), ``'ipopt'`` as one sparse NLP
        with lifted separating lines (:mod:`flatpush.planning.path.problem`).
    joint : bool
        After the two-step plan, the joint stage (:mod:`flatpush.planning.joint.stage`)
        minimises the duration over path and timing together, on a finer spline; its
        path is timed exactly, verified, and kept when it is faster.
    joint_levels : int
        Finer splines the joint stage may go to (a knot inserted in every span each
        time), each from the best plan so far, while the last one gained at least
        :data:`~flatpush.planning.planner.JOINT_GAIN` of the duration (one with
        acceleration limits).
    joint_classes : int
        Homotopy classes the joint stage runs on. With 1, the class whose step-1 path has
        the fastest rough timing, among those step 1 solved. With more, step 1 also solves the candidate classes that may hold a faster
        push (their route at full speed, ``bound / max_speed``, beats the rough timing of
        the paths found), and the joint stage runs on up to this many of them, the
        fastest rough timing first, its finer levels on the fastest: where given headings
        and turn rates bind, the fastest push often lies in another class than the
        shortest path's. It costs a joint stage per class.
    joint_nodes_per_cell : int
        Timing nodes of the joint stage per grid cell. Its timing sees the turn rate at
        the nodes alone; on one node per cell its minimum can put turn-rate peaks between
        them, which the exact timing then pays for (nodes are added there as the
        iteration budget allows). More nodes make every iteration dearer.
    time_limit : float
        Wall-clock budget of the whole plan [s], the planner's only stop that counts
        seconds. When it runs out, the planner returns the best verified plan so far, or
        fails with status ``'time_limit'``; a run that it cuts depends on the machine and
        its load. Every other stopping rule counts iterations, repairs or candidates.
    refine_max_iter : int
        IPOPT iterations of the joint refinement (``plan(..., refine=True)``), over all its
        levels and solves together. Unlike a wall-clock budget it stops the refinement at
        the same point on any machine, so a run repeats exactly.
    refine_time_limit : float or None
        A wall-clock budget of the joint refinement [s] of the user's own; by default
        (None) the refinement stops at ``refine_max_iter`` or ``time_limit``. Where it stops
        the refinement before the iteration budget does, the result depends on the machine.
    refine_levels : int
        Further refinements on ever finer splines (a knot inserted in every span each
        time), each from the best plan of the previous one, while each improves T and the
        budget lasts; 0 refines on step 1's spline only. A smooth spline approaches a
        bang-bang turn rate only with more knots.
    face_switching : bool or None
        Search over the slider's faces, with pusher transits between pushes
        (:mod:`flatpush.planning.faces.search`): True always, False never (face 0 only), None
        (default) for polygon sliders and scenarios that give ``pusher_start``.
    refine_timing_factor : int
        The joint refinement times every path, the two-step one first, on this many times
        ``n_timing`` cells (verified on 10x as many time samples): z linear in each cell
        falls short of the continuous optimum by O(h^2), most where an acceleration limit
        binds.
    """

    n_grid: int = 80
    n_timing: int = 1000
    max_candidates: int = 3
    n_samples: int | None = None
    sample_rate: float | None = None
    max_repairs: int = 3
    method: str = "scp"
    joint: bool = True
    joint_levels: int = 2
    joint_classes: int = 1
    joint_nodes_per_cell: int = 1
    time_limit: float = 60.0
    refine_max_iter: int = 2000
    refine_time_limit: float | None = None
    refine_levels: int = 2
    refine_timing_factor: int = 4
    face_switching: bool | None = None

    def __post_init__(self) -> None:
        for name, minimum in (
            ("n_grid", 2),
            ("n_timing", 2),
            ("max_candidates", 1),
            ("max_repairs", 0),
            ("joint_levels", 1),
            ("joint_classes", 1),
            ("joint_nodes_per_cell", 1),
            ("refine_levels", 0),
            ("refine_max_iter", 1),
            ("refine_timing_factor", 1),
        ):
            check_int(f"PlannerOptions.{name}", getattr(self, name), minimum)
        if self.n_samples is not None:
            check_int("PlannerOptions.n_samples", self.n_samples, 2)
            if self.n_samples > MAX_TABLE_ROWS:
                raise InvalidInputError(
                    f"PlannerOptions.n_samples: expected at most {MAX_TABLE_ROWS}, got {self.n_samples}"
                )
        if self.sample_rate is not None:
            check_positive("PlannerOptions.sample_rate", self.sample_rate)
        if self.n_samples is not None and self.sample_rate is not None:
            raise InvalidInputError(
                "PlannerOptions.n_samples, sample_rate: expected one of the two or neither, got both"
            )
        check_positive("PlannerOptions.time_limit", self.time_limit)
        if self.refine_time_limit is not None:
            check_positive("PlannerOptions.refine_time_limit", self.refine_time_limit)
        if self.method not in METHODS:
            raise InvalidInputError(f"PlannerOptions.method: expected one of {METHODS}, got {self.method!r}")
        if self.face_switching not in (None, True, False):
            raise InvalidInputError(
                f"PlannerOptions.face_switching: expected None, True or False, got {self.face_switching!r}"
            )
        if not isinstance(self.joint, bool):
            raise InvalidInputError(f"PlannerOptions.joint: expected True or False, got {self.joint!r}")

    @property
    def sampling(self) -> Sampling:
        """How the output trajectory is sampled: :attr:`n_samples` or :attr:`sample_rate`."""
        return Sampling(rate=self.sample_rate, rows=self.n_samples)

"""Open-loop rollouts of eq. (dk) with scipy's solve_ivp, noise and contact-loss events."""

from __future__ import annotations

import itertools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from ._validate import check_array, check_int, check_nonnegative
from .errors import InvalidInputError
from .friction import SCALAR_OPS, friction_rates
from .model import SliderPusher
from .trajectory import Trajectory

__all__ = ["InputSignal", "SimulationResult", "simulate", "simulate_pusher", "white_noise"]

Hold = Literal["linear", "zoh"]
_SEPARATION_TOL = 1e-12  # v_n may touch 0 (at rest) without losing contact
Status = Literal["completed", "contact_edge", "separation"]


@dataclass(frozen=True, eq=False)
class InputSignal:
    """Sampled input signals, held between samples.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Sample times [s], strictly increasing.
    values : ndarray, shape (n, m)
        Samples.
    hold : {'linear', 'zoh'}
        Linear interpolation, or zero-order hold (each sample held until the next).
    """

    t: NDArray[np.float64]
    values: NDArray[np.float64]
    hold: Hold = "linear"

    def __post_init__(self) -> None:
        t = check_array("t", self.t)
        v = check_array("values", self.values)
        if v.ndim == 1:
            v = v[:, None]
        if t.ndim != 1 or t.size < 1 or v.shape[0] != t.size or np.any(np.diff(t) <= 0):
            raise InvalidInputError("t: expected strictly increasing sample times, one per row of values")
        if self.hold not in ("linear", "zoh"):
            raise InvalidInputError(f"hold: expected 'linear' or 'zoh', got {self.hold!r}")
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "values", v)

    @classmethod
    def contact_from(cls, trajectory: Trajectory, hold: Hold = "linear") -> InputSignal:
        """``(v_t, v_n)`` of a trajectory, the inputs of eq. (dk)."""
        return cls(trajectory.t, trajectory.contact_inputs, hold)

    @classmethod
    def pusher_from(cls, trajectory: Trajectory, hold: Hold = "linear") -> InputSignal:
        """``(v_p, omega_p)`` of a trajectory, the pusher's unicycle inputs."""
        return cls(trajectory.t, trajectory.pusher_inputs, hold)

    def __call__(self, t: float) -> NDArray[np.float64]:
        if self.hold == "zoh":
            k = int(np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, self.t.size - 1))
            return self.values[k]
        return np.array([np.interp(t, self.t, col) for col in self.values.T])

    def discontinuities(self) -> NDArray[np.float64]:
        """Times where the signal jumps (sample times under zero-order hold)."""
        return self.t[1:] if self.hold == "zoh" else np.empty(0)


def white_noise(
    t_span: tuple[float, float], sigma: float, intervals: int, dim: int, seed: int | None
) -> InputSignal:
    """Piecewise-constant Gaussian white noise: ``intervals`` equal cells, each N(0, sigma^2)."""
    sigma = check_nonnegative("noise_sigma", sigma)
    n = check_int("noise_intervals", intervals, 1)
    rng = np.random.default_rng(seed)
    edges = np.linspace(t_span[0], t_span[1], n + 1)
    return InputSignal(edges[:-1], sigma * rng.standard_normal((n, dim)), "zoh")


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """A rollout of eq. (dk).

    Attributes
    ----------
    t : ndarray, shape (n,)
        Output times [s], up to the end or the event that stopped the rollout.
    states : ndarray, shape (n, 4) or (n, 5)
        ``(x_s, y_s, theta_s, c)``, and ``theta_p`` for pusher-driven rollouts.
    inputs : ndarray, shape (n, 2)
        The applied inputs (noise included): ``(v_t, v_n)`` or ``(v_p, omega_p)``.
    status : {'completed', 'contact_edge', 'separation'}
        Why the rollout ended: the end time, the contact reached a corner (``|c| = a/2``),
        or the pusher started to move away from the face (``v_n < 0``).
    t_end : float
        Time at which it ended [s].
    message : str
    """

    t: NDArray[np.float64]
    states: NDArray[np.float64]
    inputs: NDArray[np.float64]
    status: Status
    t_end: float
    message: str

    @property
    def success(self) -> bool:
        """True when the rollout reached its end time with contact kept."""
        return self.status == "completed"


InputLike = InputSignal | Callable[[float], npt.ArrayLike]


def _dense(sol: Any, times: NDArray[np.float64], dim: int) -> NDArray[np.float64]:
    """The dense output at ``times`` (possibly none), shape (len(times), dim)."""
    if times.size == 0:
        return np.empty((0, dim))
    return np.asarray(sol.sol(times), dtype=np.float64).T.reshape(-1, dim)


def _rollout(
    rhs: Callable[[float, NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]],
    x0: NDArray[np.float64],
    signal: Callable[[float], NDArray[np.float64]],
    t_span: tuple[float, float],
    breaks: NDArray[np.float64],
    events: list[Callable[[float, NDArray[np.float64]], float]],
    labels: list[Status],
    t_eval: NDArray[np.float64],
    rtol: float,
    atol: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64], Status, float]:
    t0, t1 = t_span
    edges = np.unique(np.concatenate([[t0, t1], breaks[(breaks > t0) & (breaks < t1)]]))
    for ev in events:
        ev.terminal = True  # type: ignore[attr-defined]
        ev.direction = -1  # type: ignore[attr-defined]  # only a crossing into the lost side counts
    ts: list[NDArray[np.float64]] = []
    xs: list[NDArray[np.float64]] = []
    x = x0
    for a, b in itertools.pairwise(edges):
        inner = float(np.nextafter(b, a))  # inputs jump at b: stay on this cell's side

        def f(t: float, y: NDArray[np.float64], inner: float = inner) -> NDArray[np.float64]:
            return rhs(t, y, signal(min(t, inner)))

        sel = t_eval[(t_eval >= a) & (t_eval < b)]
        sol = solve_ivp(f, (a, b), x, method="DOP853", rtol=rtol, atol=atol, events=events, dense_output=True)
        if sol.status == -1:
            raise InvalidInputError(f"simulation failed at t = {a:.6g}: {sol.message}")
        hit = [i for i, te in enumerate(sol.t_events) if te.size]
        if hit:
            i = min(hit, key=lambda j: sol.t_events[j][0])
            te = float(sol.t_events[i][0])
            sel = sel[sel <= te]
            ts += [sel, np.array([te])]
            xs += [_dense(sol, sel, x.size), sol.y_events[i][:1]]
            return np.concatenate(ts), np.concatenate(xs), labels[i], te
        ts.append(sel)
        xs.append(_dense(sol, sel, x.size))
        x = sol.y[:, -1]
    ts.append(np.array([t1]))
    xs.append(x[None, :])
    t_all, x_all = np.concatenate(ts), np.concatenate(xs)
    keep = np.concatenate([np.diff(t_all) > 0, [True]])
    return t_all[keep], x_all[keep], "completed", t1


def _signal(
    inputs: InputLike,
    t_span: tuple[float, float],
    noise_sigma: float,
    noise_intervals: int,
    seed: int | None,
    extra_breaks: npt.ArrayLike | None,
) -> tuple[Callable[[float], NDArray[np.float64]], NDArray[np.float64]]:
    """The input function, and the times where the integrator restarts: the signal's
    discontinuities, the caller's ``extra_breaks`` and the noise cells' edges."""
    if not callable(inputs):
        raise InvalidInputError(f"inputs: expected an InputSignal or a callable u(t), got {inputs!r}")
    breaks = inputs.discontinuities() if isinstance(inputs, InputSignal) else np.empty(0)
    if extra_breaks is not None:
        breaks = np.concatenate([breaks, check_array("breaks", extra_breaks).ravel()])

    def base(t: float) -> NDArray[np.float64]:
        return np.asarray(inputs(t), dtype=np.float64).reshape(2)

    if check_nonnegative("noise_sigma", noise_sigma) == 0.0:
        return base, breaks
    noise = white_noise(t_span, noise_sigma, noise_intervals, 2, seed)

    def noisy(t: float) -> NDArray[np.float64]:
        return base(t) + noise(t)

    return noisy, np.concatenate([breaks, noise.t[1:]])


def _span(t_span: tuple[float, float] | None, inputs: InputLike) -> tuple[float, float]:
    if t_span is None:
        if not isinstance(inputs, InputSignal):
            raise InvalidInputError("t_span: expected (t0, t1) when inputs is a callable")
        return float(inputs.t[0]), float(inputs.t[-1])
    t0, t1 = (float(v) for v in t_span)
    if not (np.isfinite(t0) and np.isfinite(t1) and t1 > t0):
        raise InvalidInputError(f"t_span: expected finite (t0, t1) with t1 > t0, got {t_span!r}")
    return t0, t1


def simulate(
    model: SliderPusher,
    x0: npt.ArrayLike,
    inputs: InputLike,
    t_span: tuple[float, float] | None = None,
    *,
    t_eval: npt.ArrayLike | None = None,
    noise_sigma: float = 0.0,
    noise_intervals: int = 250,
    seed: int | None = None,
    breaks: npt.ArrayLike | None = None,
    rtol: float = 1e-10,
    atol: float = 1e-12,
) -> SimulationResult:
    """Integrate eq. (dk) from ``x0`` under contact inputs ``(v_t, v_n)``.

    The rollout stops where contact is lost: the contact reaches a corner of the face
    (``|c| = a/2``) or the pusher moves away from it (``v_n < 0``).

    Parameters
    ----------
    model : SliderPusher
    x0 : array_like, shape (4,)
        Initial ``(x_s, y_s, theta_s, c)``.
    inputs : InputSignal or callable
        ``(v_t, v_n)`` [m/s] as a function of time.
    t_span : (float, float), optional
        Start and end time [s]; by default the signal's sample range.
    t_eval : array_like, optional
        Output times; 1001 equidistant by default.
    noise_sigma : float
        Standard deviation of Gaussian white noise added to both inputs [m/s]
        (piecewise constant on ``noise_intervals`` equal cells; 0 for none).
    noise_intervals : int
        Number of noise cells on ``t_span``.
    seed : int, optional
        Seed of the noise generator (a fresh ``numpy.random.default_rng``).
    breaks : array_like, optional
        Times [s] where the inputs jump or change sharply (as an :class:`InputSignal`'s
        samples do under zero-order hold); the integrator restarts at each, so that no
        step spans one. A plan's time-law nodes near its ends, where it gets up to speed
        within a small fraction of a cell, are such times.
    rtol, atol : float
        Tolerances of the DOP853 integrator.

    Returns
    -------
    SimulationResult

    Examples
    --------
    >>> m = SliderPusher(1.0, 1.0, 0.2)
    >>> res = simulate(m, [0, 0, 0, 0.0], lambda t: [1.0, 1.0], (0.0, 5.0))
    >>> res.status, round(res.t_end, 3) < 5.0
    ('contact_edge', True)
    """
    x = check_array("x0", x0)
    if x.shape != (4,):
        raise InvalidInputError(f"x0: expected shape (4,) = (x_s, y_s, theta_s, c), got {x.shape}")
    span = _span(t_span, inputs)
    signal, jumps = _signal(inputs, span, noise_sigma, noise_intervals, seed, breaks)
    lo, hi = model.contact_range

    def rhs(t: float, y: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
        return model.dynamics(y, u)

    events = [lambda t, y: min(y[3] - lo, hi - y[3]), lambda t, y: signal(t)[1] + _SEPARATION_TOL]
    return _finish(model, x, signal, span, jumps, events, rhs, t_eval, rtol, atol, 4)


def simulate_pusher(
    model: SliderPusher,
    x0: npt.ArrayLike,
    theta_p0: float,
    pusher_inputs: InputLike,
    t_span: tuple[float, float] | None = None,
    *,
    t_eval: npt.ArrayLike | None = None,
    noise_sigma: float = 0.0,
    noise_intervals: int = 250,
    seed: int | None = None,
    breaks: npt.ArrayLike | None = None,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    friction: float = 0.0,
) -> SimulationResult:
    """Integrate eq. (dk) driven by the pusher's unicycle inputs ``(v_p, omega_p)``.

    The state is extended by the pusher heading: ``(x_s, y_s, theta_s, c, theta_p)``, with
    ``v_t = -v_p sin(theta_p - theta_s)``, ``v_n = v_p cos(theta_p - theta_s)``.
    Parameters as :func:`simulate`; ``theta_p0`` is the initial pusher heading [rad]. With
    ``friction`` mu > 0 the contact sticks or slides (:func:`flatpush.friction.friction_rates`,
    the turn rate ``omega_p`` spinning the disk against the face).
    """
    x = check_array("x0", x0)
    if x.shape != (4,):
        raise InvalidInputError(f"x0: expected shape (4,) = (x_s, y_s, theta_s, c), got {x.shape}")
    th = check_array("theta_p0", theta_p0)
    if th.shape != ():
        raise InvalidInputError("theta_p0: expected a scalar heading [rad]")
    span = _span(t_span, pusher_inputs)
    signal, jumps = _signal(pusher_inputs, span, noise_sigma, noise_intervals, seed, breaks)
    lo, hi = model.contact_range

    mu = check_nonnegative("friction", friction)
    h, r = model.face_distance, model.pusher_radius

    def rhs(t: float, y: NDArray[np.float64], u: NDArray[np.float64]) -> NDArray[np.float64]:
        if mu == 0.0:
            return model.pusher_driven_dynamics(y, u)
        phi = y[4] - y[2]
        v_t, v_n = -u[0] * np.sin(phi), u[0] * np.cos(phi)
        rates = friction_rates(y[2], y[3], v_t, v_n, u[1], model.beta, h, r, mu, SCALAR_OPS)
        return np.array([*rates, u[1]])

    events = [
        lambda t, y: min(y[3] - lo, hi - y[3]),
        lambda t, y: signal(t)[0] * np.cos(y[4] - y[2]) + _SEPARATION_TOL,
    ]
    return _finish(model, np.append(x, float(th)), signal, span, jumps, events, rhs, t_eval, rtol, atol, 5)


def _finish(
    model: SliderPusher,
    x0: NDArray[np.float64],
    signal: Callable[[float], NDArray[np.float64]],
    span: tuple[float, float],
    breaks: NDArray[np.float64],
    events: list[Callable[[float, NDArray[np.float64]], float]],
    rhs: Callable[[float, NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]],
    t_eval: npt.ArrayLike | None,
    rtol: float,
    atol: float,
    dim: int,
) -> SimulationResult:
    labels: list[Status] = ["contact_edge", "separation"]
    te = np.linspace(*span, 1001) if t_eval is None else np.sort(check_array("t_eval", t_eval))
    for ev, label in zip(events, labels, strict=True):
        if ev(span[0], x0) < 0:
            u0 = signal(span[0])[None, :]
            return SimulationResult(
                np.array([span[0]]), x0[None, :], u0, label, span[0], _describe(label, span[0])
            )
    t, x, status, t_end = _rollout(rhs, x0, signal, span, breaks, events, labels, te, rtol, atol)
    u = np.array([signal(ti) for ti in t])
    return SimulationResult(t, x, u, status, t_end, _describe(status, t_end))


def _describe(status: Status, t: float) -> str:
    if status == "completed":
        return f"completed at t = {t:.6g} s with contact kept"
    if status == "contact_edge":
        return f"contact lost at t = {t:.6g} s: the contact point reached a corner (|c| = a/2)"
    return f"contact lost at t = {t:.6g} s: the pusher moved away from the face (v_n < 0)"

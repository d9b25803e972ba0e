"""The simulator interface of plan execution, and the quasi-static model as a simulator.

Every execution back end (the quasi-static model here, MuJoCo in
:mod:`flatpush.execution.mujoco_sim`) implements :class:`PushSimulator`: it is reset to a
slider state and a pusher pose, stepped under the pusher's unicycle inputs
``(v_p, omega_p)`` held constant over ``dt``, and measured through the slider pose, the
pusher pose and the contact offset ``c`` (``None`` while the pusher is detached).

Frames and conventions follow :mod:`flatpush.model`: headings are angles of the body
y-axis (a slider at heading ``theta`` is pushed along ``(-sin theta, cos theta)``); in
contact the pusher centre sits at body coordinates ``(c, -alpha)``, ``alpha = b/2 + r``.

Contact model of :class:`ModelSimulator`
----------------------------------------
While in contact the state ``(x_s, y_s, theta_s, c, theta_p)`` follows eq. (dk) driven by
the pusher (:meth:`flatpush.model.SliderPusher.pusher_driven_dynamics`, evaluated through
the same :func:`flatpush.model.dk_rates` on one state at a time, without the array
checks; DOP853 per step with terminal events for the two contact conditions). The pusher
detaches when it starts to move away from the face (``v_n < 0``) or the contact point
passes a corner (``|c| > a/2``). Detached, the slider stops at once (quasi-static: with no
pushing force, friction holds it) and the pusher moves freely as a unicycle. With
``reattach=True`` (the default) contact is made again when the free pusher comes back to
the face line (body ``y = -alpha``, moving towards the slider) within the face
(``|x| <= a/2``): small separations, e.g. a noisy forward speed at rest, are then
recoverable, as on a real robot. The slider's sides are not modelled as obstacles for a
detached pusher.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from .._validate import check_array, check_finite, check_positive
from ..errors import InvalidInputError
from ..model import SliderPusher, dk_rates

__all__ = [
    "ModelSimulator",
    "PushSimulator",
    "body_coordinates",
    "check_pusher_pose",
    "check_slider_state",
]

_SEPARATION_TOL = 1e-12  # v_n may touch 0 (at rest) without losing contact


@runtime_checkable
class PushSimulator(Protocol):
    """What plan execution needs from a simulator (or a robot).

    The execution loop calls :meth:`reset` once, then alternates measurements
    (:meth:`slider_pose`, :meth:`pusher_pose`, :meth:`contact`) with :meth:`step`.
    """

    def reset(self, slider_state: npt.ArrayLike, pusher_pose: npt.ArrayLike) -> None:
        """Start from a slider state and a pusher pose.

        Parameters
        ----------
        slider_state : array_like, shape (4,)
            ``(x_s, y_s, theta_s, c)`` [m, m, rad, m]; ``c`` is the planned contact offset
            (a simulator may recompute it from the poses).
        pusher_pose : array_like, shape (3,)
            ``(x_p, y_p, theta_p)`` [m, m, rad].
        """
        ...

    def step(self, v_p: float, omega_p: float, dt: float) -> None:
        """Advance by ``dt`` [s] with the pusher's inputs ``(v_p, omega_p)`` held constant."""
        ...

    def slider_pose(self) -> NDArray[np.float64]:
        """The slider pose ``(x_s, y_s, theta_s)``, shape (3,)."""
        ...

    def pusher_pose(self) -> NDArray[np.float64]:
        """The pusher pose ``(x_p, y_p, theta_p)``, shape (3,)."""
        ...

    def contact(self) -> float | None:
        """The contact offset ``c`` [m] along the pushed face, ``None`` while detached."""
        ...


def check_slider_state(slider_state: npt.ArrayLike) -> NDArray[np.float64]:
    """Validate and return a slider state ``(x_s, y_s, theta_s, c)``, shape (4,)."""
    x = check_array("slider_state", slider_state)
    if x.shape != (4,):
        raise InvalidInputError(f"slider_state: expected shape (4,) = (x_s, y_s, theta_s, c), got {x.shape}")
    return x


def check_pusher_pose(pusher_pose: npt.ArrayLike) -> NDArray[np.float64]:
    """Validate and return a pusher pose ``(x_p, y_p, theta_p)``, shape (3,)."""
    p = check_array("pusher_pose", pusher_pose)
    if p.shape != (3,):
        raise InvalidInputError(f"pusher_pose: expected shape (3,) = (x_p, y_p, theta_p), got {p.shape}")
    return p


def body_coordinates(slider_pose: npt.ArrayLike, point: npt.ArrayLike) -> NDArray[np.float64]:
    """Coordinates of world points in the slider's body frame.

    In contact the pusher centre is at ``(c, -alpha)``, so the first coordinate of the
    pusher centre is the contact offset ``c`` measured from the poses.

    Parameters
    ----------
    slider_pose : array_like, shape (..., 3)
        ``(x_s, y_s, theta_s)``.
    point : array_like, shape (..., 2)
        World points ``(x, y)`` [m].

    Returns
    -------
    ndarray, shape (..., 2)
        Body coordinates ``(x_b, y_b)`` [m].

    Examples
    --------
    >>> body_coordinates([0.0, 0.0, np.pi / 2], [0.7, 0.1]).round(6).tolist()
    [0.1, -0.7]
    """
    s = np.asarray(slider_pose, dtype=np.float64)
    p = np.asarray(point, dtype=np.float64)
    dx, dy = p[..., 0] - s[..., 0], p[..., 1] - s[..., 1]
    ct, st = np.cos(s[..., 2]), np.sin(s[..., 2])
    return np.stack([ct * dx + st * dy, -st * dx + ct * dy], axis=-1)


@dataclass(eq=False)
class ModelSimulator:
    """The quasi-static model (eq. (dk)) as a :class:`PushSimulator`, with contact loss.

    The "true" model may differ from the one a plan was made with (e.g. another beta):
    pass it here and give the controller the plan's model.

    Parameters
    ----------
    model : SliderPusher
        The simulated slider and pusher.
    reattach : bool
        Whether a detached pusher makes contact again when it returns to the face
        (see the module docstring).
    rtol, atol : float
        Tolerances of the DOP853 integrator.

    Attributes
    ----------
    contact_losses : int
        Number of detachments since :meth:`reset`.

    Examples
    --------
    >>> sim = ModelSimulator(SliderPusher(1.0, 1.0, 0.2))
    >>> sim.reset([0.0, 0.0, 0.0, 0.0], [0.0, -0.7, 0.0])
    >>> sim.step(0.5, 0.0, 1.0)
    >>> sim.slider_pose().round(6).tolist(), sim.contact()
    ([0.0, 0.5, 0.0], 0.0)
    """

    model: SliderPusher
    reattach: bool = True
    rtol: float = 1e-9
    atol: float = 1e-11

    def __post_init__(self) -> None:
        if not isinstance(self.model, SliderPusher):
            raise InvalidInputError(f"model: expected a SliderPusher, got {self.model!r}")
        self.rtol = check_positive("rtol", self.rtol)
        self.atol = check_positive("atol", self.atol)
        self._slider = np.zeros(4)  # x_s, y_s, theta_s, c (c meaningful in contact only)
        self._pusher = np.array([0.0, -self.model.alpha, 0.0])
        self._in_contact = True
        self.contact_losses = 0
        self.time = 0.0

    # -- PushSimulator -------------------------------------------------------------------
    def reset(self, slider_state: npt.ArrayLike, pusher_pose: npt.ArrayLike) -> None:
        """Start from a slider state; the pusher touches the face if it is close to it.

        The contact offset is taken from the poses (body x of the pusher centre); the
        pusher starts in contact when its body y is within 1e-6 m of ``-alpha`` and
        ``|c| <= a/2``, detached otherwise. ``slider_state[3]`` is not used.
        """
        x = check_slider_state(slider_state)
        p = check_pusher_pose(pusher_pose)
        q = body_coordinates(x[:3], p[:2])
        self._slider = np.array([x[0], x[1], x[2], q[0]])
        self._pusher = p.copy()
        self._in_contact = bool(
            abs(q[1] + self.model.alpha) <= 1e-6 and abs(q[0]) <= self.model.contact_limit
        )
        if self._in_contact:
            self._sync_pusher()
        self.contact_losses = 0
        self.time = 0.0

    def step(self, v_p: float, omega_p: float, dt: float) -> None:
        """Advance by ``dt`` [s] under constant ``(v_p, omega_p)``, switching contact modes."""
        u = np.array([check_finite("v_p", v_p), check_finite("omega_p", omega_p)])
        remaining = check_positive("dt", dt)
        for _ in range(8):  # mode switches within one step; more would be chattering
            if remaining <= 0.0:
                break
            used = self._contact_phase(u, remaining) if self._in_contact else self._free_phase(u, remaining)
            remaining -= used
        else:
            if remaining > 0.0:  # give up switching: finish the step detached
                self._free_phase(u, remaining, allow_reattach=False)
        self.time += float(dt)

    def slider_pose(self) -> NDArray[np.float64]:
        """The slider pose ``(x_s, y_s, theta_s)``, shape (3,)."""
        return self._slider[:3].copy()

    def pusher_pose(self) -> NDArray[np.float64]:
        """The pusher pose ``(x_p, y_p, theta_p)``, shape (3,)."""
        return self._pusher.copy()

    def contact(self) -> float | None:
        """The contact offset ``c`` [m], ``None`` while the pusher is detached."""
        return float(self._slider[3]) if self._in_contact else None

    # -- modes ---------------------------------------------------------------------------
    def _sync_pusher(self) -> None:
        self._pusher[:2] = self.model.pusher_position(self._slider)

    def _contact_phase(self, u: NDArray[np.float64], duration: float) -> float:
        """Integrate in contact; return the time used (less than duration on detachment)."""
        m = self.model
        y0 = np.append(self._slider, self._pusher[2])
        v_n0 = u[0] * np.cos(y0[4] - y0[2])
        if v_n0 < -_SEPARATION_TOL or abs(y0[3]) > m.contact_limit:
            self._detach()
            return 0.0

        beta, alpha, v_p, omega_p = m.beta, m.alpha, float(u[0]), float(u[1])

        def rhs(t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
            # SliderPusher.pusher_driven_dynamics on one state, without its per-call checks
            phi = y[4] - y[2]
            rates = dk_rates(
                y[2], y[3], -v_p * math.sin(phi), v_p * math.cos(phi), beta, alpha, math.sin, math.cos
            )
            return np.array([*rates, omega_p])

        def edge(t: float, y: NDArray[np.float64]) -> float:
            return m.contact_limit - abs(y[3])

        def separation(t: float, y: NDArray[np.float64]) -> float:
            return float(u[0] * np.cos(y[4] - y[2]) + _SEPARATION_TOL)

        events = [edge, separation]
        for ev in events:
            ev.terminal = True  # type: ignore[attr-defined]
            ev.direction = -1  # type: ignore[attr-defined]
        sol = solve_ivp(
            rhs, (0.0, duration), y0, method="DOP853", rtol=self.rtol, atol=self.atol, events=events
        )
        if sol.status == -1:
            raise InvalidInputError(f"simulation failed: {sol.message}")
        y = sol.y[:, -1]
        self._slider = y[:4].copy()
        self._pusher[2] = y[4]
        self._sync_pusher()
        if sol.status == 1:  # an event: detach at its time
            self._detach()
            return float(sol.t[-1])
        return duration

    def _detach(self) -> None:
        self._in_contact = False
        self.contact_losses += 1

    def _free_phase(self, u: NDArray[np.float64], duration: float, allow_reattach: bool = True) -> float:
        """Move the pusher freely (the slider at rest); return the time used."""
        m = self.model
        s = self._slider[:3].copy()

        def rhs(t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.array([-u[0] * np.sin(y[2]), u[0] * np.cos(y[2]), u[1]])

        def touch(t: float, y: NDArray[np.float64]) -> float:
            q = body_coordinates(s, y[:2])
            return float(q[1] + m.alpha)  # crosses 0 upwards when the pusher reaches the face line

        touch.terminal = True  # type: ignore[attr-defined]
        touch.direction = 1  # type: ignore[attr-defined]
        reattach = allow_reattach and self.reattach
        q0 = body_coordinates(s, self._pusher[:2])
        # Leaving the face line at the start must not count as touching it.
        start_away = q0[1] + m.alpha < -1e-12
        sol = solve_ivp(
            rhs,
            (0.0, duration),
            self._pusher,
            method="DOP853",
            rtol=self.rtol,
            atol=self.atol,
            events=[touch] if reattach and start_away else None,
        )
        if sol.status == -1:
            raise InvalidInputError(f"simulation failed: {sol.message}")
        self._pusher = sol.y[:, -1].copy()
        if sol.status == 1:
            q = body_coordinates(s, self._pusher[:2])
            used = float(sol.t[-1])
            if abs(q[0]) <= m.contact_limit:
                self._slider[3] = q[0]
                self._in_contact = True
                self._sync_pusher()
                return used
            # Beside the face: it passes the face line without touching; finish the step.
            if duration - used > 0.0:
                self._free_phase(u, duration - used, allow_reattach=False)
            return duration
        if reattach and not start_away:
            # On the face line (just detached): re-contact only if now moving into the face.
            q = body_coordinates(s, self._pusher[:2])
            if abs(q[0]) <= m.contact_limit and q[1] + m.alpha > 0.0:
                self._slider[3] = q[0]
                self._in_contact = True
                self._sync_pusher()
        return duration

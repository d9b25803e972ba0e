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
The model's outline is a convex polygon (a rectangle's four corners), and the pusher
pushes whichever face k it touches: eq. (dk) in that face's frame
(:mod:`flatpush.polygon`), with ``alpha_k = h_k + r``, the face frame's heading
``theta_s + psi_k`` and the offset ``c`` along the face within its own ends
``[c_min, c_max]``; face 0 is the model's own pushed face ``y = -alpha``. While in contact
the state ``(x_s, y_s, theta_s, c, theta_p)`` follows eq. (dk) driven by the pusher (as
:meth:`flatpush.model.SliderPusher.pusher_driven_dynamics`, through the same
:func:`flatpush.model.dk_rates` on one state at a time, without the array checks; DOP853
per step with terminal events for the two contact conditions). The pusher detaches when it
starts to move away from the face (``v_n < 0``) or the contact point passes one of its
ends. Detached, the slider stops at once (quasi-static: with no pushing force, friction
holds it) and the pusher moves freely as a unicycle. With ``reattach=True`` (the default)
contact is made again when the free pusher's disk reaches a face's line from outside
within the face's ends; a line crossed beside its face is passed. Small separations, e.g.
a noisy forward speed at rest, are then recoverable, as on a real robot.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt
from numpy.typing import NDArray
from scipy.integrate import solve_ivp

from .._validate import check_array, check_finite, check_nonnegative, check_positive
from ..errors import InvalidInputError
from ..friction import SCALAR_OPS, friction_rates
from ..geometry import body_points_at
from ..model import SliderPusher, dk_rates
from ..outline import Outline
from ..polygon import ConvexPolygon, Face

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


@dataclass(frozen=True)
class _FaceGeometry:
    """Face k of the simulated outline, as the contact model needs it (body frame)."""

    index: int
    psi: float
    alpha: float
    c_min: float
    c_max: float
    foot: NDArray[np.float64]
    direction: NDArray[np.float64]
    normal: NDArray[np.float64]

    def pusher_centre(self, c: float, radius: float) -> NDArray[np.float64]:
        """The pusher's centre touching the face at offset ``c``, body frame [m]."""
        return self.foot + c * self.direction + radius * self.normal

    def gap(self, q: NDArray[np.float64]) -> float:
        """How far the disk centred at body point ``q`` is off the face's line, outwards [m]."""
        return float(self.normal @ q) - self.alpha

    def along(self, q: NDArray[np.float64]) -> float:
        """The offset of body point ``q`` along the face from its foot [m]."""
        return float(self.direction @ (q - self.foot))


def _faces_of(model: SliderPusher) -> tuple[_FaceGeometry, ...]:
    """Every face of the model's outline (its body frame: the pushed face is face 0)."""
    r = model.pusher_radius
    if len(model.parts) == 1:
        faces: Sequence[Face] = ConvexPolygon(model.vertices).faces
    else:  # each face as far as the disk touches it alone
        faces = Outline(model.vertices, center=np.zeros(2), parts=model.parts).contact_faces(r)
    return tuple(
        _FaceGeometry(f.index, f.psi, f.distance + r, f.c_min, f.c_max, f.foot, f.direction, f.normal)
        for f in faces
    )


@dataclass(eq=False)
class ModelSimulator:
    """The quasi-static model (eq. (dk)) as a :class:`PushSimulator`, on every face, with
    contact loss.

    The "true" model may differ from the one a plan was made with (e.g. another beta):
    pass it here and give the controller the plan's model. The pusher pushes whichever
    face of the model's outline it touches (:mod:`flatpush.polygon`: face k is eq. (dk) in
    its face frame, with ``alpha_k = h_k + r`` and the face's own contact range); the
    model's own pushed face, ``y = -alpha``, is face 0.

    Parameters
    ----------
    model : SliderPusher
        The simulated slider and pusher.
    reattach : bool
        Whether a detached pusher makes contact again when it returns to a face
        (see the module docstring).
    rtol, atol : float
        Tolerances of the DOP853 integrator.
    friction : float
        Friction coefficient mu at the contact, >= 0: the contact sticks or slides
        (:func:`flatpush.friction.friction_rates`, with the unicycle's turn rate as the
        disk's spin); 0 for the frictionless eq. (dk).

    Attributes
    ----------
    contact_losses : int
        Number of detachments since :meth:`reset`.

    Examples
    --------
    >>> sim = ModelSimulator(SliderPusher(1.0, 1.0, 0.2))
    >>> sim.reset([0.0, 0.0, 0.0, 0.0], [0.0, -0.7, 0.0])
    >>> sim.step(0.5, 0.0, 1.0)
    >>> sim.slider_pose().round(6).tolist(), sim.contact(), sim.contact_face()
    ([0.0, 0.5, 0.0], 0.0, 0)
    >>> sim.reset([0.0, 0.0, 0.0, 0.0], [0.7, 0.0, np.pi / 2])  # on face 1, pushing along -x
    >>> sim.step(0.5, 0.0, 1.0)
    >>> (sim.slider_pose().round(6) + 0.0).tolist(), sim.contact_face()
    ([-0.5, 0.0, 0.0], 1)
    """

    model: SliderPusher
    reattach: bool = True
    rtol: float = 1e-9
    atol: float = 1e-11
    friction: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.model, SliderPusher):
            raise InvalidInputError(f"model: expected a SliderPusher, got {self.model!r}")
        self.rtol = check_positive("rtol", self.rtol)
        self.atol = check_positive("atol", self.atol)
        self.friction = check_nonnegative("friction", self.friction)
        self._faces = _faces_of(self.model)
        self._slider = np.zeros(4)  # x_s, y_s, theta_s, c (c along the face in contact)
        self._pusher = np.array([0.0, -self.model.alpha, 0.0])
        self._face: int | None = 0
        self.contact_losses = 0
        self.time = 0.0

    # -- PushSimulator -------------------------------------------------------------------
    def reset(self, slider_state: npt.ArrayLike, pusher_pose: npt.ArrayLike) -> None:
        """Start from a slider state; the pusher touches a face if it is close to it.

        The pusher starts in contact with the face whose line its disk touches within
        1e-6 m, within the face's ends, and detached where there is none; the contact
        offset is taken from the poses. ``slider_state[3]`` is not used.
        """
        x = check_slider_state(slider_state)
        p = check_pusher_pose(pusher_pose)
        q = body_coordinates(x[:3], p[:2])
        self._slider = np.array([x[0], x[1], x[2], 0.0])
        self._pusher = p.copy()
        self._face = None
        touching = [f for f in self._faces if abs(f.gap(q)) <= 1e-6 and f.c_min <= f.along(q) <= f.c_max]
        if touching:
            face = min(touching, key=lambda f: abs(f.gap(q)))
            self._attach(face, face.along(q))
        self.contact_losses = 0
        self.time = 0.0

    def step(self, v_p: float, omega_p: float, dt: float) -> None:
        """Advance by ``dt`` [s] under constant ``(v_p, omega_p)``, switching contact modes."""
        u = np.array([check_finite("v_p", v_p), check_finite("omega_p", omega_p)])
        remaining = check_positive("dt", dt)
        for _ in range(8):  # mode switches within one step; more would be chattering
            if remaining <= 0.0:
                break
            in_contact = self._face is not None
            used = self._contact_phase(u, remaining) if in_contact else self._free_phase(u, remaining)
            remaining -= used
        else:
            if remaining > 0.0:  # give up switching: finish the step detached
                if self._face is not None:
                    self._detach()
                self._free_phase(u, remaining, allow_reattach=False)
        self.time += float(dt)

    def slider_pose(self) -> NDArray[np.float64]:
        """The slider pose ``(x_s, y_s, theta_s)``, shape (3,)."""
        return self._slider[:3].copy()

    def pusher_pose(self) -> NDArray[np.float64]:
        """The pusher pose ``(x_p, y_p, theta_p)``, shape (3,)."""
        return self._pusher.copy()

    def contact(self) -> float | None:
        """The contact offset ``c`` [m] along the face in contact, ``None`` while detached."""
        return float(self._slider[3]) if self._face is not None else None

    def contact_face(self) -> int | None:
        """The face in contact (0: the model's own pushed face), ``None`` while detached."""
        return self._face

    # -- modes ---------------------------------------------------------------------------
    def _attach(self, face: _FaceGeometry, c: float) -> None:
        self._face = face.index
        self._slider[3] = c
        self._sync_pusher()

    def _sync_pusher(self) -> None:
        assert self._face is not None
        face = self._faces[self._face]
        centre = face.pusher_centre(float(self._slider[3]), self.model.pusher_radius)
        x, y, theta = self._slider[:3]
        self._pusher[:2] = body_points_at(x, y, theta, centre[None, :])[0]

    def _contact_phase(self, u: NDArray[np.float64], duration: float) -> float:
        """Integrate in contact; return the time used (less than duration on detachment)."""
        assert self._face is not None
        face = self._faces[self._face]
        y0 = np.append(self._slider, self._pusher[2])
        v_n0 = u[0] * np.cos(y0[4] - y0[2] - face.psi)
        if v_n0 < -_SEPARATION_TOL or not face.c_min <= y0[3] <= face.c_max:
            self._detach()
            return 0.0

        beta, alpha, psi, v_p, omega_p = self.model.beta, face.alpha, face.psi, float(u[0]), float(u[1])
        r, mu = self.model.pusher_radius, self.friction

        def rhs(t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
            # SliderPusher.pusher_driven_dynamics in the face frame, without its per-call checks
            theta_f = y[2] + psi
            phi = y[4] - theta_f
            v_t, v_n = -v_p * math.sin(phi), v_p * math.cos(phi)
            if mu > 0.0:
                rates = friction_rates(theta_f, y[3], v_t, v_n, omega_p, beta, alpha - r, r, mu, SCALAR_OPS)
            else:
                rates = dk_rates(theta_f, y[3], v_t, v_n, beta, alpha, math.sin, math.cos)
            return np.array([*rates, omega_p])

        def edge(t: float, y: NDArray[np.float64]) -> float:
            return min(y[3] - face.c_min, face.c_max - y[3])

        def separation(t: float, y: NDArray[np.float64]) -> float:
            return float(u[0] * np.cos(y[4] - y[2] - psi) + _SEPARATION_TOL)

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
        self._face = None
        self.contact_losses += 1

    def _free_phase(self, u: NDArray[np.float64], duration: float, allow_reattach: bool = True) -> float:
        """Move the pusher freely (the slider at rest); return the time used.

        Contact is made where the disk reaches a face's line from outside within the face's
        ends; a line crossed beside its face is passed, and not watched again this step.
        """
        s = self._slider[:3].copy()

        def rhs(t: float, y: NDArray[np.float64]) -> NDArray[np.float64]:
            return np.array([-u[0] * np.sin(y[2]), u[0] * np.cos(y[2]), u[1]])

        def touch(face: _FaceGeometry) -> Any:
            def event(t: float, y: NDArray[np.float64]) -> float:
                return face.gap(body_coordinates(s, y[:2]))  # falls through 0 onto the line

            event.terminal = True  # type: ignore[attr-defined]
            event.direction = -1  # type: ignore[attr-defined]
            return event

        reattach = allow_reattach and self.reattach
        q0 = body_coordinates(s, self._pusher[:2])
        # lines the disk is off (outside of) can be reached; leaving a line is not touching it
        watched = [f for f in self._faces if f.gap(q0) > 1e-12] if reattach else []
        elapsed = 0.0
        while True:
            events = [touch(f) for f in watched]
            sol = solve_ivp(
                rhs,
                (0.0, duration - elapsed),
                self._pusher,
                method="DOP853",
                rtol=self.rtol,
                atol=self.atol,
                events=events or None,
            )
            if sol.status == -1:
                raise InvalidInputError(f"simulation failed: {sol.message}")
            self._pusher = sol.y[:, -1].copy()
            if sol.status != 1:
                break
            elapsed += float(sol.t[-1])
            hit = next(f for f, times in zip(watched, sol.t_events, strict=True) if times.size)
            q = body_coordinates(s, self._pusher[:2])
            if hit.c_min <= hit.along(q) <= hit.c_max:
                self._attach(hit, hit.along(q))
                return elapsed
            watched.remove(hit)  # beside the face: its line is passed
        if reattach:
            # on a face's line (just detached): contact again only if now moving into the face
            q = body_coordinates(s, self._pusher[:2])
            for f in self._faces:
                if -1e-9 <= f.gap(q0) <= 1e-12 and f.gap(q) < 0.0 and f.c_min <= f.along(q) <= f.c_max:
                    self._attach(f, f.along(q))
                    break
        return duration

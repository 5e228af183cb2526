"""Cubic-step trajectories: trunk motion along a path over the terrain trend, swing and slip.

Everything here is governed by the cubic approximation of the Heaviside step (paper,
assumption 2): ``S(w) = 3 w^2 - 2 w^3`` on ``[0, 1]`` (``S = 0`` before, ``1`` after), C1 with
zero slope at both ends.

Trunk (:class:`TrunkPath`, :class:`TimeWarp`)
    The trunk advances along a planar path (straight, crab, turning, spinning) by a progress
    ``s`` [m]; its speed is ``speed * sigma(t)`` with ``sigma`` a cubic step from 0 to 1 over
    ``ramp_time`` at the start and back to 0 at the end (so the trunk position is C2). The gait
    clock is the *trunk* clock ``tau(t) = int_0^t sigma``: every support phase moves the trunk by
    one stroke whatever the speed profile, and the start-up/slow-down cycles last
    ``ramp_time / 2`` longer than the others. Height and attitude follow the terrain trend
    (:meth:`~hexapod_pin.terrain.Terrain.trend`): ``z = H(xy) + body_height``; Bryant angles
    ``alpha = atan(H_y)``, ``beta = -atan(H_x / sqrt(1 + H_y^2))`` (the trunk's z axis is the
    trend normal; on the Case I stair ``alpha = atan(h_s / b_s)``) and ``gamma = psi``, the path
    heading (yaw about the tilted trunk normal).

Swing (:func:`swing_motion`)
    From the lift-off point to the foothold in normalised swing time ``u`` in [0, 1]: the foot
    rises vertically by a cubic step over ``[0, rise]`` to the apex, moves horizontally by a
    cubic step over ``[transfer_start, transfer_end]`` and descends over ``[1 - descent, 1]``;
    a Hermite term ``v_td T d (w^3 - w^2)`` on the descent makes it touch down with the chosen
    velocity ``v_td`` (``-touchdown_speed * n``, into the ground along the normal) instead of
    zero. The swing is C1 everywhere, starts at rest and ends at ``v_td``.

Slip (:func:`slip_motion`)
    A support foot slides in the terrain's tangent plane at the foothold, in the direction at
    ``slip angle`` from the terrain frame's x axis, with a velocity profile rising by a cubic
    step over the first ``ramp_fraction`` of the support phase and falling over the last one,
    so it is at rest at touchdown (after the impact) and at lift-off; the peak speed is capped
    so that the displacement stays below ``max_displacement`` per support phase.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

from hexapod_pin.schema import require
from hexapod_pin.smooth import smooth_step, smooth_step_integral
from hexapod_pin.terrain import Terrain

PathKind = Literal["straight", "crab", "turning", "spinning"]
PATH_KINDS: tuple[str, ...] = ("straight", "crab", "turning", "spinning")


# --------------------------------------------------------------------------- configuration


@dataclass(frozen=True)
class PathConfig:
    """Trunk path (TOML table ``[path]``).

    ``straight``: along the trunk's heading (its y axis). ``crab``: at ``crab_angle_deg`` from
    the heading, positive towards the robot's right (+x of L0), heading fixed. ``turning``: the
    trunk centre on a circle of radius ``|turning_radius|`` [m], positive = turning left
    (counter-clockwise seen from above), heading tangent to the circle. ``spinning``: in place,
    yaw rate = speed / (horizontal distance of the farthest nominal foot from P0), so the feet
    move at most ``speed``; ``clockwise`` sets the sense.
    """

    kind: PathKind = "straight"
    crab_angle_deg: float = 0.0
    turning_radius: float | None = None
    clockwise: bool = False

    def __post_init__(self) -> None:
        require(self.kind in PATH_KINDS, "kind", self.kind, "one of " + ", ".join(PATH_KINDS))
        require(abs(self.crab_angle_deg) <= 90.0, "crab_angle_deg", self.crab_angle_deg,
                "an angle in [-90, 90] deg")
        if self.kind != "crab":
            require(self.crab_angle_deg == 0.0, "crab_angle_deg", self.crab_angle_deg,
                    "0 unless kind = 'crab'")
        if self.kind == "turning":
            require(self.turning_radius is not None and abs(self.turning_radius) >= 0.05,
                    "turning_radius", self.turning_radius, "a signed radius [m] with |R| >= 0.05 m")
        else:
            require(self.turning_radius is None, "turning_radius", self.turning_radius,
                    "unset unless kind = 'turning'")
        if self.kind != "spinning":
            require(not self.clockwise, "clockwise", self.clockwise, "false unless kind = 'spinning'")


@dataclass(frozen=True)
class SwingConfig:
    """Swing-foot trajectory (TOML table ``[swing]``), lengths in metres.

    ``height``: apex above the lift-off point, the paper's ``H_m + delta_h`` (Case I: 0.072);
    ``clearance``: ``delta_h``, the least height of the apex above the highest terrain on the
    swing path and above the foothold; the apex is the larger of the two rules.
    ``landing_height``: the paper's ``h'`` (foothold above the lift-off point, Case I: h_s) --
    informative: the planner puts footholds on the terrain and reports the landing heights it
    gets (a warning is logged when they differ from this value by more than ``clearance``).
    ``touchdown_speed`` [m/s]: speed of the foot along the terrain normal, into the ground, at
    touchdown (makes the contact layer's impact). Fractions of the swing time: ``rise``,
    ``descent`` (vertical cubic steps) and the horizontal ``transfer_start .. transfer_end``.
    """

    height: float = 0.05
    clearance: float = 0.02
    landing_height: float | None = None
    touchdown_speed: float = 0.05
    rise: float = 0.25
    descent: float = 0.25
    transfer_start: float = 0.15
    transfer_end: float = 0.85

    def __post_init__(self) -> None:
        require(self.height > 0.0, "height", self.height, "a positive swing height [m]")
        require(self.clearance >= 0.0, "clearance", self.clearance, "a non-negative clearance [m]")
        require(self.touchdown_speed >= 0.0, "touchdown_speed", self.touchdown_speed,
                "a non-negative speed [m/s]")
        require(0.0 < self.rise <= 0.5, "rise", self.rise, "a fraction in (0, 0.5]")
        require(0.0 < self.descent <= 0.5, "descent", self.descent, "a fraction in (0, 0.5]")
        require(0.0 <= self.transfer_start < self.rise, "transfer_start", self.transfer_start,
                f"a fraction in [0, rise = {self.rise})")
        require(1.0 - self.descent < self.transfer_end <= 1.0, "transfer_end", self.transfer_end,
                f"a fraction in (1 - descent = {1.0 - self.descent}, 1]")


@dataclass(frozen=True)
class SlipConfig:
    """Support-foot slip (TOML table ``[slip]``, assumption 4 of the paper).

    ``speed`` [m/s] peak slip speed (Case I: 0.001); ``angle_deg`` direction in the terrain
    plane from the terrain frame's x axis towards its y axis (Case I: 45);
    ``max_displacement`` [m] per support phase (<= 2 mm); ``ramp_fraction`` of the support
    phase over which the slip speed rises (and, at the end, falls) by a cubic step.
    """

    speed: float = 0.0
    angle_deg: float = 0.0
    max_displacement: float = 0.002
    ramp_fraction: float = 0.25

    def __post_init__(self) -> None:
        require(0.0 <= self.speed <= 0.05, "speed", self.speed, "a slip speed in [0, 0.05] m/s")
        require(0.0 <= self.max_displacement <= 0.002, "max_displacement", self.max_displacement,
                "a displacement in [0, 0.002] m (assumption 4: slip up to 2 mm)")
        require(0.0 < self.ramp_fraction <= 0.5, "ramp_fraction", self.ramp_fraction,
                "a fraction in (0, 0.5]")


# --------------------------------------------------------------------------- cubic steps


#: The paper's cubic step and its integral: THE smooth step of :mod:`hexapod_pin.smooth`.
cubic_step = smooth_step
cubic_step_integral = smooth_step_integral


# --------------------------------------------------------------------------- time warp


class GaitClock(NamedTuple):
    """Trunk clock ``tau`` [s], its rate ``sigma`` [-] and ``sigma_dot`` [1/s] at times t."""

    tau: np.ndarray
    sigma: np.ndarray
    sigma_dot: np.ndarray


@dataclass(frozen=True)
class TimeWarp:
    """Start-up / slow-down of the trunk.

    Speed factor ``sigma(t)``: a cubic step from 0 to 1 over ``[0, startup_time]`` and from 1
    back to 0 over ``[t_stop - stop_time, t_stop]``. Trunk clock ``tau(t) = int_0^t sigma`` runs
    from 0 to ``tau_end``; the trunk stops at ``t_stop = tau_end + (startup_time + stop_time) / 2``.
    After ``t_stop`` the clock keeps running at rate 1 (:meth:`real_time`) only so that feet in
    swing when the trunk stops can finish their swing.
    """

    startup_time: float
    stop_time: float
    tau_end: float

    def __post_init__(self) -> None:
        require(self.startup_time >= 0.0, "startup_time", self.startup_time, "a non-negative time [s]")
        require(self.stop_time >= 0.0, "stop_time", self.stop_time, "a non-negative time [s]")
        require(0.5 * (self.startup_time + self.stop_time) <= self.tau_end + 1e-12, "startup_time",
                self.startup_time, f"(startup_time + stop_time) / 2 <= walking clock {self.tau_end:.4g} s")

    @property
    def t_stop(self) -> float:
        return self.tau_end + 0.5 * (self.startup_time + self.stop_time)

    def clock(self, t: np.ndarray) -> GaitClock:
        """Trunk clock, its rate and the rate's derivative at times ``t`` [s]."""
        t = np.asarray(t, dtype=float)
        tu, td, stop = self.startup_time, self.stop_time, self.t_stop
        tau = np.clip(t - 0.5 * tu, 0.0, self.tau_end)
        sigma = ((t >= 0.0) & (t <= stop)).astype(float)
        sigma_dot = np.zeros_like(t)
        if tu > 0.0:
            up = t < tu
            w = np.clip(t / tu, 0.0, 1.0)
            s, ds, _ = smooth_step(w)
            tau = np.where(up, tu * smooth_step_integral(w), tau)
            sigma = np.where(up, s, sigma)
            sigma_dot = np.where(up, ds / tu, sigma_dot)
        if td > 0.0:
            dn = t > stop - td
            w = np.clip((stop - t) / td, 0.0, 1.0)
            s, ds, _ = smooth_step(w)
            tau = np.where(dn, self.tau_end - td * smooth_step_integral(w), tau)
            sigma = np.where(dn, s, sigma)
            sigma_dot = np.where(dn, -ds / td, sigma_dot)
        return GaitClock(np.clip(tau, 0.0, self.tau_end), sigma, sigma_dot)

    def real_time(self, tau: np.ndarray) -> np.ndarray:
        """Inverse of :meth:`clock`: the time t [s] at which the trunk clock reads ``tau``;
        ``tau > tau_end`` maps to ``t_stop + (tau - tau_end)``."""
        tau = np.asarray(tau, dtype=float)
        tu, td = self.startup_time, self.stop_time
        out = np.where(tau > self.tau_end, self.t_stop + (tau - self.tau_end), tau + 0.5 * tu)
        if tu > 0.0:
            head = tau < 0.5 * tu
            out = np.where(head, tu * _inverse_step_integral(np.clip(tau, 0.0, None) / tu), out)
        if td > 0.0:
            tail = (tau > self.tau_end - 0.5 * td) & (tau <= self.tau_end)
            w = _inverse_step_integral(np.clip(self.tau_end - tau, 0.0, None) / td)
            out = np.where(tail, self.t_stop - td * w, out)
        return np.maximum(out, 0.0)


def inverse_step_integral(goal: np.ndarray) -> np.ndarray:
    """``w`` in [0, 1] with ``w^3 - w^4 / 2 = goal`` (goal clipped to [0, 1/2]), in closed form.

    ``w^4 - 2 w^3 + c = 0`` (``c = 2 goal``) with ``w = u + 1/2`` is the depressed quartic
    ``u^4 - 3/2 u^2 - u + c - 3/16 = 0``; Ferrari's resolvent reduces to ``n^3 - c n - c/2 = 0``
    (``m = n + 1/2``), whose one real root is Cardano's ``n = a + c / (3 a)``,
    ``a = cbrt(c/4 + sqrt(c^2/16 - c^3/27))`` (the product form avoids the cancellation of the
    second cube root). The root in [0, 1] is ``u = (s - sqrt(s^2 - 4 m + 3 + 2 / s)) / 2`` with
    ``s = sqrt(2 m)``. Where ``w`` is small (``goal < 1e-3``) the closed form's absolute rounding
    is a large relative error: there ``w = cbrt(goal / (1 - cbrt(goal) / 2))`` starts instead;
    three Newton steps on ``w^3 - w^4/2`` (slope ``S(w) = 3w^2 - 2w^3``) polish both to rounding.
    """
    goal = np.clip(np.asarray(goal, dtype=float), 0.0, 0.5)
    c = 2.0 * goal
    a = np.cbrt(0.25 * c + np.sqrt(np.maximum(c * c / 16.0 - c**3 / 27.0, 0.0)))
    n = a + np.divide(c, 3.0 * a, out=np.zeros_like(c), where=a > 0.0)
    m = n + 0.5
    s = np.sqrt(2.0 * m)
    w = 0.5 * (s - np.sqrt(np.maximum(s * s - 4.0 * m + 3.0 + 2.0 / s, 0.0))) + 0.5
    small = goal < 1e-3  # w < 0.13: w = cbrt(goal / (1 - w / 2)) is relatively accurate
    w0 = np.cbrt(goal)
    w = np.clip(np.where(small, np.cbrt(goal / (1.0 - 0.5 * w0)), w), 0.0, 1.0)
    for _ in range(3):
        slope = smooth_step(w)[0]
        step = np.divide(smooth_step_integral(w) - goal, slope, out=np.zeros_like(w), where=slope > 0.0)
        w = np.clip(w - step, 0.0, 1.0)
    return w


_inverse_step_integral = inverse_step_integral


# --------------------------------------------------------------------------- trunk


class TrunkState(NamedTuple):
    """Trunk motion in G0 at N samples: position (N,3) [m], rotation A^{G0 L0} (N,3,3),
    velocity (N,3) [m/s], angular velocity (N,3) [rad/s], acceleration (N,3) [m/s^2],
    angular acceleration (N,3) [rad/s^2], Bryant angles (N,3) [rad]."""

    position: np.ndarray
    rotation: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    acceleration: np.ndarray
    angular_acceleration: np.ndarray
    bryant: np.ndarray


def _rx(a: np.ndarray) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    o, z = np.ones_like(a), np.zeros_like(a)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def _ry(b: np.ndarray) -> np.ndarray:
    c, s = np.cos(b), np.sin(b)
    o, z = np.ones_like(b), np.zeros_like(b)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def _rz(g: np.ndarray) -> np.ndarray:
    c, s = np.cos(g), np.sin(g)
    o, z = np.ones_like(g), np.zeros_like(g)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def trend_attitude(gradient: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bryant ``(alpha, beta)`` [rad] making the trunk z axis the trend normal ``(-g, 1)/|.|``."""
    gx, gy = gradient[..., 0], gradient[..., 1]
    return np.arctan(gy), -np.arctan(gx / np.sqrt(1.0 + gy * gy))


_STENCIL_STEP = 1e-4  # [m] for the spatial derivatives of the trend's height and attitude


class TrunkPath:
    """The trunk's pose as a function of its progress ``s`` [m] along a planar path.

    ``xy0`` [m] and ``yaw0`` [rad] start the path; ``body_height`` [m] is the trunk origin's
    height above the terrain trend; ``spin_radius`` [m] converts progress to yaw when spinning.
    """

    def __init__(
        self,
        config: PathConfig,
        terrain: Terrain,
        xy0: np.ndarray,
        yaw0: float,
        body_height: float,
        spin_radius: float = 1.0,
    ) -> None:
        self.config = config
        self.terrain = terrain
        self.xy0 = np.asarray(xy0, dtype=float)
        self.yaw0 = float(yaw0)
        self.body_height = float(body_height)
        self.spin_radius = float(spin_radius)

    # planar path -------------------------------------------------------------------
    def planar(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``xy (N,2)``, ``dxy/ds``, ``d2xy/ds2``, yaw ``psi (N,)`` and ``dpsi/ds`` at progress ``s``."""
        s = np.asarray(s, dtype=float)
        cfg, psi0 = self.config, self.yaw0
        zero = np.zeros_like(s)
        if cfg.kind in ("straight", "crab"):
            c = math.radians(cfg.crab_angle_deg)
            heading = psi0 - c  # crab angle positive towards the trunk's +x (clockwise)
            d = np.array([-math.sin(heading), math.cos(heading)])
            xy = self.xy0 + s[:, None] * d
            return xy, np.broadcast_to(d, xy.shape).copy(), np.zeros_like(xy), zero + psi0, zero
        if cfg.kind == "turning":
            r = float(cfg.turning_radius)  # type: ignore[arg-type]
            psi = psi0 + s / r
            centre = self.xy0 - r * np.array([math.cos(psi0), math.sin(psi0)])
            radial = np.stack([np.cos(psi), np.sin(psi)], -1)
            tangent = np.stack([-np.sin(psi), np.cos(psi)], -1)
            xy = centre + r * radial
            return xy, tangent, -radial / r, psi, zero + 1.0 / r
        sign = -1.0 if cfg.clockwise else 1.0
        rate = sign / self.spin_radius
        xy = np.broadcast_to(self.xy0, s.shape + (2,)).copy()
        return xy, np.zeros_like(xy), np.zeros_like(xy), psi0 + rate * s, zero + rate

    def direction(self, s: np.ndarray) -> np.ndarray:
        """Horizontal unit direction of the trunk's motion (N,2) (the heading when spinning)."""
        _, dxy, _, psi, _ = self.planar(s)
        heading = np.stack([-np.sin(psi), np.cos(psi)], -1)
        norm = np.linalg.norm(dxy, axis=-1, keepdims=True)
        return np.where(norm > 1e-12, dxy / np.where(norm > 1e-12, norm, 1.0), heading)

    # trend fields ------------------------------------------------------------------
    def _fields(self, xy: np.ndarray) -> np.ndarray:
        h, g = self.terrain.trend(xy)
        alpha, beta = trend_attitude(np.asarray(g, dtype=float))
        return np.stack([np.asarray(h, dtype=float), alpha, beta], axis=-1)

    def _field_derivatives(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Values (N,3), gradients (N,3,2) and Hessians (N,3,2,2) of (H, alpha, beta) at xy."""
        d = _STENCIL_STEP
        ex, ey = np.array([d, 0.0]), np.array([0.0, d])
        # the nine stencil points in one evaluation of the fields (the same values, one set of numpy calls)
        stencil = np.stack([xy, xy + ex, xy - ex, xy + ey, xy - ey, xy + ex + ey, xy + ex - ey, xy - ex + ey,
                            xy - ex - ey])
        h, g = self.terrain.trend(stencil)
        alpha, beta = trend_attitude(np.asarray(g, dtype=float))
        f0, fxp, fxm, fyp, fym, fpp, fpm, fmp, fmm = np.stack([np.asarray(h, dtype=float), alpha, beta], axis=-1)
        grad = np.stack([(fxp - fxm) / (2 * d), (fyp - fym) / (2 * d)], axis=-1)
        hxx = (fxp - 2 * f0 + fxm) / d**2
        hyy = (fyp - 2 * f0 + fym) / d**2
        hxy = (fpp - fpm - fmp + fmm) / (4 * d * d)
        hess = np.stack([np.stack([hxx, hxy], -1), np.stack([hxy, hyy], -1)], -2)
        grad[:, 0, :] = np.asarray(g[0], dtype=float)  # exact analytic height gradient where available
        return f0, grad, hess

    # pose ---------------------------------------------------------------------------
    def pose(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Trunk position (N,3) [m] and rotation A^{G0 L0} (N,3,3) at progress ``s``."""
        s = np.atleast_1d(np.asarray(s, dtype=float))
        xy, _, _, psi, _ = self.planar(s)
        f = self._fields(xy)
        pos = np.concatenate([xy, (f[:, 0] + self.body_height)[:, None]], axis=-1)
        rot = _rx(f[:, 1]) @ _ry(f[:, 2]) @ _rz(psi)
        return pos, rot

    def state(self, s: np.ndarray, s_dot: np.ndarray, s_ddot: np.ndarray) -> TrunkState:
        """Trunk state for progress ``s`` [m], its rate [m/s] and acceleration [m/s^2] (N,)."""
        s = np.asarray(s, dtype=float)
        sd = np.asarray(s_dot, dtype=float)
        sdd = np.asarray(s_ddot, dtype=float)
        xy, dxy, ddxy, psi, dpsi = self.planar(s)
        xy_dot = dxy * sd[:, None]
        xy_ddot = ddxy * (sd * sd)[:, None] + dxy * sdd[:, None]
        f, grad, hess = self._field_derivatives(xy)
        vx, vy = xy_dot[:, 0:1], xy_dot[:, 1:2]  # (N, 1): along the fields' axis
        f_dot = grad[..., 0] * vx + grad[..., 1] * vy
        f_ddot = (hess[..., 0, 0] * (vx * vx) + 2.0 * hess[..., 0, 1] * (vx * vy) + hess[..., 1, 1] * (vy * vy)
                  + grad[..., 0] * xy_ddot[:, 0:1] + grad[..., 1] * xy_ddot[:, 1:2])
        position = np.concatenate([xy, (f[:, 0] + self.body_height)[:, None]], axis=-1)
        velocity = np.concatenate([xy_dot, f_dot[:, :1]], axis=-1)
        acceleration = np.concatenate([xy_ddot, f_ddot[:, :1]], axis=-1)
        alpha, beta = f[:, 1], f[:, 2]
        ad, bd, gd = f_dot[:, 1], f_dot[:, 2], dpsi * sd
        add, bdd, gdd = f_ddot[:, 1], f_ddot[:, 2], dpsi * sdd
        r1 = _rx(alpha)
        r12 = r1 @ _ry(beta)
        rotation = r12 @ _rz(psi)
        a1 = np.zeros_like(position)
        a1[:, 0] = 1.0
        a2 = r1[:, :, 1]
        a3 = r12[:, :, 2]
        omega = a1 * ad[:, None] + a2 * bd[:, None] + a3 * gd[:, None]
        omega_dot = (
            a1 * add[:, None]
            + a2 * bdd[:, None]
            + a3 * gdd[:, None]
            + np.cross(a1 * ad[:, None], a2 * bd[:, None])
            + np.cross(a1 * ad[:, None] + a2 * bd[:, None], a3 * gd[:, None])
        )
        bryant = np.stack([alpha, beta, psi], axis=-1)
        return TrunkState(position, rotation, velocity, omega, acceleration, omega_dot, bryant)


# --------------------------------------------------------------------------- body sway


def sway_harmonic(support_of_phase: np.ndarray, stance_xy: np.ndarray) -> np.ndarray:
    """First Fourier coefficient (complex, one per axis: shape (2,)) over one gait cycle of the
    centroid of the support feet's nominal stance positions.

    ``support_of_phase`` (m, n) bool: support masks at m equally spaced cycle phases
    ``u_j = j / m``; ``stance_xy`` (n, 2) [m] the stance in L0. The centroid of the support feet is
    where the centre of mass is safest; its first harmonic ``c1(u) = 2 Re(C exp(2 pi i u))`` is
    the smooth periodic path towards it (used by :func:`sway_motion`).
    """
    masks = np.asarray(support_of_phase, dtype=float)
    counts = np.maximum(masks.sum(axis=1, keepdims=True), 1.0)
    centroid = masks @ np.asarray(stance_xy, dtype=float) / counts  # (m, 2)
    u = np.arange(masks.shape[0]) / masks.shape[0]
    return np.mean(centroid * np.exp(-2j * np.pi * u)[:, None], axis=0)


def sway_motion(
    coefficient: np.ndarray, amplitude: float, u: np.ndarray, u_dot: np.ndarray, u_ddot: np.ndarray
) -> PointMotion:
    """Body sway in L0 (N, 3) [m, m/s, m/s^2] at cycle phases ``u`` (N,) with rates ``u_dot`` [1/s]
    and ``u_ddot`` [1/s^2]: ``d(u) = amplitude c1(u) / max|c1|`` with ``c1(u) = 2 Re(C e^{2 pi i u})``
    (``coefficient`` C from :func:`sway_harmonic`), so the trunk leans towards the support feet
    by up to ``amplitude`` [m]. Zero when the harmonic vanishes (a symmetric pattern)."""
    c = np.asarray(coefficient, dtype=complex)
    grid = np.exp(2j * np.pi * np.linspace(0.0, 1.0, 721))
    peak = float(np.max(np.linalg.norm(2.0 * np.real(c[None, :] * grid[:, None]), axis=1)))
    n = np.asarray(u).shape[0]
    zero = np.zeros((n, 3))
    if peak <= 1e-12 or amplitude == 0.0:
        return PointMotion(zero, zero.copy(), zero.copy())
    k = amplitude / peak
    e = np.exp(2j * np.pi * np.asarray(u, dtype=float))[:, None]
    w = 2.0 * np.pi
    d = 2.0 * k * np.real(c * e)
    d_u = 2.0 * k * np.real(c * 1j * w * e)
    d_uu = 2.0 * k * np.real(-c * w * w * e)
    ud = np.asarray(u_dot, dtype=float)[:, None]
    udd = np.asarray(u_ddot, dtype=float)[:, None]
    pos, vel, acc = zero.copy(), zero.copy(), zero.copy()
    pos[:, :2] = d
    vel[:, :2] = d_u * ud
    acc[:, :2] = d_uu * ud * ud + d_u * udd
    return PointMotion(pos, vel, acc)


# --------------------------------------------------------------------------- swing and slip


class PointMotion(NamedTuple):
    """Position (N,3) [m], velocity (N,3) [m/s], acceleration (N,3) [m/s^2] in G0."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray


def swing_apex(
    terrain: Terrain, liftoff: np.ndarray, touchdown: np.ndarray, config: SwingConfig
) -> float:
    """Apex height [m] in G0 of a swing from ``liftoff`` to ``touchdown`` (3,) points.

    The larger of ``liftoff_z + height`` (the paper's ``H_m + delta_h`` above the start of the
    swing) and ``clearance`` above both the highest terrain on the straight horizontal path
    and the foothold.
    """
    return float(swing_apexes(terrain, np.asarray(liftoff)[None], np.asarray(touchdown)[None], config)[0])


def swing_apexes(terrain: Terrain, liftoff: np.ndarray, touchdown: np.ndarray, config: SwingConfig) -> np.ndarray:
    """:func:`swing_apex` of m swings at once: ``liftoff``, ``touchdown`` (m,3) [m] -> (m,) [m]."""
    liftoff, touchdown = np.asarray(liftoff, dtype=float), np.asarray(touchdown, dtype=float)
    top = terrain.max_heights_along(liftoff[:, :2], touchdown[:, :2])
    rules = [liftoff[:, 2] + config.height, top + config.clearance, touchdown[:, 2] + config.clearance]
    return np.maximum.reduce(rules)


def swing_motion(
    u: np.ndarray,
    duration: np.ndarray,
    liftoff: np.ndarray,
    touchdown: np.ndarray,
    apex_z: np.ndarray,
    touchdown_velocity: np.ndarray,
    config: SwingConfig,
) -> PointMotion:
    """Swing foot motion at normalised times ``u`` (N,) in [0, 1] of swings lasting ``duration``
    (N,) [s] from ``liftoff`` (N,3) to ``touchdown`` (N,3) [m] via ``apex_z`` (N,) [m], ending
    with ``touchdown_velocity`` (N,3) [m/s]. All in G0; one row per sample."""
    u = np.asarray(u, dtype=float)
    T = np.asarray(duration, dtype=float)
    a, b = config.transfer_start, config.transfer_end
    r, d = config.rise, config.descent
    # horizontal transfer
    sh, dsh, ddsh = smooth_step((u - a) / (b - a))
    dxy = touchdown[:, :2] - liftoff[:, :2]
    k1 = 1.0 / ((b - a) * T)
    xy = liftoff[:, :2] + sh[:, None] * dxy
    vxy = (dsh * k1)[:, None] * dxy
    axy = (ddsh * k1 * k1)[:, None] * dxy
    # vertical: rise, hold, descent
    su, dsu, ddsu = smooth_step(u / r)
    wd = (u - (1.0 - d)) / d
    sd_, dsd, ddsd = smooth_step(wd)
    ku, kd = 1.0 / (r * T), 1.0 / (d * T)
    rise_h = apex_z - liftoff[:, 2]
    fall_h = touchdown[:, 2] - apex_z
    z = liftoff[:, 2] + su * rise_h + sd_ * fall_h
    vz = dsu * ku * rise_h + dsd * kd * fall_h
    az = ddsu * ku * ku * rise_h + ddsd * kd * kd * fall_h
    pos = np.concatenate([xy, z[:, None]], axis=-1)
    vel = np.concatenate([vxy, vz[:, None]], axis=-1)
    acc = np.concatenate([axy, az[:, None]], axis=-1)
    # Hermite touchdown-velocity term on the descent: d T (w^3 - w^2)
    inside = (wd > 0.0) & (wd <= 1.0)
    w = np.clip(wd, 0.0, 1.0)
    w2 = w * w
    h11 = np.where(inside, w2 * w - w2, 0.0)
    dh11 = np.where(inside, 3 * w2 - 2 * w, 0.0)
    ddh11 = np.where(inside, 6 * w - 2, 0.0)
    vt = np.asarray(touchdown_velocity, dtype=float)
    pos = pos + (d * T * h11)[:, None] * vt
    vel = vel + dh11[:, None] * vt
    acc = acc + (ddh11 * kd)[:, None] * vt
    return PointMotion(pos, vel, acc)


def slip_peak_speed(config: SlipConfig, support_duration: np.ndarray) -> np.ndarray:
    """Peak slip speed [m/s] of support phases lasting ``support_duration`` [s]: the configured
    speed, reduced so the displacement ``v T (1 - ramp_fraction)`` stays <= max_displacement."""
    T = np.asarray(support_duration, dtype=float)
    cap = config.max_displacement / np.maximum(T * (1.0 - config.ramp_fraction), 1e-300)
    return np.where(T > 0.0, np.minimum(config.speed, cap), 0.0)


def slip_motion(
    u: np.ndarray, duration: np.ndarray, peak_velocity: np.ndarray, ramp_fraction: float
) -> PointMotion:
    """Slip displacement/velocity/acceleration (N,3) in G0 from the foothold at normalised
    support time ``u`` (N,) of phases lasting ``duration`` (N,) [s], peak slip velocity
    ``peak_velocity`` (N,3) [m/s] (direction in the terrain plane)."""
    u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
    T = np.asarray(duration, dtype=float)
    r = ramp_fraction
    s_up, d_up, _ = smooth_step(u / r)
    s_dn, d_dn, _ = smooth_step((1.0 - u) / r)
    rising = u < r
    falling = u > 1.0 - r
    shape = np.where(rising, s_up, np.where(falling, s_dn, 1.0))
    shape_dot = np.where(rising, d_up / r, np.where(falling, -d_dn / r, 0.0))
    total = 1.0 - r
    integral = np.where(
        rising,
        r * smooth_step_integral(u / r),
        np.where(falling, total - r * smooth_step_integral((1.0 - u) / r), 0.5 * r + (u - r)),
    )
    safe_t = np.where(T > 0.0, T, 1.0)
    v = np.asarray(peak_velocity, dtype=float)
    disp = (integral * T)[:, None] * v
    vel = shape[:, None] * v
    acc = (shape_dot / safe_t)[:, None] * v
    return PointMotion(disp, vel, acc)


__all__ = [
    "PATH_KINDS",
    "GaitClock",
    "PathConfig",
    "PointMotion",
    "SlipConfig",
    "SwingConfig",
    "TimeWarp",
    "TrunkPath",
    "TrunkState",
    "cubic_step",
    "cubic_step_integral",
    "inverse_step_integral",
    "slip_motion",
    "slip_peak_speed",
    "sway_harmonic",
    "sway_motion",
    "swing_apex",
    "swing_apexes",
    "swing_motion",
    "trend_attitude",
]

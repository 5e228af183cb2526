"""The coupled landing of k feet on the Hunt-Crossley law: THE impact integrator.

Equations (the landing feet's normal penetrations ``x`` (k,) [m], rates ``v = x'`` [m/s])::

    x'' = W (F_static - F(x, x')),      x(0) = 0,  x'(0) = v0,

with ``W`` (k, k) the inverse effective mass at the feet [1/kg] (one foot of a point mass m:
``W = 1/m``), ``F_static`` (k,) the constant loads pressing the feet in [N] (a point mass's
weight) and ``F`` the contact layer's law (:func:`hexapod_pin.contact.normal.hunt_crossley`,
elementwise, with its Jacobian).

Integrator: the 3-stage Radau IIA collocation method (order 5, L-stable; Hairer & Wanner,
*Solving ODEs II*, IV.8) written for this small system: the 3 stages of all k feet are one
vectorised call of the law, the simplified Newton iteration uses the exact Jacobian at the
step's start and one dense inverse of the 6k x 6k stage matrix per step, the embedded
error estimate is Hairer's (filtered by ``(gamma0/h - J)^-1``) and the step size follows
it. Each step keeps its collocation polynomial (cubic dense output), so forces, peaks and
half-maximum crossings are read between the step ends.

Momentum is exact in the scheme: Radau IIA preserves linear invariants, so the impulse the
feet carry beyond their static loads, ``int (F - F_static) dt``, is ``W^-1 (v0 - v(T))``
to rounding (:attr:`LandingSolution.excess_impulse`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hexapod_pin.contact.normal import ContactLaw, NormalForce, hunt_crossley, hunt_crossley_force
from hexapod_pin.errors import SolverError

__all__ = ["LandingSolution", "integrate_landing", "integrate_landings"]

_S6 = math.sqrt(6.0)
_NODES = np.array([(4.0 - _S6) / 10.0, (4.0 + _S6) / 10.0, 1.0])
_A = np.array([
    [(88.0 - 7.0 * _S6) / 360.0, (296.0 - 169.0 * _S6) / 1800.0, (-2.0 + 3.0 * _S6) / 225.0],
    [(296.0 + 169.0 * _S6) / 1800.0, (88.0 + 7.0 * _S6) / 360.0, (-2.0 - 3.0 * _S6) / 225.0],
    [(16.0 - _S6) / 36.0, (16.0 + _S6) / 36.0, 1.0 / 9.0],
])
_ERROR_WEIGHTS = np.array([-13.0 - 7.0 * _S6, -13.0 + 7.0 * _S6, -1.0]) / 3.0
_GAMMA = 3.0 + 3.0 ** (2.0 / 3.0) - 3.0 ** (1.0 / 3.0)  # the real eigenvalue of A^-1
# collocation polynomial: y(t0 + s h) = y0 + Z^T P [s, s^2, s^3]
_DENSE = np.array([
    [13.0 / 3.0 + 7.0 * _S6 / 3.0, -23.0 / 3.0 - 22.0 * _S6 / 3.0, 10.0 / 3.0 + 5.0 * _S6],
    [13.0 / 3.0 - 7.0 * _S6 / 3.0, -23.0 / 3.0 + 22.0 * _S6 / 3.0, 10.0 / 3.0 - 5.0 * _S6],
    [1.0 / 3.0, -8.0 / 3.0, 10.0 / 3.0],
])
_POWERS = np.arange(1.0, 4.0)  # the collocation polynomial's powers of s
_NEWTON_MAX = 7
_MIN_FACTOR, _MAX_FACTOR, _SAFETY = 0.2, 8.0, 0.9
_MAX_STEPS = 10_000
_EPS = float(np.finfo(float).eps)


class LandingSolution(NamedTuple):
    """The integrated landing (k feet, m accepted steps; SI units, normal direction into the ground).

    ``time`` (m + 1,) step ends from 0 [s]; ``penetration``, ``penetration_rate``, ``force``
    (m + 1, k) [m, m/s, N] there; ``dense`` (m, 2k, 3) the steps' collocation polynomials
    (:meth:`state_at`); ``inverse_mass`` W (k, k) [1/kg], ``static_loads`` (k,) [N],
    ``touchdown_speeds`` (k,) [m/s]; ``contact`` the law.
    """

    time: np.ndarray
    penetration: np.ndarray
    penetration_rate: np.ndarray
    force: np.ndarray
    dense: np.ndarray
    inverse_mass: np.ndarray
    static_loads: np.ndarray
    touchdown_speeds: np.ndarray
    contact: ContactLaw

    def state_at(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(penetration, rate), each (len(times), k), from the collocation polynomials."""
        t = np.clip(np.asarray(times, dtype=float), 0.0, self.time[-1])
        step = np.clip(np.searchsorted(self.time, t, side="right") - 1, 0, len(self.dense) - 1)
        t0 = self.time[step]
        s = ((t - t0) / (self.time[step + 1] - t0))[:, None]
        powers = np.concatenate([s, s * s, s * s * s], axis=1)  # (n, 3)
        y0 = np.concatenate([self.penetration[step], self.penetration_rate[step]], axis=1)
        y = y0 + np.einsum("nij,nj->ni", self.dense[step], powers)
        k = self.penetration.shape[1]
        return y[:, :k], y[:, k:]

    def force_at(self, times: np.ndarray) -> np.ndarray:
        """Normal forces (len(times), k) [N] of the law along the dense solution."""
        x, v = self.state_at(times)
        return hunt_crossley_force(x, v, self.contact)

    @property
    def excess_impulse(self) -> np.ndarray:
        """``int_0^T (F - F_static) dt`` (k,) [N s] = ``W^-1 (v0 - v(T))`` (exact in the scheme)."""
        return np.linalg.solve(self.inverse_mass, self.touchdown_speeds - self.penetration_rate[-1])


class _Rhs:
    """f(y) = (v, W (F_static - F(x, v))) and its Jacobian for E events' states y = (x, v), (E, m, 2k)."""

    def __init__(self, inverse_mass: np.ndarray, static: np.ndarray, contact: ContactLaw) -> None:
        self.w = inverse_mass  # (E, k, k)
        self.w_t = np.ascontiguousarray(inverse_mass.transpose(0, 2, 1))
        self.static = static[:, None, :]  # (E, 1, k)
        self.contact = contact
        self.k = static.shape[1]
        self.jac = np.zeros((static.shape[0], 2 * self.k, 2 * self.k))
        self.jac[:, : self.k, self.k :] = np.eye(self.k)

    def __call__(self, y: np.ndarray) -> np.ndarray:
        """f(y) for y (E, m, 2k) (the law's force only: the Newton iterations)."""
        k = self.k
        return self._f(y, hunt_crossley_force(y[..., :k], y[..., k:], self.contact))

    def with_law(self, y: np.ndarray) -> tuple[np.ndarray, NormalForce]:
        """(f(y), the law with its Jacobian at y) for y (E, m, 2k)."""
        k = self.k
        law = hunt_crossley(y[..., :k], y[..., k:], self.contact)
        return self._f(y, law.force), law

    def _f(self, y: np.ndarray, force: np.ndarray) -> np.ndarray:
        f = np.empty_like(y)
        f[..., : self.k] = y[..., self.k :]
        np.matmul(self.static - force, self.w_t, out=f[..., self.k :])
        return f

    def jacobian(self, law: NormalForce) -> np.ndarray:
        """df/dy (E, 2k, 2k) from the law at one state per event ((E, 1, k) arrays)."""
        k = self.k
        jac = self.jac.copy()
        jac[:, k:, :k] = self.w * -law.d_penetration
        jac[:, k:, k:] = self.w * -law.d_rate
        return jac


def _rms(values: np.ndarray) -> float:
    """The largest over events (leading axis) of the root mean square of the rest."""
    flat = values.reshape(values.shape[0], -1)
    if flat.shape[0] == 1:  # one event: a dot product (no reduction over events)
        return math.sqrt(float(np.dot(flat[0], flat[0])) / flat.shape[1])
    return math.sqrt(float((flat * flat).sum(axis=1).max()) / flat.shape[1])


class _Newton(NamedTuple):
    """The stage increments Z (E, 3, 2k) of a converged step (None if it did not converge) and the
    contraction rate to carry to the next step's first iteration."""

    z: np.ndarray | None
    rate: float


def _newton(rhs: _Rhs, y: np.ndarray, h: float, z0: np.ndarray, inverse: np.ndarray,
            scale: np.ndarray, tol: float, rate: float) -> _Newton:
    """Simplified Newton iteration of one Radau IIA step. Stops when the estimated distance to the
    solution, ``rate / (1 - rate) |dz|``, is below ``tol``; the first iteration uses the ``rate`` the
    last step ended with (Hairer & Wanner IV.8, RADAU5's ``FACCON``)."""
    z = z0
    h_a = h * _A
    norm_old = None
    shape = (z.shape[0], -1, 1)
    for _ in range(_NEWTON_MAX):
        f = rhs(y + z)
        dz = (inverse @ (h_a @ f - z).reshape(shape)).reshape(z.shape)
        z = z + dz
        norm = _rms(dz / scale)
        if not math.isfinite(norm):
            return _Newton(None, rate)
        if norm_old is not None:
            rate = norm / norm_old
            if rate >= 1.0:
                return _Newton(None, rate)
        if norm == 0.0 or (rate < 1.0 and rate / (1.0 - rate) * norm < tol):
            return _Newton(z, rate)
        norm_old = norm
    return _Newton(None, rate)


def integrate_landing(
    inverse_mass: np.ndarray,
    touchdown_speeds: np.ndarray,
    static_loads: np.ndarray,
    contact: ContactLaw,
    horizon: float,
    *,
    rtol: float = 1e-4,
    atol_penetration: float | None = None,
    atol_rate: float | None = None,
    separation: float | None = None,
) -> LandingSolution:
    """Integrate the landing (module docstring) from touchdown to ``horizon`` [s].

    Tolerances: relative ``rtol`` on the state, absolute ``atol_penetration`` [m] (default
    ``rtol`` times the law's penetration depth) and ``atol_rate`` [m/s] (default ``rtol``
    times the largest touchdown speed); ``separation`` as :func:`integrate_landings`. Raises
    :class:`SolverError` if the step size collapses.
    """
    w = np.atleast_2d(np.asarray(inverse_mass, dtype=float))
    return integrate_landings(w[None], np.atleast_1d(np.asarray(touchdown_speeds, dtype=float))[None],
                              np.atleast_1d(np.asarray(static_loads, dtype=float))[None], contact, horizon,
                              rtol=rtol, atol_penetration=atol_penetration, atol_rate=atol_rate,
                              separation=separation)[0]


def integrate_landings(
    inverse_masses: np.ndarray,
    touchdown_speeds: np.ndarray,
    static_loads: np.ndarray,
    contact: ContactLaw,
    horizon: float,
    *,
    rtol: float = 1e-4,
    atol_penetration: float | None = None,
    atol_rate: float | None = None,
    separation: float | None = None,
) -> list[LandingSolution]:
    """E independent landings of k feet each, integrated together on common steps (the step size
    follows the worst event's error, so each is at least as accurate as alone): one vectorised call
    of the law per Newton iteration for all of them. ``inverse_masses`` (E, k, k), ``touchdown_speeds``
    and ``static_loads`` (E, k); the rest as :func:`integrate_landing` (``atol_rate`` defaults to
    ``rtol`` times each event's largest touchdown speed). ``separation`` [m]: end early, at the instant
    every foot of every event is that far out of the ground again (a rebound), found on the
    collocation polynomial."""
    w = np.asarray(inverse_masses, dtype=float)
    v0 = np.asarray(touchdown_speeds, dtype=float)
    static = np.asarray(static_loads, dtype=float)
    n_events, k = v0.shape
    atol_x = rtol * contact.penetration_depth if atol_penetration is None else atol_penetration
    v_scale = np.maximum(np.abs(v0).max(axis=1), 1e-12)
    atol_v = rtol * v_scale if atol_rate is None else np.full(n_events, atol_rate)
    atol = np.concatenate([np.full((n_events, k), atol_x), np.repeat(atol_v[:, None], k, axis=1)], axis=1)
    newton_tol = max(10.0 * np.finfo(float).eps / rtol, min(0.03, math.sqrt(rtol)))
    # first step: a twentieth of the time the fastest foot takes through the damping ramp
    h = min(0.05 * contact.penetration_depth / float(v_scale.max()), horizon)
    steps = _Steps(np.concatenate([np.zeros((n_events, k)), v0], axis=1), _Rhs(w, static, contact))
    while steps.t < horizon:
        if len(steps.times) > _MAX_STEPS or h < 1e-14 * max(horizon, 1.0):
            raise SolverError(f"landing integration: step size collapsed at t = {steps.t:.3g} s")
        h = steps.advance(min(h, horizon - steps.t), rtol, atol, newton_tol)
        if separation is not None and np.all(steps.y[:, :k] < -separation):
            steps.end_at_separation(separation)
            break
    return steps.solutions(w, static, v0, contact)


def _filtered(filt: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """Hairer's error estimate ``(gamma0/h - J)^-1 rows`` per event: ``filt`` (E, 2k, 2k), ``rows`` (E, 1, 2k)."""
    return np.linalg.solve(filt, rows.transpose(0, 2, 1)).transpose(0, 2, 1)


class _Steps:
    """The accepted steps so far and the state at the last one, for E events ((E, 2k) states)."""

    def __init__(self, y0: np.ndarray, rhs: _Rhs) -> None:
        self.rhs = rhs
        self.t, self.y = 0.0, y0
        self.f, law = rhs.with_law(y0[:, None, :])
        self.jac = rhs.jacobian(law)
        self.times, self.states = [0.0], [y0]
        self.rate = 1.0  # Newton contraction carried between steps (1: none known)
        self.dense: list[np.ndarray] = []
        self.h_old: float | None = None
        self.err_old: float | None = None
        n = y0.shape[1]
        self.eye_n, self.eye_3n = np.eye(n), np.eye(3 * n)

    def _predict(self, h: float) -> np.ndarray:
        """Stage guesses (E, 3, 2k) from the last step's collocation polynomial, extrapolated."""
        if not self.dense:
            return np.zeros((self.y.shape[0], 3, self.y.shape[1]))
        s = 1.0 + (h / (self.times[-1] - self.times[-2])) * _NODES
        powers = s[:, None] ** _POWERS  # (3 stages, 3 powers): s, s^2, s^3
        return (self.states[-2] - self.y)[:, None, :] + powers @ self.dense[-1].transpose(0, 2, 1)

    def _stage_matrix_inverse(self, h: float) -> np.ndarray:
        """(I - h A (x) J)^-1 per event, (E, 6k, 6k)."""
        n_events, n = self.y.shape
        block = (h * _A)[None, :, None, :, None] * self.jac[:, None, :, None, :]
        return np.linalg.inv(self.eye_3n - block.reshape(n_events, 3 * n, 3 * n))

    def advance(self, h: float, rtol: float, atol: np.ndarray, newton_tol: float) -> float:
        """Try steps from the current state until one is accepted; return the next step size."""
        rejected = False
        y = self.y[:, None, :]
        while True:
            scale = (atol + rtol * np.abs(self.y))[:, None, :]
            z, rate = _newton(self.rhs, y, h, self._predict(h), self._stage_matrix_inverse(h), scale, newton_tol,
                              self.rate)
            if z is None:
                h *= 0.5
                rejected = True
                self.rate = 1.0
                continue
            self.rate = max(rate, _EPS) ** 0.8  # RADAU5's FACCON: a little more cautious than the last rate
            y_new = self.y + z[:, -1]
            filt = (_GAMMA / h) * self.eye_n - self.jac
            ze = ((_ERROR_WEIGHTS / h) @ z)[:, None, :]  # (E, 1, 2k)
            error = _filtered(filt, self.f + ze)
            scale = (atol + rtol * np.maximum(np.abs(self.y), np.abs(y_new)))[:, None, :]
            err = _rms(error / scale)
            if rejected and err > 1.0:
                error = _filtered(filt, self.rhs(y + error) + ze)
                err = _rms(error / scale)
            factor = self._factor(h, err)
            if err <= 1.0:
                break
            h *= max(_MIN_FACTOR, factor)
            rejected = True
        self._accept(h, z, y_new, err)
        return h * min(_MAX_FACTOR, factor)

    def _factor(self, h: float, err: float) -> float:
        """Gustafsson's predictive step-size factor (Hairer & Wanner IV.8, eq. 8.25)."""
        if err == 0.0:
            return _MAX_FACTOR
        multiplier = 1.0
        if self.err_old is not None and self.h_old is not None:
            multiplier = min(1.0, h / self.h_old * (self.err_old / err) ** 0.25)
        return _SAFETY * multiplier * err**-0.25

    def _accept(self, h: float, z: np.ndarray, y_new: np.ndarray, err: float) -> None:
        self.dense.append(z.transpose(0, 2, 1) @ _DENSE)  # (E, 2k, 3)
        self.h_old, self.err_old = h, max(err, 1e-10)
        self.t += h
        self.y = y_new
        self.f, law = self.rhs.with_law(y_new[:, None, :])
        self.jac = self.rhs.jacobian(law)
        self.times.append(self.t)
        self.states.append(y_new)

    def end_at_separation(self, separation: float) -> None:
        """Shorten the last step to the instant the last foot reaches ``-separation`` (bisection on the
        step's collocation polynomial, to a 1e-12 fraction of the step)."""
        k = self.y.shape[1] // 2
        y_old, q = self.states[-2], self.dense[-1]

        def deepest(fraction: float) -> float:
            return float((y_old[:, :k] + q[:, :k] @ (fraction ** np.arange(1, 4))).max())

        lo, hi = 0.0, 1.0
        while hi - lo > 1e-12:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if deepest(mid) >= -separation else (lo, mid)
        powers = hi ** np.arange(1, 4)
        self.y = y_old + q @ powers
        self.states[-1] = self.y
        self.dense[-1] = q * powers  # the same polynomial, re-parametrised on the shortened step
        self.t = self.times[-2] + hi * (self.times[-1] - self.times[-2])
        self.times[-1] = self.t

    def solutions(
        self, w: np.ndarray, static: np.ndarray, v0: np.ndarray, contact: ContactLaw
    ) -> list[LandingSolution]:
        k = v0.shape[1]
        time = np.array(self.times)
        states = np.array(self.states)  # (m + 1, E, 2k)
        dense = np.array(self.dense)  # (m, E, 2k, 3)
        force = hunt_crossley(states[..., :k], states[..., k:], contact).force
        return [
            LandingSolution(time=time, penetration=states[:, e, :k], penetration_rate=states[:, e, k:],
                            force=force[:, e], dense=dense[:, e], inverse_mass=w[e], static_loads=static[e],
                            touchdown_speeds=v0[e], contact=contact)
            for e in range(v0.shape[0])
        ]

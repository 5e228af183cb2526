"""The coupled landing of k feet on the Hunt-Crossley law: THE impact integrator.

Equations (the landing feet's normal penetrations ``x`` (k,) [m], rates ``v = x'`` [m/s])::

    x'' = W (F_static - F(x, x')),      x(0) = 0,  x'(0) = v0,

with ``W`` (k, k) the inverse effective mass at the feet [1/kg] (one foot of a point mass m:
``W = 1/m``), ``F_static`` (k,) the constant loads pressing the feet in [N] (a point mass's
weight) and ``F`` the contact layer's law (:func:`hexapod_pin.contact.normal.hunt_crossley`,
elementwise, with its Jacobian).

Integrator: the 3-stage Radau IIA collocation method (order 5, L-stable; Hairer & Wanner,
*Solving ODEs II*, IV.8) written for this small system, compiled
(:mod:`hexapod_pin.contact.landing_kernel`, numba): the simplified Newton iteration uses the
exact Jacobian at the step's start and one LU factorisation of the 6k x 6k stage matrix per step
size, the embedded error estimate is Hairer's (filtered by ``(gamma0/h - J)^-1``) and the step
size follows it. Each step keeps its collocation polynomial (cubic dense output), so forces,
peaks and half-maximum crossings are read between the step ends. Several landings are one call
(:func:`integrate_landings`), each on its own steps: a landing's result is the same alone or
with others.

Momentum is exact in the scheme: Radau IIA preserves linear invariants, so the impulse the
feet carry beyond their static loads, ``int (F - F_static) dt``, is ``W^-1 (v0 - v(T))``
to rounding (:attr:`LandingSolution.excess_impulse`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from hexapod_pin.contact.normal import ContactLaw, check_contact_law, hunt_crossley, hunt_crossley_force
from hexapod_pin.errors import ParameterError, SolverError

__all__ = ["LandingFigures", "LandingSolution", "integrate_landing", "integrate_landings"]


class LandingFigures(NamedTuple):
    """The spike of the force beyond the static load, ``F - F_static``, per foot (k,), read in the kernel from
    the collocation polynomials on ``figure_points`` points per step (:func:`integrate_landings`).

    ``peak_forces`` [N] (>= 0) and ``peak_times`` [s], each peak refined on the polynomial (two rounds of 33
    points across the neighbouring samples, to 1/256 of their spacing); ``durations`` [s] the full widths
    at half maximum (linear crossings between the samples); ``end`` [s] the last sample where some foot's
    ``F - F_static`` is at least 1 % of its peak (the end of the spikes).
    """

    peak_forces: np.ndarray
    peak_times: np.ndarray
    durations: np.ndarray
    end: float


class LandingSolution(NamedTuple):
    """The integrated landing (k feet, m accepted steps; SI units, normal direction into the ground).

    ``time`` (m + 1,) step ends from 0 [s]; ``penetration``, ``penetration_rate``, ``force``
    (m + 1, k) [m, m/s, N] there; ``dense`` (m, 2k, 3) the steps' collocation polynomials
    (:meth:`state_at`); ``inverse_mass`` W (k, k) [1/kg], ``static_loads`` (k,) [N],
    ``touchdown_speeds`` (k,) [m/s]; ``contact`` the law; ``figures`` the spike's figures (None unless asked).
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
    figures: LandingFigures | None = None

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
    horizon: float | np.ndarray,
    *,
    rtol: float = 1e-4,
    atol_penetration: float | None = None,
    atol_rate: float | None = None,
    separation: float | None = None,
    figure_points: int = 0,
) -> list[LandingSolution]:
    """E independent landings of k feet each, in one call of the compiled kernel, each on its own steps
    (its result is the one :func:`integrate_landing` gives it alone). ``inverse_masses`` (E, k, k),
    ``touchdown_speeds`` and ``static_loads`` (E, k), ``horizon`` [s] one for all or (E,) one each; the
    rest as :func:`integrate_landing` (``atol_rate`` defaults to ``rtol`` times each event's largest
    touchdown speed). ``separation`` [m]: end a landing early, at the instant all its feet are that far
    out of the ground again (a rebound), found on the collocation polynomial. ``figure_points`` > 0: each
    solution carries its :class:`LandingFigures`, read on that many points per step.

    Raises :class:`ParameterError` for inputs of the wrong shape, not finite or out of range (checked
    before the kernel), :class:`SolverError` if a landing's step size collapses.
    """
    from hexapod_pin.contact import landing_kernel

    inputs = _checked(inverse_masses, touchdown_speeds, static_loads, contact, horizon, rtol, atol_penetration,
                      atol_rate, separation)
    w, v0, static = inputs.inverse_masses, inputs.touchdown_speeds, inputs.static_loads
    if isinstance(figure_points, bool) or not isinstance(figure_points, int | np.integer) or figure_points < 0:
        raise ParameterError("figure_points", figure_points, "a non-negative number of points per step")
    status, reached, offsets, times, states, dense, peaks, peak_times, durations, ends = (
        landing_kernel.integrate_events(w, v0, static, inputs.horizons, inputs.law, inputs.rtol,
                                        inputs.atol_penetration, inputs.atol_rates, inputs.separation,
                                        int(figure_points)))
    for failed in np.flatnonzero(status != landing_kernel.OK):
        why = " (the Newton iteration does not converge)" if status[failed] == landing_kernel.NO_CONVERGENCE else ""
        raise SolverError(f"landing integration: step size collapsed at t = {reached[failed]:.3g} s{why}")
    k = v0.shape[1]
    force = hunt_crossley(states[:, :k], states[:, k:], contact).force
    out = []
    for e in range(v0.shape[0]):
        rows = slice(int(offsets[e]), int(offsets[e + 1]))
        out.append(LandingSolution(time=times[rows], penetration=states[rows, :k], penetration_rate=states[rows, k:],
                                   force=force[rows], dense=dense[int(offsets[e]) : int(offsets[e + 1]) - 1],
                                   inverse_mass=w[e], static_loads=static[e], touchdown_speeds=v0[e],
                                   contact=contact, figures=LandingFigures(peaks[e], peak_times[e], durations[e],
                                                                           float(ends[e])) if figure_points else None))
    return out


class _Inputs(NamedTuple):
    """The kernel's validated inputs (C-contiguous float64 arrays, E landings of k feet)."""

    inverse_masses: np.ndarray  # (E, k, k) [1/kg]
    touchdown_speeds: np.ndarray  # (E, k) [m/s]
    static_loads: np.ndarray  # (E, k) [N]
    horizons: np.ndarray  # (E,) [s]
    law: np.ndarray  # (K, e, C_max, p)
    rtol: float
    atol_penetration: float  # [m]
    atol_rates: np.ndarray  # (E,) [m/s]
    separation: float  # [m], -1: none


def _finite(value: object, name: str, shape: tuple[int, ...] | None, what: str) -> np.ndarray:
    """``value`` as a C-contiguous float64 array of ``shape`` (None: any), every entry finite."""
    try:
        array = np.ascontiguousarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(name, value, what) from None
    if (shape is not None and array.shape != shape) or not np.all(np.isfinite(array)):
        raise ParameterError(name, value, what)
    return array


def _positive(value: float | None, name: str, what: str, default: float, *, zero: bool = False) -> float:
    if value is None:
        return default
    v = float(value)
    if not (math.isfinite(v) and (v >= 0.0 if zero else v > 0.0)):
        raise ParameterError(name, value, what)
    return v


def _checked(inverse_masses: np.ndarray, touchdown_speeds: np.ndarray, static_loads: np.ndarray,
             contact: ContactLaw, horizon: float | np.ndarray, rtol: float, atol_penetration: float | None,
             atol_rate: float | None, separation: float | None) -> _Inputs:
    """The inputs of :func:`integrate_landings` checked and in the kernel's form."""
    check_contact_law(contact)
    w = _finite(inverse_masses, "inverse_masses", None, "finite inverse effective masses (E, k, k) [1/kg]")
    if w.ndim != 3 or w.shape[1] != w.shape[2] or w.shape[0] < 1 or w.shape[1] < 1:
        raise ParameterError("inverse_masses", inverse_masses, "an array (E, k, k), E >= 1 landings of k >= 1 feet")
    n_events, k = w.shape[:2]
    v0 = _finite(touchdown_speeds, "touchdown_speeds", (n_events, k), f"finite speeds ({n_events}, {k}) [m/s]")
    static = _finite(static_loads, "static_loads", (n_events, k), f"finite loads ({n_events}, {k}) [N]")
    horizons = np.ascontiguousarray(np.broadcast_to(
        _finite(horizon, "horizon", None, "finite positive durations [s]"), (n_events,)) if np.ndim(horizon) == 0
        else _finite(horizon, "horizon", (n_events,), f"one duration per landing ({n_events},) [s]"))
    if not np.all(horizons > 0.0):
        raise ParameterError("horizon", horizon, "positive durations [s]")
    rtol = _positive(rtol, "rtol", "a relative tolerance in (0, 1)", math.nan)
    if not rtol < 1.0:
        raise ParameterError("rtol", rtol, "a relative tolerance in (0, 1)")
    atol_x = _positive(atol_penetration, "atol_penetration", "a positive tolerance [m]",
                       rtol * float(contact.penetration_depth))
    v_scale = np.maximum(np.abs(v0).max(axis=1), 1e-12)
    atol_v = (rtol * v_scale if atol_rate is None
              else np.full(n_events, _positive(atol_rate, "atol_rate", "a positive tolerance [m/s]", math.nan)))
    law = np.array([contact.stiffness, contact.exponent, contact.damping_max, contact.penetration_depth], dtype=float)
    sep = _positive(separation, "separation", "a non-negative distance [m]", -1.0, zero=True)
    return _Inputs(w, v0, static, horizons, law, rtol, atol_x, atol_v, sep)

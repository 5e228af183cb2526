"""The compiled Radau IIA integration of landings (numba): the kernel of :mod:`hexapod_pin.contact.landing`.

One landing of k feet (states ``y = (x, v)``, 2k entries, module docstring of
:mod:`hexapod_pin.contact.landing`): the 3-stage Radau IIA collocation method with the law's
force and exact Jacobian written per foot, the simplified Newton iteration on the 6k x 6k stage
system (LU with partial pivoting, factored once per step size), Hairer's filtered error estimate
and Gustafsson's step-size control, each accepted step's collocation polynomial stored. A batch
of landings is a loop over them, each on its own steps (a landing's result does not depend on the
others integrated with it).

Inputs are validated by the caller (:func:`hexapod_pin.contact.landing.integrate_landings`); the
kernel returns a status per landing (:data:`OK`, :data:`STEP_COLLAPSED`, :data:`NO_CONVERGENCE`)
that the caller turns into :class:`hexapod_pin.errors.SolverError`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["NO_CONVERGENCE", "OK", "STEP_COLLAPSED", "integrate_events"]

#: Status of a landing: integrated to its horizon (or to separation).
OK = 0
#: The step size fell below 1e-14 of the horizon (or the step count passed the limit).
STEP_COLLAPSED = 1
#: The Newton iteration did not converge down to the smallest step size.
NO_CONVERGENCE = 2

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
_NEWTON_MAX = 7
_MIN_FACTOR, _MAX_FACTOR, _SAFETY = 0.2, 8.0, 0.9
_MAX_STEPS = 10_000
_EPS = float(np.finfo(float).eps)


@numba.njit(cache=True)
def _law(x: float, v: float, law: np.ndarray) -> tuple[float, float, float]:
    """Hunt-Crossley force [N] and its partials dF/dx, dF/dv of one foot (the operations of
    :func:`hexapod_pin.contact.normal.hunt_crossley`, in its order); ``law`` = (K, e, C_max, p)."""
    stiffness, exponent, c_max, depth = law[0], law[1], law[2], law[3]
    xp = 0.0 if x < 0.0 else x
    w = xp * (1.0 / depth)
    c = 0.0 if w < 0.0 else (1.0 if w > 1.0 else w)
    damping = c_max * (c * c * (3.0 - 2.0 * c))
    power = xp ** (exponent - 1.0)
    force = stiffness * power * xp + damping * v
    if not force > 0.0:
        return (force if force != force else 0.0), 0.0, 0.0  # NaN propagates; the clamp max(0, .)
    d_x = (exponent * stiffness) * power + (c_max / depth) * (6.0 * c * (1.0 - c)) * v
    return force, d_x, damping


@numba.njit(cache=True)
def _rhs(w: np.ndarray, static: np.ndarray, y: np.ndarray, law: np.ndarray, out: np.ndarray,
         force: np.ndarray) -> None:
    """out = f(y) = (v, W (F_static - F(x, v))); ``force`` (k,) scratch."""
    k = static.size
    for i in range(k):
        force[i] = static[i] - _law(y[i], y[k + i], law)[0]
    for i in range(k):
        out[i] = y[k + i]
        acc = 0.0
        for j in range(k):
            acc += w[i, j] * force[j]
        out[k + i] = acc


@numba.njit(cache=True)
def _jacobian(w: np.ndarray, y: np.ndarray, law: np.ndarray, jac: np.ndarray) -> None:
    """jac = df/dy (2k, 2k) at y: [[0, I], [-W diag(dF/dx), -W diag(dF/dv)]]."""
    k = w.shape[0]
    for r in range(2 * k):
        for c in range(2 * k):
            jac[r, c] = 0.0
    for j in range(k):
        _, d_x, d_v = _law(y[j], y[k + j], law)
        jac[j, k + j] = 1.0
        for i in range(k):
            jac[k + i, j] = w[i, j] * -d_x
            jac[k + i, k + j] = w[i, j] * -d_v


@numba.njit(cache=True)
def _lu_factor(a: np.ndarray, piv: np.ndarray) -> None:
    """In-place LU factorisation with partial pivoting (row swaps in ``piv``)."""
    n = a.shape[0]
    for col in range(n):
        best, p = abs(a[col, col]), col
        for r in range(col + 1, n):
            if abs(a[r, col]) > best:
                best, p = abs(a[r, col]), r
        piv[col] = p
        if p != col:
            for c in range(n):
                a[col, c], a[p, c] = a[p, c], a[col, c]
        inv = 1.0 / a[col, col]
        for r in range(col + 1, n):
            a[r, col] *= inv
            factor = a[r, col]
            if factor != 0.0:
                for c in range(col + 1, n):
                    a[r, c] -= factor * a[col, c]


@numba.njit(cache=True)
def _lu_solve(a: np.ndarray, piv: np.ndarray, b: np.ndarray) -> None:
    """Solve in place ``A x = b`` from :func:`_lu_factor`'s factors."""
    n = a.shape[0]
    for i in range(n):
        p = piv[i]
        if p != i:
            b[i], b[p] = b[p], b[i]
    for i in range(n):
        acc = b[i]
        for j in range(i):
            acc -= a[i, j] * b[j]
        b[i] = acc
    for i in range(n - 1, -1, -1):
        acc = b[i]
        for j in range(i + 1, n):
            acc -= a[i, j] * b[j]
        b[i] = acc / a[i, i]


@numba.njit(cache=True)
def _rms(values: np.ndarray, scale: np.ndarray) -> float:
    """Root mean square of ``values / scale`` (``values`` flat, ``scale`` repeated along it)."""
    n = scale.size
    acc = 0.0
    for i in range(values.size):
        r = values[i] / scale[i % n]
        acc += r * r
    return math.sqrt(acc / values.size)




@numba.njit(cache=True)
def _stage_matrix(jac: np.ndarray, h: float, mat: np.ndarray, piv: np.ndarray) -> None:
    """mat = LU of ``I - h A (x) J`` (6k, 6k), stage-major (block (i, j) = ``delta_ij I - h A_ij J``)."""
    n = jac.shape[0]
    for i in range(3):
        for j in range(3):
            h_a = h * _A[i, j]
            for r in range(n):
                for c in range(n):
                    mat[i * n + r, j * n + c] = (1.0 if (i == j and r == c) else 0.0) - h_a * jac[r, c]
    _lu_factor(mat, piv)


@numba.njit(cache=True)
def _predict(z: np.ndarray, y: np.ndarray, y_prev: np.ndarray, dense_prev: np.ndarray, ratio: float) -> None:
    """Stage guesses z (3, 2k) from the last step's collocation polynomial, extrapolated (``ratio`` = this
    step's size over the last one's; ``ratio < 0``: no last step, zeros)."""
    n = y.size
    for i in range(3):
        if ratio < 0.0:
            for c in range(n):
                z[i, c] = 0.0
            continue
        s = 1.0 + ratio * _NODES[i]
        s1, s2, s3 = s**1.0, s**2.0, s**3.0
        for c in range(n):
            z[i, c] = (y_prev[c] - y[c]) + (s1 * dense_prev[c, 0] + s2 * dense_prev[c, 1] + s3 * dense_prev[c, 2])


@numba.njit(cache=True)
def _newton(w: np.ndarray, static: np.ndarray, law: np.ndarray, y: np.ndarray, h: float, z: np.ndarray,
            mat: np.ndarray, piv: np.ndarray, scale: np.ndarray, tol: float, rate: float,
            f: np.ndarray, res: np.ndarray, y_stage: np.ndarray, force: np.ndarray) -> tuple[bool, float]:
    """Simplified Newton iteration of one step on the stage increments z (3, 2k), in place: (converged,
    contraction rate). Stops when the estimated distance to the solution, ``rate / (1 - rate) |dz|``, is
    below ``tol``; the first iteration uses the ``rate`` the last step ended with (RADAU5's FACCON)."""
    n = y.size
    norm_old = -1.0
    for _ in range(_NEWTON_MAX):
        for i in range(3):
            for c in range(n):
                y_stage[c] = y[c] + z[i, c]
            _rhs(w, static, y_stage, law, f[i], force)
        for i in range(3):
            for c in range(n):
                acc = 0.0
                for j in range(3):
                    acc += (h * _A[i, j]) * f[j, c]
                res[i * n + c] = acc - z[i, c]
        _lu_solve(mat, piv, res)
        for i in range(3):
            for c in range(n):
                z[i, c] += res[i * n + c]
        norm = _rms(res, scale)
        if not math.isfinite(norm):
            return False, rate
        if norm_old >= 0.0:
            rate = norm / norm_old
            if rate >= 1.0:
                return False, rate
        if norm == 0.0 or (rate < 1.0 and rate / (1.0 - rate) * norm < tol):
            return True, rate
        norm_old = norm
    return False, rate


@numba.njit(cache=True)
def _error(w: np.ndarray, static: np.ndarray, law: np.ndarray, y: np.ndarray, y_new: np.ndarray, f0: np.ndarray,
           jac: np.ndarray, h: float, z: np.ndarray, rtol: float, atol: np.ndarray, refine: bool,
           work: tuple) -> float:
    """Hairer's error estimate ``(gamma0/h - J)^-1 (f(y) + sum e_i z_i / h)`` of the step, its scaled rms;
    with ``refine`` (after a rejection) and an error above 1, once more from ``f(y + error)``."""
    filt, piv, err, ze, y_stage, scale, force = work
    n = y.size
    for r in range(n):
        for c in range(n):
            filt[r, c] = ((_GAMMA / h) if r == c else 0.0) - jac[r, c]
    _lu_factor(filt, piv)
    e0, e1, e2 = _ERROR_WEIGHTS[0] / h, _ERROR_WEIGHTS[1] / h, _ERROR_WEIGHTS[2] / h
    for c in range(n):
        ze[c] = e0 * z[0, c] + e1 * z[1, c] + e2 * z[2, c]
        err[c] = f0[c] + ze[c]
        scale[c] = atol[c] + rtol * max(abs(y[c]), abs(y_new[c]))
    _lu_solve(filt, piv, err)
    value = _rms(err, scale)
    if refine and value > 1.0:
        for c in range(n):
            y_stage[c] = y[c] + err[c]
        _rhs(w, static, y_stage, law, err, force)
        for c in range(n):
            err[c] += ze[c]
        _lu_solve(filt, piv, err)
        value = _rms(err, scale)
    return value


@numba.njit(cache=True)
def _factor(h: float, err: float, h_old: float, err_old: float) -> float:
    """Gustafsson's predictive step-size factor (Hairer & Wanner IV.8, eq. 8.25); ``h_old < 0``: no last step."""
    if err == 0.0:
        return _MAX_FACTOR
    multiplier = 1.0
    if h_old > 0.0:
        multiplier = min(1.0, h / h_old * (err_old / err) ** 0.25)
    return _SAFETY * multiplier * err**-0.25


@numba.njit(cache=True)
def _advance(w: np.ndarray, static: np.ndarray, law: np.ndarray, y: np.ndarray, f0: np.ndarray,
             jac: np.ndarray, h: float, tols: np.ndarray, atol: np.ndarray, memory: np.ndarray,
             y_prev: np.ndarray, dense_prev: np.ndarray, z: np.ndarray, y_new: np.ndarray,
             work: tuple) -> tuple[int, float, float, float]:
    """Try steps from ``y`` until one is accepted: (status, accepted step size, step-size factor, error).
    ``tols`` = (rtol, Newton tolerance, smallest step size); ``memory`` = (Newton rate, last step size,
    last error, last step's span: < 0 none), the rate updated in place; z, y_new are the step's."""
    mat, piv, f, res, y_stage, scale, force, error_work = work
    rtol, newton_tol, h_min = tols[0], tols[1], tols[2]
    n = y.size
    rejected = False
    newton_failed = False
    while True:
        if rejected and h < h_min:
            return (NO_CONVERGENCE if newton_failed else STEP_COLLAPSED), h, 0.0, 0.0
        for c in range(n):
            scale[c] = atol[c] + rtol * abs(y[c])
        _predict(z, y, y_prev, dense_prev, h / memory[3] if memory[3] > 0.0 else -1.0)
        _stage_matrix(jac, h, mat, piv)
        converged, rate = _newton(w, static, law, y, h, z, mat, piv, scale, newton_tol, memory[0], f, res,
                                  y_stage, force)
        if not converged:
            h *= 0.5
            rejected = newton_failed = True
            memory[0] = 1.0
            continue
        newton_failed = False
        memory[0] = max(rate, _EPS) ** 0.8  # RADAU5's FACCON: a little more cautious than the last rate
        for c in range(n):
            y_new[c] = y[c] + z[2, c]
        err = _error(w, static, law, y, y_new, f0, jac, h, z, rtol, atol, rejected, error_work)
        factor = _factor(h, err, memory[1], memory[2])
        if err <= 1.0:
            return OK, h, factor, err
        h *= max(_MIN_FACTOR, factor)
        rejected = True


@numba.njit(cache=True)
def _end_at_separation(times: np.ndarray, states: np.ndarray, dense: np.ndarray, row: int, k: int,
                       separation: float) -> None:
    """Shorten the step ending at ``row`` to the instant the last foot reaches ``-separation`` (bisection on
    the step's collocation polynomial, to a 1e-12 fraction of the step)."""
    y_old, q = states[row - 1], dense[row - 1]
    lo, hi = 0.0, 1.0
    while hi - lo > 1e-12:
        mid = 0.5 * (lo + hi)
        p1, p2, p3 = mid**1.0, mid**2.0, mid**3.0
        deepest = -math.inf
        for c in range(k):
            deepest = max(deepest, y_old[c] + (q[c, 0] * p1 + q[c, 1] * p2 + q[c, 2] * p3))
        if deepest >= -separation:
            lo = mid
        else:
            hi = mid
    p1, p2, p3 = hi**1.0, hi**2.0, hi**3.0
    for c in range(states.shape[1]):
        states[row, c] = y_old[c] + (q[c, 0] * p1 + q[c, 1] * p2 + q[c, 2] * p3)
        q[c, 0] *= p1
        q[c, 1] *= p2
        q[c, 2] *= p3
    times[row] = times[row - 1] + hi * (times[row] - times[row - 1])


@numba.njit(cache=True)
def _grown(times: np.ndarray, states: np.ndarray, dense: np.ndarray, rows: int
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The step buffers with room for ``rows`` rows (doubled when full)."""
    if rows <= times.size:
        return times, states, dense
    size = max(2 * times.size, rows)
    new_times, new_states = np.empty(size), np.empty((size, states.shape[1]))
    new_dense = np.empty((size, dense.shape[1], 3))
    for r in range(times.size):  # loops, not slice assignments: numba compiles those far slower
        new_times[r] = times[r]
        for c in range(states.shape[1]):
            new_states[r, c] = states[r, c]
            for p in range(3):
                new_dense[r, c, p] = dense[r, c, p]
    return new_times, new_states, new_dense


@numba.njit(cache=True)
def _copy(source: np.ndarray, target: np.ndarray) -> None:
    for i in range(source.size):
        target[i] = source[i]


@numba.njit(cache=True)
def _all_out(y: np.ndarray, k: int, separation: float) -> bool:
    """Every foot more than ``separation`` [m] out of the ground."""
    for i in range(k):
        if not y[i] < -separation:
            return False
    return True


@numba.njit(cache=True)
def _accept(w: np.ndarray, static: np.ndarray, law: np.ndarray, z: np.ndarray, y: np.ndarray,
            f0: np.ndarray, jac: np.ndarray, dense_row: np.ndarray, force: np.ndarray) -> None:
    """The accepted step's collocation polynomial (``Z^T P``, (2k, 3)) into ``dense_row``; f and J at the
    new state ``y``."""
    for c in range(y.size):
        for p in range(3):
            dense_row[c, p] = z[0, c] * _DENSE[0, p] + z[1, c] * _DENSE[1, p] + z[2, c] * _DENSE[2, p]
    _rhs(w, static, y, law, f0, force)
    _jacobian(w, y, law, jac)


@numba.njit(cache=True)
def _integrate_one(w: np.ndarray, v0: np.ndarray, static: np.ndarray, horizon: float, law: np.ndarray,
                   rtol: float, atol_x: float, atol_v: float, separation: float, times: np.ndarray,
                   states: np.ndarray, dense: np.ndarray, start: int
                   ) -> tuple[int, float, int, np.ndarray, np.ndarray, np.ndarray]:
    """One landing from rest at x = 0, v = v0 to ``horizon`` [s] (or to ``separation`` [m] out of the
    ground, if >= 0), its steps written from row ``start`` of the buffers (grown as needed):
    (status, time reached [s], rows written, times, states, dense)."""
    k = v0.size
    n = 2 * k
    y, f0, jac, y_new, atol = np.zeros(n), np.empty(n), np.empty((n, n)), np.empty(n), np.empty(n)
    v_scale = 1e-12
    for i in range(k):
        y[k + i] = v0[i]
        atol[i], atol[k + i] = atol_x, atol_v
        v_scale = max(v_scale, abs(v0[i]))
    h_min = 1e-14 * max(horizon, 1.0)
    tols = np.empty(3)  # rtol, the Newton tolerance, the smallest step
    tols[0], tols[1], tols[2] = rtol, max(10.0 * _EPS / rtol, min(0.03, math.sqrt(rtol))), h_min
    memory = np.empty(4)  # Newton rate, last step size, last error, last span (< 0: none)
    memory[0], memory[1], memory[2], memory[3] = 1.0, -1.0, -1.0, -1.0
    z = np.empty((3, n))
    force = np.empty(k)
    work = (np.empty((3 * n, 3 * n)), np.empty(3 * n, np.int64), np.empty((3, n)), np.empty(3 * n),
            np.empty(n), np.empty(n), force,
            (np.empty((n, n)), np.empty(n, np.int64), np.empty(n), np.empty(n), np.empty(n), np.empty(n), force))
    # first step: a twentieth of the time the fastest foot takes through the damping ramp
    h = min(0.05 * law[3] / v_scale, horizon)
    _rhs(w, static, y, law, f0, force)
    _jacobian(w, y, law, jac)
    times, states, dense = _grown(times, states, dense, start + 2)
    times[start] = 0.0
    _copy(y, states[start])
    m, t = 0, 0.0
    while t < horizon:
        if m + 1 > _MAX_STEPS or h < h_min:
            return STEP_COLLAPSED, t, m + 1, times, states, dense
        times, states, dense = _grown(times, states, dense, start + m + 2)
        row = start + m
        status, h, factor, err = _advance(w, static, law, y, f0, jac, min(h, horizon - t), tols, atol, memory,
                                          states[max(row - 1, start)], dense[max(row - 1, start)], z, y_new, work)
        if status != OK:
            return status, t, m + 1, times, states, dense
        _copy(y_new, y)
        _accept(w, static, law, z, y, f0, jac, dense[row], force)
        memory[1], memory[2], memory[3] = h, max(err, 1e-10), h
        t += h
        m += 1
        times[row + 1] = t
        _copy(y, states[row + 1])
        h *= min(_MAX_FACTOR, factor)
        if separation >= 0.0 and _all_out(y, k, separation):
            _end_at_separation(times, states, dense, row + 1, k, separation)
            t = times[row + 1]
            break
    return OK, t, m + 1, times, states, dense


@numba.njit(cache=True)
def _force_at(times: np.ndarray, states: np.ndarray, dense: np.ndarray, t: float, foot: int,
              law: np.ndarray) -> float:
    """The law's force [N] on ``foot`` at time ``t`` [s] (clipped to the steps) of one landing's step ends
    ``times`` (m + 1,), ``states`` and polynomials ``dense`` (the operations of ``LandingSolution.force_at``)."""
    m = times.size - 1
    t = min(max(t, 0.0), times[m])
    lo, hi = 0, m + 1  # searchsorted(times, t, "right"): the first index with times[index] > t
    while lo < hi:
        mid = (lo + hi) // 2
        if times[mid] <= t:
            lo = mid + 1
        else:
            hi = mid
    step = min(max(lo - 1, 0), m - 1)
    t0 = times[step]
    s = (t - t0) / (times[step + 1] - t0)
    p1, p2 = s, s * s
    p3 = p2 * s
    k = states.shape[1] // 2
    q, r = dense[step, foot], dense[step, k + foot]
    x = states[step, foot] + ((q[0] * p1 + q[1] * p2) + q[2] * p3)
    v = states[step, k + foot] + ((r[0] * p1 + r[1] * p2) + r[2] * p3)
    return _law(x, v, law)[0]


@numba.njit(cache=True)
def _peak(times: np.ndarray, states: np.ndarray, dense: np.ndarray, foot: int, centre: float, spacing: float,
          law: np.ndarray) -> tuple[float, float]:
    """(time [s], force [N]) of a foot's force peak near ``centre``, sampled ``spacing`` apart: two rounds of 33
    points across +-spacing of the best point so far (1/256 of it)."""
    best, half = centre, spacing
    for _ in range(2):
        middle, top, at = best, -math.inf, best
        for j in range(33):
            t = min(max(middle + half * (j * 0.0625 - 1.0), 0.0), times[times.size - 1])
            f = _force_at(times, states, dense, t, foot, law)
            if f > top:
                top, at = f, t
        best = at
        half /= 16.0
    return best, _force_at(times, states, dense, best, foot, law)


@numba.njit(cache=True)
def _crossing(fine: np.ndarray, values: np.ndarray, level: float, i: int) -> float:
    """Time where ``values`` crosses ``level`` between samples i and i + 1 (linear), clipped to the ends."""
    if i < 0 or i + 1 >= fine.size:
        return fine[max(min(i, fine.size - 1), 0)]
    a, b = values[i], values[i + 1]
    return fine[i] + (level - a) / (b - a) * (fine[i + 1] - fine[i])


@numba.njit(cache=True)
def _figures(times: np.ndarray, states: np.ndarray, dense: np.ndarray, static: np.ndarray, law: np.ndarray,
             points: int, peaks: np.ndarray, peak_times: np.ndarray, durations: np.ndarray) -> float:
    """One landing's peaks of ``F - F_static`` [N] (>= 0), their times [s] and full widths at half maximum [s]
    per foot (into the arrays), and the end of the spikes (1 % of each peak) [s] returned; read from the
    polynomials on ``points`` points per step, each peak refined on them (:func:`_peak`)."""
    m, k = times.size - 1, static.size
    fine = np.empty(m * points + 1)
    for j in range(m):
        span = times[j + 1] - times[j]
        for q in range(points):
            fine[j * points + q] = times[j] + span * (q / points)
    fine[m * points] = times[m]
    excess = np.empty(fine.size)
    end = 0.0
    for i in range(k):
        best = 0
        for n in range(fine.size):
            excess[n] = _force_at(times, states, dense, fine[n], i, law) - static[i]
            if excess[n] > excess[best]:
                best = n
        lo, hi = 0, m + 1  # the step of the best sample (searchsorted "right" - 1, at most m - 1)
        while lo < hi:
            mid = (lo + hi) // 2
            if times[mid] <= fine[best]:
                lo = mid + 1
            else:
                hi = mid
        step = min(lo - 1, m - 1)
        peak_times[i], force = _peak(times, states, dense, i, fine[best], (times[step + 1] - times[step]) / points,
                                     law)
        peaks[i] = max(max(force - static[i], excess[best]), 0.0)
        durations[i] = 0.0
        if peaks[i] > 0.0:
            first, last, tail = -1, -1, -1
            for n in range(fine.size):
                if excess[n] >= 0.5 * peaks[i]:
                    last = n
                    if first < 0:
                        first = n
                if excess[n] >= 0.01 * peaks[i]:
                    tail = n
            if first >= 0:
                durations[i] = (_crossing(fine, excess, 0.5 * peaks[i], last)
                                - _crossing(fine, excess, 0.5 * peaks[i], first - 1))
            if tail >= 0:
                end = max(end, fine[tail])
    return end


@numba.njit(cache=True)
def integrate_events(inverse_masses: np.ndarray, touchdown_speeds: np.ndarray, static_loads: np.ndarray,
                     horizons: np.ndarray, law: np.ndarray, rtol: float, atol_x: float, atol_v: np.ndarray,
                     separation: float, figure_points: int) -> tuple:
    """E landings of k feet, each on its own steps (validated inputs): ``inverse_masses`` (E, k, k) [1/kg],
    ``touchdown_speeds``, ``static_loads`` (E, k) [m/s, N], ``horizons`` (E,) [s], ``law`` = (K, e, C_max, p),
    absolute tolerances ``atol_x`` [m] and ``atol_v`` (E,) [m/s], ``separation`` [m] (< 0: none); with
    ``figure_points`` > 0 each landing's figures are read on that many points per step (:func:`_figures`).

    Returns (status (E,), time reached (E,) [s], row offsets (E + 1,), times (N,) [s], states (N, 2k),
    dense (N, 2k, 3), peaks, peak times, durations (E, k) [N, s, s], ends of the spikes (E,) [s]): landing
    e's step ends are rows ``offsets[e]:offsets[e + 1]`` of times and states, its steps' collocation
    polynomials the same rows of dense but the last (figures of a failed landing, or without
    ``figure_points``: zeros).
    """
    n_events, k = touchdown_speeds.shape
    status, reached = np.zeros(n_events, np.int64), np.zeros(n_events)
    offsets = np.zeros(n_events + 1, np.int64)
    room = 32 * n_events  # 31 steps a landing, grown as needed
    times, states, dense = np.empty(room), np.empty((room, 2 * k)), np.empty((room, 2 * k, 3))
    for e in range(n_events):
        status[e], reached[e], rows, times, states, dense = _integrate_one(
            inverse_masses[e], touchdown_speeds[e], static_loads[e], horizons[e], law, rtol, atol_x, atol_v[e],
            separation, times, states, dense, offsets[e])
        offsets[e + 1] = offsets[e] + rows
    peaks, peak_times, durations, ends = np.zeros((n_events, k)), np.zeros((n_events, k)), np.zeros((n_events, k)), \
        np.zeros(n_events)
    for e in range(n_events):
        if figure_points > 0 and status[e] == OK:
            a, b = offsets[e], offsets[e + 1]
            ends[e] = _figures(times[a:b], states[a:b], dense[a:b], static_loads[e], law, figure_points, peaks[e],
                               peak_times[e], durations[e])
    last = offsets[n_events]
    return (status, reached, offsets, times[:last].copy(), states[:last].copy(), dense[:last].copy(), peaks,
            peak_times, durations, ends)

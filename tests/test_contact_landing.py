"""THE impact integrator (contact.landing) against a tight-tolerance solve_ivp reference and closed forms."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pinocchio as pin
import pytest

from hexapod_pin.contact import landing_kernel
from hexapod_pin.contact.landing import integrate_landing, integrate_landings
from hexapod_pin.contact.normal import hunt_crossley
from hexapod_pin.errors import ParameterError, SolverError
from hexapod_pin.impact import IMPACT_RTOL, ImpactWindow, settling_time, touchdown_impact
from hexapod_pin.model.robot import LeggedRobot
from hexapod_pin.params import ContactParams, load_robot_params
from hexapod_pin.reference.landing_ivp import IvpLanding, solve_landing_ivp

PARAMS = load_robot_params()
ANGLES = np.radians([[5, -16, -69], [12, 16, 69], [12, -16, -69], [18.5, 16, 69], [22, -16, -69], [27.5, 16, 69]])
LEGS = [1, 2, 5]
# a Case I-like tripod touchdown: one lightly loaded middle foot (the one the old check missed by 11 %)
STATIC = np.array([4.5, 33.0, 29.5])
SPEED = 0.05


@pytest.fixture(scope="module")
def event() -> tuple[ImpactWindow, IvpLanding]:
    robot = LeggedRobot.hexapod(PARAMS)
    q = robot.configuration([0.0, 0.4, 0.23], pin.rpy.rpyToMatrix(0.0, 0.05, 0.0), ANGLES)
    normals = np.tile([0.0, 0.0, 1.0], (3, 1))
    window = touchdown_impact(robot, q, 3, LEGS, np.tile([0.0, 0.0, -SPEED], (3, 1)), normals, STATIC,
                              np.zeros((6, 3, 3)), PARAMS.contact)
    assert window is not None
    w = np.linalg.inv(window.effective_mass)
    reference = solve_landing_ivp(w, window.touchdown_speeds, STATIC, PARAMS.contact,
                                  settling_time(w, STATIC, PARAMS.contact), rtol=1e-10)
    return window, reference


def _reference_figures(reference: IvpLanding, static: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Peak excess force and its full width at half maximum from the reference's dense output (0.1 us grid)."""
    t = np.linspace(0.0, 3e-3, 30001)
    y = reference.sol(t)  # type: ignore[operator]
    k = static.size
    excess = hunt_crossley(y[:k].T, y[k : 2 * k].T, PARAMS.contact).force - static
    peaks = excess.max(axis=0)
    widths = np.array([np.ptp(t[excess[:, i] >= 0.5 * peaks[i]]) for i in range(k)])
    return peaks, widths


def test_coupled_landing_matches_the_tight_reference(event: tuple[ImpactWindow, IvpLanding]) -> None:
    """Impulse, peak force and duration of every foot within 1 % of solve_ivp at rtol = 1e-10 (issue 17)."""
    window, reference = event
    peaks, widths = _reference_figures(reference, STATIC)
    np.testing.assert_allclose(window.impulses, reference.excess_impulse[-1], rtol=1e-2)
    np.testing.assert_allclose(window.peak_forces, peaks, rtol=1e-2)
    np.testing.assert_allclose(window.durations, widths, rtol=1e-2)
    # the forces the pipeline adds on the sub-grid follow the reference trajectory (1 % of each peak)
    y = reference.sol(window.offsets)  # type: ignore[operator]
    f_ref = np.maximum(hunt_crossley(y[:3].T, y[3:6].T, PARAMS.contact).force - STATIC, 0.0)
    assert np.all(np.abs(window.forces - f_ref) <= 1e-2 * peaks)


def test_impulse_is_the_locked_robots_momentum(event: tuple[ImpactWindow, IvpLanding]) -> None:
    """Issue 12 item 6: each foot absorbs W^-1 v to 1 %; the momentum left is what the feet still move."""
    window, reference = event
    momentum = window.effective_mass @ window.touchdown_speeds
    assert window.final_speeds is not None
    # momentum of the locked robot along the feet's normals, exact in the scheme (a linear invariant)
    np.testing.assert_allclose(window.impulses + window.effective_mass @ window.final_speeds, momentum, rtol=1e-12)
    # settled: after ten loading time constants the feet move at most the integrator's speed tolerance
    assert np.all(np.abs(window.final_speeds) <= IMPACT_RTOL * SPEED)
    np.testing.assert_allclose(window.impulses, momentum, rtol=1e-2)
    np.testing.assert_allclose(reference.excess_impulse[-1], momentum, rtol=1e-2)  # the reference agrees


# Case I (staircase), first touchdown (legs 2, 3, 6): the locked robot's effective mass at the feet [kg]
# and the QP's static loads [N] there, from pipeline.run
CASE1_EFFECTIVE_MASS = np.array([[0.57563, 0.03467, -0.1599], [0.03467, 1.96396, 1.33419],
                                 [-0.1599, 1.33419, 1.74249]])
CASE1_STATIC = np.array([4.319, 33.305, 29.705])


def test_negative_controls_of_the_impulse_check() -> None:
    """The 1 % check can fail: on Case I's first touchdown the old impulse (only the force above the static
    load counted, the cause of the old 10.9 % miss) and an uncoupled robot (the effective masses' diagonal
    alone) both miss W^-1 v by more than 1 % on some foot, while the impact integrator holds it."""
    w = np.linalg.inv(CASE1_EFFECTIVE_MASS)
    speeds = np.full(3, SPEED)
    momentum = CASE1_EFFECTIVE_MASS @ speeds
    horizon = settling_time(w, CASE1_STATIC, PARAMS.contact)
    landing = integrate_landing(w, speeds, CASE1_STATIC, PARAMS.contact, horizon, rtol=IMPACT_RTOL)
    np.testing.assert_allclose(landing.excess_impulse, momentum, rtol=1e-2)
    t = np.concatenate([np.linspace(0.0, 5e-3, 50001), np.linspace(5e-3, horizon, 2001)[1:]])
    clipped = np.trapezoid(np.maximum(landing.force_at(t) - CASE1_STATIC, 0.0), t, axis=0)
    assert np.max(np.abs(clipped / momentum - 1.0)) > 5e-2
    w_diag = np.diag(1.0 / np.diag(CASE1_EFFECTIVE_MASS))
    uncoupled = integrate_landing(w_diag, speeds, CASE1_STATIC, PARAMS.contact,
                                  settling_time(w_diag, CASE1_STATIC, PARAMS.contact), rtol=IMPACT_RTOL)
    assert np.max(np.abs(uncoupled.excess_impulse / momentum - 1.0)) > 1e-2


def test_hertz_bounce_matches_the_closed_form() -> None:
    """No damping, no static load: the largest penetration and the rebound speed are analytic."""
    law = ContactParams(stiffness=1e8, exponent=2.2, damping_max=0.0, penetration_depth=1e-5)
    m, v0, e = 2.0, 0.1, 2.2
    x_max = ((e + 1) * m * v0**2 / (2 * law.stiffness)) ** (1 / (e + 1))
    t_contact = 2 * x_max / v0 * math.sqrt(math.pi) * math.gamma(1 + 1 / (e + 1)) / math.gamma(0.5 + 1 / (e + 1))
    landing = integrate_landing(np.array([[1.0 / m]]), np.array([v0]), np.zeros(1), law, 1.2 * t_contact,
                                rtol=1e-7)
    dense_t = np.linspace(0.0, 1.2 * t_contact, 20001)
    x, _ = landing.state_at(dense_t)
    assert x.max() == pytest.approx(x_max, rel=1e-6)
    assert landing.penetration_rate[-1, 0] == pytest.approx(-v0, rel=1e-6)  # elastic: all energy back
    crossing = dense_t[np.flatnonzero(x[:, 0] > 0.0)[-1]]
    assert crossing == pytest.approx(t_contact, rel=1e-3)


def test_tolerance_convergence() -> None:
    """Tighter tolerances approach the reference (solve_ivp at rtol = 1e-10) monotonically."""
    window_w = np.array([[0.7, 0.2], [0.2, 0.5]])
    speeds, static = np.array([0.05, 0.03]), np.array([10.0, 20.0])
    horizon = settling_time(window_w, static, PARAMS.contact)
    reference = solve_landing_ivp(window_w, speeds, static, PARAMS.contact, 2e-3, rtol=1e-10)
    errors = []
    for rtol in (1e-2, 1e-4, 1e-6):
        landing = integrate_landing(window_w, speeds, static, PARAMS.contact, horizon, rtol=rtol)
        x, _ = landing.state_at(reference.time)
        errors.append(np.abs(x - reference.penetration).max())
    assert errors[0] > errors[1] > errors[2] and errors[2] < 1e-4 * PARAMS.contact.penetration_depth
    assert 1e-3 <= horizon <= 0.25


TABLE_I_LITERAL = ContactParams(stiffness=1e8, exponent=2.2, damping_max=1e7, penetration_depth=1e-5)


@pytest.mark.parametrize("law", [PARAMS.contact, TABLE_I_LITERAL], ids=["recommended", "table-I-literal"])
def test_kernel_law_is_the_contact_layers_law(law: ContactParams) -> None:
    """The kernel's per-foot law (force, dF/dx, dF/dv) is hunt_crossley's to rounding, across touchdown, the
    damping ramp, its end and the clamp (pulling rates); a law 1e-9 off is told apart (negative control)."""
    p = law.penetration_depth
    x, v = np.meshgrid(np.concatenate([[-p, -1e-12, 0.0, 1e-12, p], np.linspace(0.0, 3.0 * p, 61)]),
                       np.linspace(-0.3, 0.3, 41))
    x, v = x.ravel(), v.ravel()
    reference = hunt_crossley(x, v, law)
    values = np.array([landing_kernel._law(a, b, _law_array(law)) for a, b in zip(x, v)])
    assert (reference.force == 0.0).any() and (reference.force > 0.0).any()  # both sides of the clamp
    for column, expected in enumerate(reference):
        np.testing.assert_allclose(values[:, column], expected, rtol=4 * np.finfo(float).eps, atol=0.0)
    off = _law_array(law) * np.array([1.0, 1.0, 1.0 + 1e-9, 1.0])
    shifted = np.array([landing_kernel._law(a, b, off)[0] for a, b in zip(x, v)])
    assert not np.allclose(shifted, reference.force, rtol=4 * np.finfo(float).eps, atol=0.0)


def _law_array(law: ContactParams) -> np.ndarray:
    return np.array([law.stiffness, law.exponent, law.damping_max, law.penetration_depth])


def test_kernel_lu_solves_like_lapack() -> None:
    """The kernel's LU with partial pivoting solves a stage-sized system (18 x 18, a zero leading pivot) as
    numpy's LAPACK does, to rounding; the factors applied without their row swaps do not (negative control)."""
    rng = np.random.default_rng(7)
    a = rng.normal(size=(18, 18))
    a[0, 0] = 0.0
    b = rng.normal(size=18)
    lu, piv, x = a.copy(), np.zeros(18, dtype=np.int64), b.copy()
    landing_kernel._lu_factor(lu, piv)
    landing_kernel._lu_solve(lu, piv, x)
    expected = np.linalg.solve(a, b)
    np.testing.assert_allclose(x, expected, rtol=0.0, atol=1e-12 * np.abs(expected).max())
    assert piv[0] != 0
    wrong = b.copy()
    landing_kernel._lu_solve(lu, np.arange(18), wrong)  # the factors without their row swaps
    assert np.abs(wrong - expected).max() > 1e-3 * np.abs(expected).max()


def _three_landings() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    w = np.linalg.inv(CASE1_EFFECTIVE_MASS)
    ws = np.stack([w, 0.7 * w, np.diag(np.diag(w))])
    speeds = np.array([[0.05, 0.05, 0.05], [0.02, 0.08, 0.04], [0.1, 0.01, 0.06]])
    statics = np.array([CASE1_STATIC, [20.0, 20.0, 25.0], [5.0, 40.0, 15.0]])
    horizons = np.array([settling_time(wi, si, PARAMS.contact) for wi, si in zip(ws, statics)])
    return ws, speeds, statics, horizons


def test_landings_together_are_each_alone() -> None:
    """A batch is a loop over landings in the kernel, each on its own steps: every landing integrated with
    others is bit for bit the one integrated alone (their step counts differ: shared steps would not be)."""
    ws, speeds, statics, horizons = _three_landings()
    together = integrate_landings(ws, speeds, statics, PARAMS.contact, horizons, rtol=IMPACT_RTOL)
    for i, landing in enumerate(together):
        alone = integrate_landing(ws[i], speeds[i], statics[i], PARAMS.contact, horizons[i], rtol=IMPACT_RTOL)
        for name in ("time", "penetration", "penetration_rate", "force", "dense"):
            np.testing.assert_array_equal(getattr(landing, name), getattr(alone, name), err_msg=name)
        assert landing.time[-1] == horizons[i]
    assert len({landing.time.size for landing in together}) > 1


@pytest.mark.parametrize(("change", "field"), [
    ({"inverse_masses": np.ones((1, 3, 2))}, "inverse_masses"),
    ({"inverse_masses": np.full((1, 3, 3), np.nan)}, "inverse_masses"),
    ({"touchdown_speeds": np.ones((1, 2))}, "touchdown_speeds"),
    ({"static_loads": np.array([[1.0, np.inf, 1.0]])}, "static_loads"),
    ({"horizon": 0.0}, "horizon"),
    ({"horizon": np.array([0.1, 0.1])}, "horizon"),
    ({"rtol": 1.5}, "rtol"),
    ({"rtol": -1e-3}, "rtol"),
    ({"atol_penetration": 0.0}, "atol_penetration"),
    ({"atol_rate": np.nan}, "atol_rate"),
    ({"separation": -1e-6}, "separation"),
    ({"contact": SimpleNamespace(stiffness=1e8, exponent=2.2, damping_max=1e4, penetration_depth=-1.0)},
     "contact.penetration_depth"),
])
def test_bad_inputs_are_refused_before_the_kernel(change: dict, field: str) -> None:
    args = {"inverse_masses": np.eye(3)[None], "touchdown_speeds": np.full((1, 3), 0.05),
            "static_loads": np.full((1, 3), 20.0), "contact": PARAMS.contact, "horizon": 0.01, "rtol": IMPACT_RTOL}
    args.update(change)
    with pytest.raises(ParameterError) as info:
        integrate_landings(args.pop("inverse_masses"), args.pop("touchdown_speeds"), args.pop("static_loads"),
                           args.pop("contact"), args.pop("horizon"), **args)
    assert info.value.field == field


def test_kernel_failures_raise_solver_errors() -> None:
    """A step size below 1e-14 of the horizon at the start (a 1 km/s touchdown over 1e5 s) and a Newton
    iteration that fails down to it (a 1e12 s horizon from rest) are SolverErrors; the same foot over 1e9 s
    settles in a few dozen steps (negative control: the limits are not hit by long horizons as such)."""
    w, static = np.array([[1.0]]), np.array([20.0])
    with pytest.raises(SolverError, match=r"step size collapsed at t = 0 s$"):
        integrate_landing(w, np.array([1e3]), static, PARAMS.contact, 1e5, rtol=IMPACT_RTOL)
    with pytest.raises(SolverError, match=r"step size collapsed at t = 0 s \(the Newton iteration does not converge\)"):
        integrate_landing(w, np.array([1e-12]), static, PARAMS.contact, 1e12, rtol=IMPACT_RTOL)
    settled = integrate_landing(w, np.array([1e-12]), static, PARAMS.contact, 1e9, rtol=IMPACT_RTOL)
    assert settled.time[-1] == 1e9 and settled.time.size < 100
    np.testing.assert_allclose(settled.force[-1], static, rtol=1e-6)  # at rest under its load

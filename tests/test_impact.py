"""Touchdown impacts: the coupled landing against the contact layer's own integration and mechanics."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from hexapod_pin.contact import simulate_touchdown
from hexapod_pin.contact.landing import LandingFigures, LandingSolution, integrate_landing, integrate_landings
from hexapod_pin.impact import (
    DENSE_POINTS,
    IMPACT_RTOL,
    Landing,
    _locked_robot,
    settling_time,
    touchdown_impact,
    touchdown_impacts,
)
from hexapod_pin.model.robot import LeggedRobot
from hexapod_pin.params import GRAVITY, load_robot_params

PARAMS = load_robot_params()


@pytest.mark.parametrize(("mass", "speed"), [(0.6, 0.05), (2.2, 0.1)])
def test_one_foot_matches_the_contact_layer(mass: float, speed: float) -> None:
    """One foot of mass m on its weight: the same peak and impulse as contact.simulate_touchdown."""
    w, static = np.array([[1.0 / mass]]), np.array([mass * GRAVITY])
    landing = integrate_landing(w, np.array([speed]), static, PARAMS.contact, settling_time(w, static, PARAMS.contact),
                                rtol=IMPACT_RTOL)
    reference = simulate_touchdown(mass, speed, PARAMS.contact, gravity=GRAVITY).summary()
    time = np.linspace(0.0, landing.time[-1], 200001)
    assert landing.force_at(time)[:, 0].max() == pytest.approx(reference.peak_force, rel=5e-3)
    excess = float(landing.excess_impulse[0])
    assert excess == pytest.approx(reference.excess_impulse, rel=2e-2)
    assert excess == pytest.approx(mass * speed, rel=2e-2)  # momentum absorbed, no rebound


def test_effective_mass_stops_the_landing_feet() -> None:
    """Impulses W^-1 v_n applied to the locked robot bring every landing foot's normal velocity to zero."""
    robot = LeggedRobot.hexapod(PARAMS)
    rng = np.random.default_rng(3)
    angles = np.radians([[5, -16, -69], [12, 16, 69], [12, -16, -69], [18.5, 16, 69], [22, -16, -69], [27.5, 16, 69]])
    q = robot.configuration([0.0, 0.4, 0.23], pin.rpy.rpyToMatrix(0.2, 0.0, 0.0), angles)
    legs = [1, 2, 5]
    normals = rng.normal([0, 0, 1], 0.1, (3, 3))
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    locked = _locked_robot(robot, q, legs, normals, np.zeros((6, 3, 3)))
    speeds = np.array([0.05, 0.04, 0.06])
    impulses = np.linalg.solve(locked.inverse_mass, speeds)  # W^-1 v
    # base velocity change of the locked robot under those impulses, then the feet's velocities by FK
    data = robot.model.createData()
    mass_matrix = pin.crba(robot.model, data, q)
    mass_matrix = np.triu(mass_matrix) + np.triu(mass_matrix, 1).T
    pin.computeJointJacobians(robot.model, data, q)
    pin.framesForwardKinematics(robot.model, data, q)
    gen = sum(impulses[i] * pin.getFrameJacobian(robot.model, data, int(robot.foot_frame_ids[leg]),
                                                 pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3].T @ normals[i]
              for i, leg in enumerate(legs))
    dv = np.zeros(robot.nv)
    dv[:6] = np.linalg.solve(mass_matrix[:6, :6], gen[:6])
    pin.forwardKinematics(robot.model, data, q, dv)
    for i, leg in enumerate(legs):
        velocity = pin.getFrameVelocity(robot.model, data, int(robot.foot_frame_ids[leg]),
                                        pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).linear
        assert velocity @ normals[i] == pytest.approx(speeds[i], rel=1e-9)  # cancels the landing speed


def test_coupled_landing_absorbs_the_locked_momentum() -> None:
    robot = LeggedRobot.hexapod(PARAMS)
    angles = np.radians([[5, -16, -69], [12, 16, 69], [12, -16, -69], [18.5, 16, 69], [22, -16, -69], [27.5, 16, 69]])
    q = robot.configuration([0.0, 0.4, 0.23], np.eye(3), angles)
    legs = [0, 3, 4]
    window = touchdown_impact(robot, q, 7, legs, np.tile([0.0, 0.0, -0.05], (3, 1)), np.tile([0.0, 0.0, 1.0], (3, 1)),
                              np.array([20.0, 25.0, 20.0]), np.zeros((6, 3, 3)), PARAMS.contact)
    assert window is not None and window.legs == tuple(legs) and window.step == 7
    np.testing.assert_allclose(window.impulses, window.effective_mass @ window.touchdown_speeds, rtol=0.05)
    assert np.all(np.diff(window.offsets) > 0) and window.offsets[0] == 0.0
    np.testing.assert_allclose(window.forces.max(axis=0), window.peak_forces)  # the grid hits every peak
    assert touchdown_impact(robot, q, 7, legs, np.zeros((3, 3)), np.tile([0.0, 0.0, 1.0], (3, 1)),
                            np.zeros(3), np.zeros((6, 3, 3)), PARAMS.contact) is None


def test_sub_grid_stays_before_the_next_plan_sample() -> None:
    """At h = 1 ms the spikes' 1 % tail (~1.4-1.8 ms) would pass the next plan sample: the sub-grid stops
    before it (the results' rows stay in time order) and still holds the peaks, which come first."""
    robot = LeggedRobot.hexapod(PARAMS)
    angles = np.radians([[5, -16, -69], [12, 16, 69], [12, -16, -69], [18.5, 16, 69], [22, -16, -69], [27.5, 16, 69]])
    q = robot.configuration([0.0, 0.4, 0.23], np.eye(3), angles)
    legs = [0, 3, 4]
    args = (np.tile([0.0, 0.0, -0.05], (3, 1)), np.tile([0.0, 0.0, 1.0], (3, 1)), np.array([20.0, 25.0, 20.0]),
            np.zeros((6, 3, 3)))
    free, capped = touchdown_impacts(robot, [Landing(7, legs, q, *args), Landing(7, legs, q, *args, 1e-3)],
                                     PARAMS.contact)
    assert free is not None and capped is not None
    assert free.offsets[-1] > 1e-3 > capped.offsets[-1]
    assert np.all(np.diff(capped.offsets) > 0)
    np.testing.assert_allclose(capped.forces.max(axis=0), capped.peak_forces)
    np.testing.assert_allclose(capped.impulses, free.impulses, rtol=1e-12)  # the integration is the same


def _numpy_figures(landing: LandingSolution) -> LandingFigures:
    """The figures as numpy read them before the kernel (impact.py at dbc2a1c, verbatim but the names):
    peaks, FWHM durations and the 1 % end of F - F_static on DENSE_POINTS points per step of the
    collocation polynomials (``LandingSolution.force_at``), each peak refined in two rounds of 33 points."""
    t = landing.time
    frac = np.arange(DENSE_POINTS) / DENSE_POINTS
    fine = np.append((t[:-1, None] + np.diff(t)[:, None] * frac).ravel(), t[-1])
    excess = landing.force_at(fine) - landing.static_loads
    peak_index = np.argmax(excess, axis=0)
    feet = np.arange(excess.shape[1])
    step_of_peak = np.minimum(np.searchsorted(t, fine[peak_index], side="right") - 1, t.size - 2)
    times, half = fine[peak_index], (t[step_of_peak + 1] - t[step_of_peak]) / DENSE_POINTS
    for _ in range(2):
        grid = np.clip(times[:, None] + half[:, None] * np.linspace(-1.0, 1.0, 33), 0.0, landing.time[-1])
        refined = landing.force_at(grid.ravel()).reshape(feet.size, 33, feet.size)[feet, :, feet]
        times = grid[feet, np.argmax(refined, axis=1)]
        half = half / 16.0
    peaks = np.maximum(landing.force_at(times)[feet, feet] - landing.static_loads, excess[peak_index, feet]).clip(0.0)
    durations = np.zeros(feet.size)
    end = 0.0
    for i in feet[peaks > 0.0]:
        above = np.flatnonzero(excess[:, i] >= 0.5 * peaks[i])
        durations[i] = (_crossing(fine, excess[:, i], 0.5 * peaks[i], above[-1])
                        - _crossing(fine, excess[:, i], 0.5 * peaks[i], above[0] - 1))
        end = max(end, float(fine[np.flatnonzero(excess[:, i] >= 0.01 * peaks[i])[-1]]))
    return LandingFigures(peaks, times, durations, end)


def _crossing(time: np.ndarray, values: np.ndarray, level: float, i: int) -> float:
    if i < 0 or i + 1 >= time.size:
        return float(time[max(min(i, time.size - 1), 0)])
    a, b = values[i], values[i + 1]
    return float(time[i] + (level - a) / (b - a) * (time[i + 1] - time[i]))


def test_kernel_figures_are_numpys_reading_of_the_polynomials() -> None:
    """Peaks, peak times, FWHM durations and the spikes' end read in the kernel equal numpy's reading of the
    same collocation polynomials to rounding: a Case I-like tripod, an uncoupled one, a lone foot and a foot
    without static load; a reading on 4 points per step differs by more than rounding (negative control)."""
    w = np.linalg.inv(np.array([[0.57563, 0.03467, -0.1599], [0.03467, 1.96396, 1.33419],
                                [-0.1599, 1.33419, 1.74249]]))
    cases = [(w, np.full(3, 0.05), np.array([4.319, 33.305, 29.705])),
             (np.diag(np.diag(w)), np.array([0.02, 0.08, 0.04]), np.array([20.0, 20.0, 25.0])),
             (np.array([[1.0 / 2.2]]), np.array([0.1]), np.array([2.2 * GRAVITY])),
             (np.array([[1.0 / 0.6]]), np.array([0.05]), np.array([0.0]))]
    readings = []
    for w_i, v_i, s_i in cases:
        (landing,) = integrate_landings(w_i[None], v_i[None], s_i[None], PARAMS.contact,
                                        settling_time(w_i, s_i, PARAMS.contact), rtol=IMPACT_RTOL,
                                        figure_points=DENSE_POINTS)
        assert landing.figures is not None
        readings.append(_numpy_figures(landing))
        for name, value in zip(LandingFigures._fields, landing.figures):
            np.testing.assert_allclose(value, getattr(readings[-1], name), rtol=1e-12, atol=0.0, err_msg=name)
        assert np.all(landing.figures.peak_forces > 0.0) and landing.figures.end > 0.0
    w_0, v_0, s_0 = cases[0]
    (coarse,) = integrate_landings(w_0[None], v_0[None], s_0[None], PARAMS.contact,
                                   settling_time(w_0, s_0, PARAMS.contact), rtol=IMPACT_RTOL, figure_points=4)
    assert coarse.figures is not None
    assert not np.allclose(coarse.figures.durations, readings[0].durations, rtol=1e-12, atol=0.0)

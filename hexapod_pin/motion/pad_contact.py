"""The pad's real contact (``footholds.pad_contact = "rim"``, the pad robots' default): the lowest rim
point at the law's depth.

The foot frame sits at the centre G of the pad's bottom face (a disc of radius R perpendicular to
the tibia axis ``a``, the foot frame's z axis, pointing out of the face). Over a terrain of unit
normal ``n`` the face's lowest rim point is ``H = G - R e`` with ``e = u / |u|``,
``u = n - (n . a) a`` (the part of ``n`` in the face plane); the contact law's depth p puts H at
the signed distance ``-p`` from the terrain. In support the contact point H is planned on the
surface (``z_H = h(xy_H) - p / n_z``) and the pad centre follows the tilt the leg gives the pad,
``G = H + R e(a)``. H starts at the foothold at the touchdown and moves with the prescribed slip s
plus the pad's *rolling*: the material point of the pad at H moves at ``G' - w x (G - H)`` (w the
tibia's angular velocity), so a pad that does not slide beyond s has ``H' = s + w x o - o'``,
``o = G - H`` (the rolling velocity ``r = w x o - o'``: zero when the leg turns about an axis
through H, e.g. a level trunk on a level floor; up to 20 mm/s on the stairs, where the pitched
trunk tilts the coxa axes off the normal), integrated over each support run
(:func:`rolled_distance`). ``a`` and ``w`` depend on the IK solution, so G is the fixed point of
``G -> H(w) + R e(a(IK(G)))``, iterated on the support entries' positions, velocities and
accelerations together until they change by less than 1e-12 m, 1e-10 m/s and 1e-8 m/s^2
(:mod:`hexapod_pin.motion.rim_fixed_point`). ``e``'s derivatives follow from the tibia axis's (relative to the trunk,
:func:`~hexapod_pin.kinematics.tibia_axis_motion`, carried to G0 with the trunk's angular velocity
and acceleration); ``n`` is taken constant over a sample's neighbourhood (exact on planes and
stair treads). The swings are re-planned between the pad centres at the exact lift-off and
touchdown instants (second-order Taylor extrapolation from the nearest support sample), leaving
with the support's final pad-centre velocity and arriving with the touchdown velocity plus the
support's initial pad-centre velocity. The patch model (:mod:`hexapod_pin.contact.patch`)
assumes exactly this: H at depth p, the arms measured from G.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from hexapod_pin.errors import ParameterError
from hexapod_pin.kinematics import LegGeometry
from hexapod_pin.model.robot import LeggedRobot
from hexapod_pin.motion.anderson import Anderson
from hexapod_pin.motion.contacts import ContactSchedule
from hexapod_pin.motion.feet import FootMotion, phase_table, swing_samples
from hexapod_pin.motion.rim_fixed_point import (
    RimProblem,
    hermite_rolled,
    rim_offset_components,
    solve_pad_centres,
    support_entries,
    support_runs,
    surface_motion,
)
from hexapod_pin.scenario import Scenario
from hexapod_pin.terrain import Terrain
from hexapod_pin.trajectory import TrunkState, swing_apexes


class PadContact(NamedTuple):
    """The pad's radius R [m] and the contact law's depth p [m]."""

    radius: float
    depth: float


def pad_contact_of(robot: LeggedRobot) -> PadContact:
    """The robot's pad (``foot_model == "pad"``); ParameterError naming ``footholds.pad_contact``."""
    model = getattr(robot, "foot_model", "pad" if robot.params is not None else "point")
    if model != "pad" or robot.params is None:
        raise ParameterError("footholds.pad_contact", "rim", "'centre' for a robot without foot pads")
    return PadContact(0.5 * robot.params.foot_pad.diameter, robot.params.contact.penetration_depth)


def resolved_pad_contact(scenario: Scenario, robot: LeggedRobot, geometry: LegGeometry | None) -> str:
    """``footholds.pad_contact``, its default (None) resolved: ``"rim"`` for a robot with foot pads and
    the analytic leg IK (``geometry``), else ``"centre"`` (docs/validation.md, "The pad-rim default")."""
    if scenario.footholds.pad_contact is not None:
        return scenario.footholds.pad_contact
    has_pads = getattr(robot, "foot_model", "point") == "pad" and robot.params is not None
    return "rim" if has_pads and geometry is not None else "centre"


def rim_offset(axis: np.ndarray, axis_dot: np.ndarray, axis_ddot: np.ndarray, normal: np.ndarray,
               radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``G - H = R e`` and its two time derivatives (..., 3) for pad axes ``a`` (unit, G0) with
    their derivatives, over terrain normals ``n`` (constant): ``e = u / |u|``, ``u = n - (n.a) a``
    (zero where the pad is flat on the terrain, ``|u| < 1e-12``); :func:`~hexapod_pin.motion.
    rim_fixed_point.rim_offset_components` on (..., 3) arrays."""
    a, ad, add, n = (np.moveaxis(np.asarray(x, dtype=float), -1, 0) for x in (axis, axis_dot, axis_ddot, normal))
    o, od, odd = rim_offset_components(a, ad, add, n, radius)
    return np.moveaxis(o, 0, -1), np.moveaxis(od, 0, -1), np.moveaxis(odd, 0, -1)


def contact_points(terrain: Terrain, feet: FootMotion, depth: float) -> tuple[np.ndarray, ...]:
    """Contact points H (N,n,3) [m] on the terrain at the nominal feet's xy, at depth p, with their
    velocities and accelerations (the surface followed along the slip), and the normals there."""
    xy = feet.position[..., :2]
    points = surface_motion(terrain, xy, feet.velocity[..., :2], feet.acceleration[..., :2], depth)
    return (*points, terrain.normal(xy))


def rolled_distance(r: np.ndarray, rd: np.ndarray, support: np.ndarray, time: np.ndarray,
                    touchdown_times: dict[tuple[int, int], float]) -> np.ndarray:
    """``D(t) = int r dt`` (N,n,3) [m] from each support run's touchdown instant (``touchdown_times``
    by (leg, first sample), else the run's first sample), by the Hermite (Euler-Maclaurin) rule
    ``h/2 (r_k + r_k+1) + h^2/12 (r'_k - r'_k+1)`` (error O(h^5), :func:`~hexapod_pin.motion.
    rim_fixed_point.hermite_rolled`); zero in swing."""
    entries = support_entries(support, time, touchdown_times)
    out = np.zeros_like(r)
    k, leg = entries.sample, entries.leg
    out[k, leg] = hermite_rolled(r[k, leg].T, rd[k, leg].T, entries).T
    return out


def support_pad_centres(geometry: LegGeometry, pad: PadContact, terrain: Terrain, trunk: TrunkState,
                        feet: FootMotion, time: np.ndarray, *,
                        compiled: bool = True) -> tuple[tuple[np.ndarray, ...], ...]:
    """(G, G', G''), (H, H', H'') (N,n,3) on the support samples (swing entries: the nominal feet and
    their contact points) and the material slip velocity s at H (N,n,3) [m/s]. H starts at the
    touchdown's foothold and moves with the slip plus the pad's rolling, staying on the terrain at
    depth p; G = H + R e (the fixed point on the support entries alone,
    :func:`~hexapod_pin.motion.rim_fixed_point.solve_pad_centres`, in its compiled kernel unless
    ``compiled`` is false)."""
    nominal = contact_points(terrain, feet, pad.depth)
    touchdowns = {(e.leg - 1, e.step): e.time for e in feet.touchdowns}
    entries = support_entries(feet.support, time, touchdowns)
    k, leg = entries.sample, entries.leg
    problem = RimProblem(geometry, pad.radius, pad.depth, terrain, trunk,
                         (feet.position, feet.velocity, feet.acceleration), nominal[3], entries, time)
    start = np.stack([np.ascontiguousarray(x[k, leg].T) for x in nominal[:3]])
    centres, points = solve_pad_centres(problem, start, compiled=compiled)
    g = [feet.position.copy(), feet.velocity.copy(), feet.acceleration.copy()]
    h = [x.copy() for x in nominal[:3]]
    for i in range(3):
        g[i][k, leg] = centres[i].T
        h[i][k, leg] = points[i].T
    return (g[0], g[1], g[2]), (h[0], h[1], h[2]), (nominal[1],)


_Anderson = Anderson  # the fixed point's accelerator, by its former name


def _extrapolate(g: tuple[np.ndarray, ...], k: np.ndarray, leg: np.ndarray,
                 dt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pad centres and velocities (m, 3) at ``t_k + dt`` from samples k of legs ``leg`` (m,) (second-order
    Taylor)."""
    p, v, a = (x[k, leg] for x in g)
    dt = dt[:, None]
    return p + v * dt + 0.5 * a * dt * dt, v + a * dt


def _support_neighbours(support: np.ndarray, time: np.ndarray, leg: np.ndarray, t_start: np.ndarray,
                        t_end: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per swing (legs ``leg``, real times ``t_start``..``t_end``), its leg's last support sample at or before
    the lift-off and first at or after the touchdown (-1 where there is none)."""
    before, after = np.full(leg.size, -1), np.full(leg.size, -1)
    for i in np.unique(leg):
        mine = np.flatnonzero(leg == i)
        samples = np.flatnonzero(support[:, i])
        if samples.size == 0:
            continue
        t = time[samples]
        last = np.searchsorted(t, t_start[mine] + 1e-9, side="right") - 1
        first = np.searchsorted(t, t_end[mine] - 1e-9, side="left")
        before[mine] = np.where(last >= 0, samples[np.maximum(last, 0)], -1)
        after[mine] = np.where(first < samples.size, samples[np.minimum(first, samples.size - 1)], -1)
    return before, after


def replan_swings(scenario: Scenario, contacts: ContactSchedule, terrain: Terrain, time: np.ndarray,
                  feet: FootMotion, g: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
    """Feet (position, velocity, acceleration) with every swing between the support pad centres:
    from the pad centre at lift-off, leaving with its velocity, to the pad centre at touchdown,
    arriving with the touchdown event's velocity relative to the pad centre's support motion
    (the foot's velocity jump at touchdown is the event's velocity, as with ``"centre"``)."""
    table, pid = phase_table(contacts, time)
    start, end, v0 = table.start_point.copy(), table.end_point.copy(), np.zeros_like(table.start_point)
    arrival = table.touchdown_velocity.copy()
    j = np.flatnonzero(~table.support)
    legs = table.leg[j]
    before, after = _support_neighbours(feet.support, time, legs, table.t_start[j], table.t_end[j])
    has = before >= 0
    k = before[has]
    start[j[has]], v0[j[has]] = _extrapolate(g, k, legs[has], table.t_start[j[has]] - time[k])
    has = after >= 0
    k = after[has]
    end[j[has]], centre_velocity = _extrapolate(g, k, legs[has], table.t_end[j[has]] - time[k])
    arrival[j[has]] += centre_velocity  # the velocity jumps by the touchdown event's velocity
    swings = ~table.support
    apex = table.apex_z.copy()
    apex[swings] = swing_apexes(terrain, start[swings], end[swings], scenario.swing)
    table = table._replace(start_point=start, end_point=end, apex_z=apex, touchdown_velocity=arrival)
    pos, vel, acc = (x.copy() for x in g)
    mask, pos_s, vel_s, acc_s = swing_samples(scenario, table, pid, time, v0)
    mask &= ~feet.support  # the lift-off instants stay support samples (there the swing starts)
    keep = ~feet.support[~table.support[pid]]
    pos[mask], vel[mask], acc[mask] = pos_s[keep], vel_s[keep], acc_s[keep]
    return pos, vel, acc


def rim_contact_feet(scenario: Scenario, robot: LeggedRobot, geometry: LegGeometry, contacts: ContactSchedule,
                     terrain: Terrain, trunk: TrunkState, feet: FootMotion, time: np.ndarray) -> FootMotion:
    """The foot targets of the pad-rim contact for the trunk motion ``trunk``."""
    pad = pad_contact_of(robot)
    g, h, (material_slip,) = support_pad_centres(geometry, pad, terrain, trunk, feet, time)
    pos, vel, acc = replan_swings(scenario, contacts, terrain, time, feet, g)
    sup = feet.support[..., None]
    slip = np.where(sup, material_slip, 0.0)
    ground = np.where(sup, h[0], pos)[..., :2]
    return feet._replace(position=pos, velocity=vel, acceleration=acc, slip_velocity=slip, ground_xy=ground)


__all__ = ["PadContact", "contact_points", "pad_contact_of", "replan_swings", "resolved_pad_contact",
           "rim_contact_feet", "rim_offset", "rolled_distance", "support_pad_centres", "support_runs"]

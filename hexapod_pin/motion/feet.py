"""Plan stage 3, the feet: support (slip) and swing trajectories of every foot in G0 on the time grid.

A support phase holds its foot at the foothold plus the slip displacement
(:func:`~hexapod_pin.trajectory.slip_motion`); a swing goes from the lift-off point to the next
foothold (:func:`~hexapod_pin.trajectory.swing_motion`). Support intervals are closed: a lift-off
instant counts as support. Every non-initial support phase starting within the plan is a
:class:`~hexapod_pin.motion.motion_plan.TouchdownEvent` at its first support sample.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from hexapod_pin.motion.contacts import EPS, ContactSchedule, Phase
from hexapod_pin.motion.motion_plan import TouchdownEvent
from hexapod_pin.scenario import Scenario
from hexapod_pin.trajectory import slip_motion, swing_motion


class FootMotion(NamedTuple):
    """Stage 3's result, N samples, n legs, in G0: ``position`` (N,n,3) [m], ``velocity`` (N,n,3)
    [m/s], ``acceleration`` (N,n,3) [m/s^2] of the foot targets; ``support`` (N,n) bool;
    ``slip_velocity`` (N,n,3) [m/s] (zero in swing); ``foothold`` (N,n,3) [m] current (support) or
    next (swing) foothold; ``touchdowns`` sorted by (time, leg); ``ground_xy`` (N,n,2) [m]: where
    the terrain frame of each foot is taken (None: below the foot target; the pad-rim contact:
    below the contact point)."""

    position: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    support: np.ndarray
    slip_velocity: np.ndarray
    foothold: np.ndarray
    touchdowns: list[TouchdownEvent]
    ground_xy: np.ndarray | None = None


class _PhaseTable(NamedTuple):
    """Every leg's phases flattened (m phases): per phase its leg, kind, real times [s], points [m]
    and velocities [m/s] in G0, and the start point of the phase before it (its own if first)."""

    leg: np.ndarray
    support: np.ndarray
    initial: np.ndarray
    t_start: np.ndarray
    t_end: np.ndarray
    start_point: np.ndarray
    end_point: np.ndarray
    apex_z: np.ndarray
    touchdown_velocity: np.ndarray
    slip_peak: np.ndarray
    previous_start: np.ndarray
    previous_touchdown_velocity: np.ndarray


def _phase_table(contacts: ContactSchedule) -> _PhaseTable:
    rows: list[tuple[int, Phase, Phase]] = [
        (i, ph, leg[k - 1] if k > 0 else ph) for i, leg in enumerate(contacts.phases) for k, ph in enumerate(leg)
    ]
    legs, phases, previous = zip(*rows)

    def points(name: str, source: tuple[Phase, ...] = phases) -> np.ndarray:
        return np.array([getattr(ph, name) for ph in source], dtype=float).reshape(-1, 3)

    def scalars(name: str, dtype: type = float) -> np.ndarray:
        return np.array([getattr(ph, name) for ph in phases], dtype=dtype)

    return _PhaseTable(
        np.array(legs, dtype=int), scalars("support", bool), scalars("initial", bool), scalars("t_start"),
        scalars("t_end"), points("start_point"), points("end_point"), scalars("apex_z"),
        points("touchdown_velocity"), points("slip_peak"), points("start_point", previous),
        points("touchdown_velocity", previous),
    )


def _phase_index(contacts: ContactSchedule, table: _PhaseTable, time: np.ndarray) -> np.ndarray:
    """(N, n) index into the phase table of each leg's phase at each sample."""
    out = np.zeros((time.shape[0], len(contacts.phases)), dtype=int)
    first = 0
    for i, phases in enumerate(contacts.phases):
        starts = table.t_start[first:first + len(phases)]
        local = np.clip(np.searchsorted(starts, time + EPS, side="right") - 1, 0, len(phases) - 1)
        out[:, i] = first + local
        first += len(phases)
    return out


def _touchdowns(table: _PhaseTable, time: np.ndarray) -> list[TouchdownEvent]:
    """A TouchdownEvent at the first sample of every non-initial support phase within the plan."""
    later = np.flatnonzero(table.support & ~table.initial)
    steps = np.searchsorted(time, table.t_start[later] - EPS)
    events = [TouchdownEvent(int(table.leg[j]) + 1, int(step), float(table.t_start[j]),
                             table.previous_touchdown_velocity[j].copy())
              for j, step in zip(later, steps) if step < time.shape[0]]
    events.sort(key=lambda e: (e.time, e.leg))
    return events


def swing_samples(scenario: Scenario, table: _PhaseTable, pid: np.ndarray, time: np.ndarray,
                  start_velocity: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(mask (N,n), position, velocity, acceleration (m,3)) of the swing samples. ``start_velocity``
    (phases, 3) [m/s]: a lift-off velocity per phase, added over the rise by the Hermite term
    ``v0 r T h10(w)``, ``h10 = w - 2w^2 + w^3``, ``w = u / rise`` (None: lift-off at rest)."""
    swing = ~table.support[pid]
    j, ts = pid[swing], np.broadcast_to(time[:, None], pid.shape)[swing]
    duration = table.t_end[j] - table.t_start[j]
    u = (ts - table.t_start[j]) / duration
    motion = swing_motion(u, duration, table.start_point[j], table.end_point[j], table.apex_z[j],
                          table.touchdown_velocity[j], scenario.swing)
    pos, vel, acc = motion.position, motion.velocity, motion.acceleration
    if start_velocity is not None:
        rise = scenario.swing.rise
        w = np.clip(u / rise, 0.0, 1.0)
        v0 = start_velocity[j]
        pos = pos + (rise * duration * (w - 2.0 * w**2 + w**3))[:, None] * v0
        vel = vel + (1.0 - 4.0 * w + 3.0 * w**2)[:, None] * v0
        acc = acc + np.where(u < rise, (6.0 * w - 4.0) / (rise * duration), 0.0)[:, None] * v0
    return swing, pos, vel, acc


def phase_table(contacts: ContactSchedule, time: np.ndarray) -> tuple[_PhaseTable, np.ndarray]:
    """Every leg's phases flattened (made once per schedule), and the (N, n) phase index of each sample."""
    cached = contacts.derived.get("phase_table")
    if isinstance(cached, tuple) and cached[0] is contacts.phases:  # (a replaced schedule's phases: made anew)
        table = cached[1]
    else:
        table = _phase_table(contacts)
        for array in table:
            array.setflags(write=False)  # shared by every stage that asks
        contacts.derived["phase_table"] = (contacts.phases, table)
    return table, _phase_index(contacts, table, time)


def foot_motion(scenario: Scenario, contacts: ContactSchedule, time: np.ndarray) -> FootMotion:
    """Stage 3: every foot's target motion, support mask, footholds and touchdown events."""
    table, pid = phase_table(contacts, time)
    t = np.broadcast_to(time[:, None], pid.shape)
    pos, vel, acc = (np.zeros(pid.shape + (3,)) for _ in range(3))
    support = table.support[pid]
    j, ts = pid[support], t[support]
    duration = np.maximum(np.minimum(table.t_end[j], contacts.t_last) - table.t_start[j], 0.0)
    u = np.divide(ts - table.t_start[j], duration, out=np.ones_like(ts), where=duration > 0)
    slip = slip_motion(u, duration, table.slip_peak[j], scenario.slip.ramp_fraction)
    pos[support], vel[support], acc[support] = table.start_point[j] + slip.position, slip.velocity, slip.acceleration
    swing, pos[~support], vel[~support], acc[~support] = swing_samples(scenario, table, pid, time)
    slip_vel = np.where(support[..., None], vel, 0.0)
    foothold = np.where(support[..., None], table.start_point[pid], table.end_point[pid])
    lifting = swing & (np.abs(t - table.t_start[pid]) <= EPS)  # the lift-off instant counts as support
    foothold[lifting] = table.previous_start[pid[lifting]]
    return FootMotion(pos, vel, acc, support | lifting, slip_vel, foothold, _touchdowns(table, time))


__all__ = ["FootMotion", "foot_motion", "phase_table", "swing_samples"]

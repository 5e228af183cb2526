"""Before a run: what it will cost, and whether the terrain is long enough for the walk.

:func:`estimate` predicts, from the scenario alone (no planning), the number of plan samples and
result rows (each touchdown instant adds ``IMPACT_SAMPLES`` impact sub-samples), the peak memory and
the size of the output folder. The per-sample figures are counted from the arrays the plan and the
results hold (8-byte floats), with the text and figure sizes measured on the built-in scenarios
(results.csv about 9.5 bytes per column and row, results.npz about a fifth of that, the SVG
figures about 0.4 kB per row): they are estimates within a factor of about two, meant to tell a
one-second run from an hour-long one. :func:`check_budget` refuses a run above
:data:`MAX_MEMORY_BYTES` or :data:`MAX_OUTPUT_BYTES` (or :data:`MAX_ROWS`) unless forced, naming
the bound and ``--force``.

:func:`check_terrain_extent` compares the walk with a staircase's extent: the trunk travels
``speed (n_cycles T_c - T_s / 2)`` along the slope; its centre must end over the stair (before the
end of the last tread), else the trunk, which follows the stair's slope, climbs away from the feet
on the flat top and the leg IK fails late in the run (Case I: 8 cycles on the 10 steps run, 9 fail
at t = 23.75 s). The message names both ``n_cycles`` and ``terrain.n_steps``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

from hexapod_pin.errors import ParameterError

if TYPE_CHECKING:
    from hexapod_pin.scenario import Scenario

#: Refusal bounds of :func:`check_budget` (``--force`` runs anyway).
MAX_MEMORY_BYTES = 4e9
MAX_OUTPUT_BYTES = 1e9
MAX_ROWS = 2_000_000
#: Measured on the built-in runs (module docstring).
CSV_BYTES_PER_VALUE = 9.5
NPZ_OVER_CSV = 0.2
SVG_BYTES_PER_ROW = 400.0
#: Copies of the result rows alive at the peak (the table, the Results, results.csv's columns and text).
RESULT_COPIES = 3.0


@dataclass(frozen=True)
class Estimate:
    """What a run will produce: plan samples, result rows, peak memory [B], output size [B]."""

    samples: int
    rows: int
    memory_bytes: float
    output_bytes: float

    def describe(self) -> str:
        impact = self.rows - self.samples
        return (f"{self.samples} steps (+{impact} impact sub-samples), about {_size(self.memory_bytes)} of "
                f"memory and {_size(self.output_bytes)} of output")


def _size(n: float) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{n:.0f} B"


def _landings_per_cycle(scenario: Scenario) -> int:
    """Distinct touchdown instants per gait cycle (legs landing together share one impact window)."""
    from hexapod_pin.gait import GaitSchedule

    if scenario.gait.is_standing:
        return 0
    schedule = GaitSchedule(scenario.gait, scenario.cycle_time)
    times = {round(e.time / scenario.cycle_time % 1.0, 6) for e in schedule.events(3.0 * scenario.cycle_time)
             if e.kind == "touchdown"}
    return max(len(times), 1)


def estimate(scenario: Scenario, *, plots: bool = True) -> Estimate:
    """The :class:`Estimate` of ``scenario`` (module docstring)."""
    from hexapod_pin.impact import IMPACT_SAMPLES

    n_legs = int(scenario.gait.n_legs)
    n_joints = 3 * n_legs  # the hexapod and the zoo robots: three joints per leg
    samples = int(math.floor(scenario.walking_time / scenario.time_step)) + 2
    landings = _landings_per_cycle(scenario) * (scenario.n_cycles + 1)
    rows = samples + IMPACT_SAMPLES * landings
    nq, nv = n_joints + 7, n_joints + 6
    plan_floats = nq + 2 * nv + 30 + n_legs * (9 + 9 + 3 + 3 + 1) + n_legs * 9  # + the patch-moment maps
    row_floats = n_legs * (9 + 2) + 2 * n_joints + 6
    columns = 1 + n_legs * 11 + 3 * n_joints + 4
    csv = CSV_BYTES_PER_VALUE * columns * rows
    memory = 8.0 * (plan_floats * samples + RESULT_COPIES * row_floats * rows) + 2.0 * csv + 150e6
    output = csv * (1.0 + NPZ_OVER_CSV) + (SVG_BYTES_PER_ROW * rows + 2e6 if plots else 0.0) + 3e6
    return Estimate(samples, rows, memory, output)


def check_budget(est: Estimate, *, force: bool = False) -> None:
    """Refuse (ParameterError naming the bound and ``--force``) a run above the stated bounds."""
    if force:
        return
    for what, value, bound, show in (("memory", est.memory_bytes, MAX_MEMORY_BYTES, _size),
                                     ("output size", est.output_bytes, MAX_OUTPUT_BYTES, _size),
                                     ("result rows", est.rows, MAX_ROWS, str)):
        if value > bound:
            raise ParameterError("time_step / n_cycles", est.describe(),
                                 f"a run within the bound of {show(bound)} {what} (estimated {show(value)}); "
                                 "raise time_step, lower n_cycles, or pass --force to run anyway")


def check_terrain_extent(scenario: Scenario) -> None:
    """Refuse a walk longer than its staircase (module docstring), naming n_cycles and terrain.n_steps."""
    terrain = scenario.terrain
    if terrain.kind != "staircase" or scenario.path.kind != "straight" or scenario.motion.speed == 0.0:
        return
    along = math.cos(math.atan2(terrain.step_height, terrain.step_breadth)) * scenario.motion.speed
    start_y = scenario.initial.trunk_position[1] if scenario.initial.trunk_position is not None else 0.0
    end_y = start_y + along * (scenario.n_cycles * scenario.cycle_time - scenario.start_offset)
    stair_end = terrain.start + terrain.n_steps * terrain.step_breadth
    if end_y <= stair_end:
        return
    fits = max(int(math.floor(((stair_end - start_y) / along + scenario.start_offset) / scenario.cycle_time)), 0)
    needed = math.ceil((end_y - terrain.start) / terrain.step_breadth)
    raise ParameterError("n_cycles", scenario.n_cycles,
                         f"a walk that stays on the staircase: with terrain.n_steps = {terrain.n_steps} the trunk "
                         f"would end at y = {end_y:.2f} m, past the last tread (y = {stair_end:.2f} m); use "
                         f"n_cycles <= {fits} or terrain.n_steps >= {needed}")

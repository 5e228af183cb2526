"""Figures of a run, read only from a :class:`~hexapod_pin.results.Results` (so they work from saved files).

One function per figure, each returning a :class:`matplotlib.figure.Figure` (built without
pyplot, so no global state and no GUI backend is involved), and :func:`plot_all` writing them
as PNG and SVG, each file atomically.

* :func:`plot_normal_forces` — the paper's Fig. 4: normal foot force ``F_z`` [N] in G0 per leg.
* :func:`plot_force_sums` — Fig. 5: sums over the feet of ``F_x, F_y, F_z`` [N] and
  ``T_x, T_y, T_z`` [N m] in G0, with the robot's weight on the ``Sum F_z`` panel.
* :func:`plot_joint_torques` — Fig. 6: joint torques [N m] per leg, with the +-torque limit.
* :func:`plot_joint_power` — joint mechanical power torque x rate [W] per leg.
* :func:`plot_energy` — cumulative actuator energy (integral of |power|) [J] per leg and in total.
* :func:`plot_friction_utilisation` — ``|F_t| / (f mu F_n)`` [-] per support foot, drawn only
  when the Results carry ``friction_utilisation`` (see :func:`figure_stems`).

Per-leg figures have one panel per leg in the paper's layout: for the hexapod three rows
(front, middle, rear) by two columns (left = odd legs, right = even legs), so panels (a)..(f)
read legs 1..6 in reading order. Support phases (``results.support``) are shaded grey on every
per-leg panel, touchdown impact windows (``results.in_impact``, or any leg's for the sum panels)
are shaded red. Line order on each Axes (what tests read back with ``ax.get_lines()``):

* Fig. 4 panel k: ``[F_z of leg k]``.
* Fig. 5 panels (Fx, Fy, Fz, Tx, Ty, Tz): ``[the sum]``; the ``Sum F_z`` panel adds ``[weight]``.
* Fig. 6 panel k: ``[tau of each joint of leg k, in joint order]`` then ``+limit, -limit`` per
  distinct limit value when ``results.metadata["torque_limit"]`` is present.
* power panel k: ``[P of each joint of leg k]``; energy: ``[cumulative E of each leg..., total]``.
* friction utilisation panel k: ``[utilisation of leg k, the level 1]``.
"""

from __future__ import annotations

import os
import time as _time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

from hexapod_pin.errors import ParameterError, SolverError
from hexapod_pin.io import atomic_path, ensure_writable_dir
from hexapod_pin.results import Results, require_results

if TYPE_CHECKING:  # pragma: no cover - matplotlib: imported when a figure is drawn (_figure)
    from multiprocessing.connection import Connection
    from multiprocessing.context import ForkContext
    from multiprocessing.process import BaseProcess

    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

SUPPORT_COLOR = "0.85"
IMPACT_COLOR = "tab:red"
LIMIT_COLOR = "tab:red"
WEIGHT_COLOR = "k"
FORMATS: tuple[str, ...] = ("png", "svg")
_DPI = 110


# ---------------------------------------------------------------------- helpers
def _figure(figsize: tuple[float, float]) -> Figure:
    """A new figure (no pyplot); matplotlib is imported here, not with this module (the CLI's --no-plots)."""
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, dpi=_DPI)


def _line_handle(**style: Any) -> Line2D:  # Any: matplotlib's Line2D keywords
    """A legend handle: a line with no data."""
    from matplotlib.lines import Line2D

    return Line2D([], [], **style)


def _patch_handle(**style: Any) -> Patch:  # Any: matplotlib's Patch keywords
    """A legend handle: a filled patch."""
    from matplotlib.patches import Patch

    return Patch(**style)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Index ranges ``[start, stop]`` (inclusive) of the True runs of a 1-D bool mask."""
    mask = np.asarray(mask, dtype=bool)
    if mask.size == 0:
        return []
    padded = np.concatenate(([False], mask, [False])).astype(np.int8)
    edges = np.flatnonzero(np.diff(padded))
    return [(int(a), int(b) - 1) for a, b in zip(edges[::2], edges[1::2])]


def _half_step(time: np.ndarray) -> float:
    """Half the plan's time step [s]: the median step over the steps longer than 1 % of the longest
    (the touchdown impact sub-samples, ~25 us apart, would otherwise set it)."""
    if time.size < 2:
        return 0.0
    d = np.diff(time)
    d = d[d > 0.01 * d.max()]
    return 0.5 * float(np.median(d)) if d.size else 0.0


def _shade(ax, time: np.ndarray, mask: np.ndarray, color: str, alpha: float, zorder: float = 0.0):
    """Shade the time spans where ``mask`` is True (each sample covers half a plan step either side)
    as one collection (one artist per mask, not one per span); return it (or None if nothing)."""
    if time.size == 0:
        return None
    half = _half_step(time)
    spans = []
    for a, b in _runs(mask):
        x0, x1 = max(time[a] - half, time[0]), min(time[b] + half, time[-1])
        spans.append((x0, max(x1 - x0, 0.0)))
    if not spans:
        return None
    return ax.broken_barh(spans, (0.0, 1.0), transform=ax.get_xaxis_transform(), facecolors=color, alpha=alpha,
                          lw=0, zorder=zorder)


#: Impact peaks are clipped (and annotated) when they exceed the range outside impacts this many times.
CLIP_FACTOR = 1.5
#: Peak labels this close (fraction of the time axis) to the right edge are placed left of their marker.
LABEL_FLIP_FRACTION = 0.15


def _focus_on_support(ax, time: np.ndarray, series: Sequence[np.ndarray], impact: np.ndarray,
                      extra: Sequence[float] = ()) -> bool:
    """Scale the y axis to the data outside the impact windows when the impact spikes would squash it.

    The touchdown impacts last ~0.3 ms and reach several times the support-phase values; if the
    full range is more than :data:`CLIP_FACTOR` times the range outside impacts (plus ``extra``
    levels, e.g. the torque limits), the axis shows the latter with a margin and each clipped
    spike gets a marker at the axis edge labelled with its peak value. The line data stay complete.
    Returns whether it clipped.
    """
    impact = np.asarray(impact, dtype=bool)
    if time.size < 2 or not impact.any() or impact.all():
        return False
    data = np.column_stack([np.asarray(s, dtype=float) for s in series])
    inner = data[~impact]
    levels = np.asarray(list(extra), dtype=float)
    lo = min(float(inner.min()), *(levels.tolist() or [np.inf]))
    hi = max(float(inner.max()), *(levels.tolist() or [-np.inf]))
    full_lo, full_hi = min(lo, float(data.min())), max(hi, float(data.max()))
    span = max(hi - lo, 1e-9)
    if (full_hi - full_lo) <= CLIP_FACTOR * span:
        return False
    pad = 0.12 * span
    ylo, yhi = lo - pad, hi + pad
    ax.set_ylim(ylo, yhi)
    up: list[float] = []
    down: list[float] = []
    t_span = max(float(time[-1] - time[0]), 1e-12)
    for a, b in _runs(impact):
        seg = data[a:b + 1]
        # labels in the right-hand part of the axis go to the left of their marker (not off the figure)
        right = (time[a] - time[0]) / t_span > 1.0 - LABEL_FLIP_FRACTION
        for value, edge, va, marks in ((seg.max(), yhi, "top", up), (seg.min(), ylo, "bottom", down)):
            if (value > yhi) if marks is up else (value < ylo):
                marks.append(float(time[a]))
                ax.annotate(f"{value:.3g}", (time[a], edge), xytext=(-3 if right else 3, -2 if va == "top" else 2),
                            textcoords="offset points", fontsize=6, color=IMPACT_COLOR, va=va,
                            ha="right" if right else "left")
    for xs, edge, marker in ((up, yhi, "^"), (down, ylo, "v")):
        if xs:  # a collection, not a line: ax.get_lines() keeps only the data
            ax.scatter(xs, [edge] * len(xs), marker=marker, color=IMPACT_COLOR, s=16, clip_on=False, zorder=5)
    return True


def _leg_grid(n_legs: int) -> tuple[int, int]:
    """Rows x columns of the per-leg panels: pairs (left, right) per row when the count is even."""
    if n_legs % 2 == 0 and n_legs > 1:
        return n_legs // 2, 2
    return n_legs, 1


def _leg_figure(results: Results, title: str) -> tuple[Figure, list]:
    rows, cols = _leg_grid(len(results.leg_names))
    fig = _figure(figsize=(5.2 * cols + 1.0, 2.3 * rows + 1.2))
    _margins(fig, rows, cols)
    axes = fig.subplots(rows, cols, sharex=True, squeeze=False).ravel().tolist()
    fig.suptitle(title, fontsize=12)
    return fig, axes


def _margins(fig: Figure, rows: int = 1, cols: int = 1, left: float = 0.75, right: float = 0.2, top: float = 0.55,
             bottom: float = 0.8, wspace: float = 0.75, hspace: float = 0.4) -> None:
    """Fixed subplot margins, in inches (a layout engine costs ~40 % of the drawing time):
    ``left/right/top/bottom`` edges, ``wspace/hspace`` gaps between the ``rows x cols`` panels."""
    w, h = fig.get_size_inches()
    aw = (w - left - right - (cols - 1) * wspace) / cols
    ah = (h - top - bottom - (rows - 1) * hspace) / rows
    fig.subplots_adjust(left=left / w, right=1.0 - right / w, top=1.0 - top / h, bottom=bottom / h,
                        wspace=wspace / aw, hspace=hspace / ah)


def _bottom_legend(fig: Figure, handles: Sequence[Artist]) -> None:
    fig.legend(handles=handles, loc="lower center", bbox_to_anchor=(0.5, 0.0), ncol=min(len(handles), 7),
               fontsize=8, frameon=False)


def _panel_letter(k: int) -> str:
    return f"({chr(ord('a') + k)})" if k < 26 else f"({k + 1})"


def _finish_time_axes(axes: Sequence[Axes], time: np.ndarray, cols: int) -> None:
    for ax in axes[-cols:]:
        ax.set_xlabel("time t [s]")
    for ax in axes:
        if time.size:
            ax.set_xlim(time[0], time[-1])
        ax.grid(True, lw=0.4, alpha=0.6)
        ax.tick_params(labelsize=8)


def _clipped_handle() -> Line2D:
    return _line_handle(marker="^", color=IMPACT_COLOR, ls="none", ms=5, label="impact peak beyond the axis (value)")


def _phase_legend(fig: Figure, extra: Sequence[Artist] = (), clipped: bool = False) -> None:
    handles: list[Artist] = list(extra) + [
        _patch_handle(color=SUPPORT_COLOR, label="support phase"),
        _patch_handle(color=IMPACT_COLOR, alpha=0.35, label="impact window"),
    ]
    if clipped:
        handles.append(_clipped_handle())
    _bottom_legend(fig, handles)


def leg_joint_indices(results: Results) -> list[np.ndarray]:
    """Per leg, the indices into ``results.joint_names`` of its joints.

    A joint belongs to the leg whose name prefixes it (``leg1_coxa`` -> ``leg1``); if the names
    do not follow that pattern the joints are split evenly, in order, over the legs.
    """
    legs, joints = results.leg_names, results.joint_names
    groups = [np.array([j for j, name in enumerate(joints) if name.startswith(f"{leg}_")], dtype=int)
              for leg in legs]
    if sum(g.size for g in groups) == len(joints) and all(g.size for g in groups):
        return groups
    if len(joints) % max(len(legs), 1) == 0:
        per = len(joints) // len(legs)
        return [np.arange(k * per, (k + 1) * per) for k in range(len(legs))]
    raise ParameterError("results.joint_names", list(joints), f"joints that can be grouped over {len(legs)} legs")


JOINT_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:olive")


def _joint_handles(results: Results, groups: list[np.ndarray], colors: Sequence[str]) -> list[Line2D]:
    """Legend entries of the joint types (the same colours on every leg's panel)."""
    handles: list[Line2D] = []
    seen: list[str] = []
    for leg, g in zip(results.leg_names, groups):
        for c, j in enumerate(g):
            label = _joint_label(results, int(j), leg)
            if label not in seen:
                seen.append(label)
                handles.append(_line_handle(color=colors[c % len(colors)], lw=1.5, label=label))
    return handles


def _joint_label(results: Results, j: int, leg: str) -> str:
    name = results.joint_names[j]
    return name[len(leg) + 1:] if name.startswith(f"{leg}_") else name


def torque_limits(results: Results) -> np.ndarray | None:
    """``|tau|`` bound per joint [N m] from ``results.metadata["torque_limit"]`` (scalar or per joint)."""
    raw = results.metadata.get("torque_limit")
    if raw is None:
        return None
    lim = np.asarray(raw, dtype=float).ravel()
    m = len(results.joint_names)
    if lim.size == 1:
        lim = np.full(m, float(lim[0]))
    if lim.shape != (m,) or not np.all(np.isfinite(lim)) or np.any(lim <= 0.0):
        raise ParameterError("results.metadata.torque_limit", raw, f"a positive number or {m} positive numbers [N m]")
    return lim


def cumulative_energy(results: Results) -> np.ndarray:
    """Cumulative actuator energy per joint, trapezoid integral of |power| from t0 [J], shape (N, m).

    Its last row equals :attr:`Results.energy_per_joint`.
    """
    p = np.abs(results.joint_power)
    out = np.zeros_like(p)
    if results.n_steps > 1:
        dt = np.diff(results.time)[:, None]
        out[1:] = np.cumsum(0.5 * (p[1:] + p[:-1]) * dt, axis=0)
    return out


# ---------------------------------------------------------------------- figures
def plot_normal_forces(results: Results) -> Figure:
    """Paper Fig. 4: normal ground force ``F_z`` [N] on each foot in G0 (QP part + impact), one panel per leg."""
    t = results.time
    fig, axes = _leg_figure(results, "Normal foot forces $F_{iz}^{G_0}$ (Fig. 4)")
    clipped = False
    for k, (ax, leg) in enumerate(zip(axes, results.leg_names)):
        _shade(ax, t, results.support[:, k], SUPPORT_COLOR, 1.0)
        _shade(ax, t, results.in_impact[:, k], IMPACT_COLOR, 0.35)
        ax.plot(t, results.foot_force_in_world[:, k, 2], color="tab:blue", lw=1.2, label="$F_z$")
        clipped |= _focus_on_support(ax, t, [results.foot_force_in_world[:, k, 2]], results.any_impact)
        ax.set_title(f"{_panel_letter(k)} {leg}", fontsize=10)
        ax.set_ylabel("$F_z$ [N]")
    _finish_time_axes(axes, t, _leg_grid(len(results.leg_names))[1])
    _phase_legend(fig, clipped=clipped)
    return fig


def plot_force_sums(results: Results) -> Figure:
    """Paper Fig. 5: sums over the feet of the forces [N] and foot-pad moments [N m] in G0.

    Panels (a)..(f): Sum F_x, F_y, F_z, T_x, T_y, T_z. The Sum F_z panel also shows the
    robot's weight ``results.weight`` [N] (the sum balances it outside impacts).
    """
    t = results.time
    fig = _figure(figsize=(14.0, 6.4))
    _margins(fig, 2, 3, left=0.8, wspace=0.85)
    axes = fig.subplots(2, 3, sharex=True).ravel().tolist()
    fig.suptitle("Sums of the feet forces and moments in $G_0$ (Fig. 5)", fontsize=12)
    forces, moments = results.force_sum_in_world, results.moment_sum_in_world
    impact = results.any_impact
    clipped = False
    for a in range(6):
        ax = axes[a]
        data = forces[:, a] if a < 3 else moments[:, a - 3]
        sym = "F" if a < 3 else "T"
        unit = "N" if a < 3 else "N m"
        _shade(ax, t, impact, IMPACT_COLOR, 0.35)
        ax.plot(t, data, color="tab:blue", lw=1.2, label=f"$\\Sigma {sym}_{'xyz'[a % 3]}$")
        if a == 2:
            ax.axhline(results.weight, color=WEIGHT_COLOR, ls="--", lw=1.0, label=f"weight {results.weight:.1f} N")
            ax.legend(fontsize=8, loc="lower right")
        clipped |= _focus_on_support(ax, t, [data], impact, extra=[results.weight] if a == 2 else ())
        ax.set_title(f"{_panel_letter(a)} $\\Sigma {sym}_{{i{'xyz'[a % 3]}}}$", fontsize=10)
        ax.set_ylabel(f"$\\Sigma {sym}_{'xyz'[a % 3]}$ [{unit}]")
    _finish_time_axes(axes, t, 3)
    handles: list[Artist] = [_patch_handle(color=IMPACT_COLOR, alpha=0.35, label="impact window (any leg)")]
    if clipped:
        handles.append(_clipped_handle())
    _bottom_legend(fig, handles)
    return fig


def _joint_panels(results: Results, title: str, series: np.ndarray, ylabel: str,
                  limits: np.ndarray | None = None) -> Figure:
    """Six (n) per-leg panels of a joint quantity ``series`` (N, m): phases shaded, +-limits dotted."""
    t = results.time
    groups = leg_joint_indices(results)
    fig, axes = _leg_figure(results, title)
    colors = JOINT_COLORS
    clipped = False
    for k, (ax, leg) in enumerate(zip(axes, results.leg_names)):
        _shade(ax, t, results.support[:, k], SUPPORT_COLOR, 1.0)
        _shade(ax, t, results.in_impact[:, k], IMPACT_COLOR, 0.35)
        for c, j in enumerate(groups[k]):
            ax.plot(t, series[:, j], color=colors[c % len(colors)], lw=1.1, label=_joint_label(results, int(j), leg))
        levels: list[float] = []
        if limits is not None:
            for lim in np.unique(limits[groups[k]]):
                ax.axhline(lim, color=LIMIT_COLOR, ls=":", lw=1.0)
                ax.axhline(-lim, color=LIMIT_COLOR, ls=":", lw=1.0)
                levels += [float(lim), -float(lim)]
        clipped |= _focus_on_support(ax, t, [series[:, j] for j in groups[k]], results.any_impact, extra=levels)
        ax.set_title(f"{_panel_letter(k)} {leg}", fontsize=10)
        ax.set_ylabel(ylabel)
    _finish_time_axes(axes, t, _leg_grid(len(results.leg_names))[1])
    extra = _joint_handles(results, groups, colors)
    if limits is not None:
        extra.append(_line_handle(color=LIMIT_COLOR, ls=":", label=r"$\pm$ torque limit"))
    _phase_legend(fig, extra, clipped=clipped)
    return fig


def plot_joint_torques(results: Results) -> Figure:
    """Paper Fig. 6: joint torques [N m] of each leg (its joints in order), with +-limit lines."""
    return _joint_panels(results, "Joint torques (Fig. 6)", results.joint_torque, r"$\tau$ [N m]",
                         torque_limits(results))


def plot_joint_power(results: Results) -> Figure:
    """Mechanical joint power ``tau * qdot`` [W] of each leg's joints (positive = actuator does work)."""
    return _joint_panels(results, "Joint power $P = \\tau\\,\\dot q$", results.joint_power, "P [W]")


def plot_energy(results: Results) -> Figure:
    """Cumulative actuator energy, integral of |P| [J], per leg (sum of its joints) and in total."""
    t = results.time
    groups = leg_joint_indices(results)
    cum = cumulative_energy(results)
    fig = _figure(figsize=(8.0, 4.6))
    _margins(fig, top=0.4, bottom=0.55)
    ax = fig.subplots()
    _shade(ax, t, results.any_impact, IMPACT_COLOR, 0.2)
    for k, leg in enumerate(results.leg_names):
        ax.plot(t, cum[:, groups[k]].sum(axis=1), lw=1.1, label=leg)
    ax.plot(t, cum.sum(axis=1), color="k", lw=1.8, label=f"total ({results.total_energy:.2f} J)")
    ax.set_title(r"Cumulative actuator energy $\int |\tau\,\dot q|\,dt$")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("E [J]")
    if t.size:
        ax.set_xlim(t[0], t[-1])
    ax.grid(True, lw=0.4, alpha=0.6)
    handles = [*ax.get_legend_handles_labels()[0]]
    if results.any_impact.any():
        handles.append(_patch_handle(color=IMPACT_COLOR, alpha=0.2, label="impact window (any leg)"))
    ax.legend(handles=handles, fontsize=8, loc="upper left")
    return fig


def plot_friction_utilisation(results: Results) -> Figure:
    """Friction utilisation ``|F_t| / (f mu F_n)`` [-] of each support foot (NaN, not drawn, off support);
    the level 1 is the friction pyramid the QP allows."""
    if results.friction_utilisation is None:
        raise ParameterError("results.friction_utilisation", None, "a computed friction utilisation (N, n legs)")
    t = results.time
    u = results.friction_utilisation
    fig, axes = _leg_figure(results, "Friction utilisation $|F_t| / (f \\mu F_n)$")
    for k, (ax, leg) in enumerate(zip(axes, results.leg_names)):
        _shade(ax, t, results.support[:, k], SUPPORT_COLOR, 1.0)
        _shade(ax, t, results.in_impact[:, k], IMPACT_COLOR, 0.35)
        ax.plot(t, u[:, k], color="tab:blue", lw=1.1)
        ax.axhline(1.0, color=LIMIT_COLOR, ls=":", lw=1.0)
        finite = u[:, k][np.isfinite(u[:, k])]
        ax.set_ylim(0.0, max(1.1, 1.05 * float(finite.max())) if finite.size else 1.1)
        ax.set_title(f"{_panel_letter(k)} {leg}", fontsize=10)
        ax.set_ylabel("utilisation [-]")
    _finish_time_axes(axes, t, _leg_grid(len(results.leg_names))[1])
    extra = [_line_handle(color="tab:blue", lw=1.5, label="utilisation"),
             _line_handle(color=LIMIT_COLOR, ls=":", label="friction pyramid (1)")]
    _phase_legend(fig, extra)
    return fig


#: Figures drawn only when the Results hold the series they show: stem -> Results attribute.
OPTIONAL_FIGURES: dict[str, str] = {"friction_utilisation": "friction_utilisation"}


def figure_stems(results: Results) -> list[str]:
    """The stems of :data:`FIGURES` that :func:`plot_all` draws for ``results`` (optional ones when present)."""
    return [s for s in FIGURES if s not in OPTIONAL_FIGURES or getattr(results, OPTIONAL_FIGURES[s]) is not None]


#: Figure builders of :func:`plot_all`, by file stem.
FIGURES: dict[str, Callable[[Results], Figure]] = {
    "fig4_normal_forces": plot_normal_forces,
    "fig5_force_moment_sums": plot_force_sums,
    "fig6_joint_torques": plot_joint_torques,
    "joint_power": plot_joint_power,
    "energy": plot_energy,
    "friction_utilisation": plot_friction_utilisation,
}


def save_figure(fig: Figure, path: str | Path) -> Path:
    """Write ``fig`` to ``path`` atomically, format from the suffix (png/svg/pdf)."""
    path = Path(path)
    fmt = path.suffix.lstrip(".").lower()
    if fmt not in ("png", "svg", "pdf"):
        raise ParameterError("path", str(path), "a .png, .svg or .pdf file name")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=fmt)
    return path


def _check_formats(formats: Sequence[str]) -> None:
    for fmt in formats:
        if fmt not in ("png", "svg", "pdf"):
            raise ParameterError("formats", fmt, "png, svg or pdf")


def _render(results: Results, out: Path, stems: Sequence[str], formats: Sequence[str]) -> list[Path]:
    paths: list[Path] = []
    for stem in stems:
        fig = FIGURES[stem](results)
        for fmt in formats:
            paths.append(save_figure(fig, out / f"{stem}.{fmt}"))
        fig.clear()
    return paths


def plot_all(results: Results, out_dir: str | Path, formats: Sequence[str] = FORMATS, *,
             jobs: int = 1) -> list[Path]:
    """Write every figure of :data:`FIGURES` into ``out_dir`` in each format; return the paths written.

    Each file is written atomically (complete or absent). The layout is solved once per figure
    (on its first format). ``jobs > 1`` renders the figures in that many forked child processes
    (Linux; elsewhere in this process). About 0.3 s per figure and format in one process.
    """
    require_results(results)
    out = ensure_writable_dir(out_dir)
    _check_formats(formats)
    stems = figure_stems(results)
    ctx = _fork_context() if jobs > 1 else None
    if ctx is None:
        return _render(results, out, stems, formats)
    return _PlotJob(ctx, results, out, formats, jobs).result()


def _fork_context() -> ForkContext | None:
    import multiprocessing

    try:
        return multiprocessing.get_context("fork")
    except ValueError:  # pragma: no cover - no fork on this platform
        return None


#: A worker's reply: ("ok", the paths written) or ("error", the message).
_Reply = tuple[str, "list[str] | str"]


def _render_job(results: Results, out: str, stems: list[str], formats: list[str]) -> _Reply:
    """Child-process body: ("ok", paths) or ("error", message) (hexapod errors do not pickle)."""
    try:
        return "ok", [str(p) for p in _render(results, Path(out), stems, formats)]
    except Exception as exc:  # noqa: BLE001 - re-raised in the parent as a HexapodError
        return "error", f"{type(exc).__name__}: {exc}"


def _worker(conn: Connection, results: Results, out: str, stems: list[str], formats: list[str]) -> None:
    """Forked worker: default signal handlers, SIGTERM when the parent dies, one reply on ``conn``."""
    from hexapod_pin.lifecycle import reset_signals_in_child

    reset_signals_in_child()
    try:
        conn.send(_render_job(results, out, stems, formats))
    finally:
        conn.close()


class _PlotJob:
    """Figures rendering in forked child processes; :meth:`result` waits and returns the paths.

    The children inherit ``results`` through fork (nothing is pickled on the way in) and send one
    reply each through a pipe. :meth:`close` (also run by :meth:`result`, and by the caller on an
    error or a signal) terminates and reaps every child still running, so none outlives the job.
    """

    def __init__(self, ctx: ForkContext, results: Results, out: Path, formats: Sequence[str], jobs: int) -> None:
        import matplotlib.figure  # noqa: F401 - once here, not in every forked child

        from hexapod_pin.lifecycle import signals_deferred

        stems = figure_stems(results)
        # the two heaviest figures first, spread round-robin over the workers
        order = sorted(stems, key=lambda s: s == "energy")
        jobs = max(1, min(jobs, len(stems)))
        self._procs: list[BaseProcess] = []
        self._conns: list[Connection] = []
        try:
            for w in range(jobs):
                receiver, sender = ctx.Pipe(duplex=False)
                proc = ctx.Process(target=_worker, args=(sender, results, str(out), order[w::jobs], list(formats)),
                                   daemon=True, name=f"hexapod-plot-{w}")
                self._conns.append(receiver)
                # the child starts with the signals blocked, so none reaches the parent's raising
                # handler before _worker resets it (it would print a traceback from the child)
                with signals_deferred():
                    proc.start()
                self._procs.append(proc)
                sender.close()
        except BaseException:
            self.close()
            raise

    def result(self) -> list[Path]:
        try:
            outcomes = []
            for proc, conn in zip(self._procs, self._conns):
                try:
                    outcomes.append(conn.recv())
                except EOFError:
                    proc.join(timeout=5)
                    raise SolverError(f"plotting failed: worker {proc.name} died (exit code {proc.exitcode})") from None
        finally:
            self.close()
        paths: list[Path] = []
        for kind, value in outcomes:
            if kind != "ok":
                raise SolverError(f"plotting failed: {value}")
            paths += [Path(p) for p in value]
        order = {stem: i for i, stem in enumerate(FIGURES)}
        return sorted(paths, key=lambda p: (order.get(p.stem, len(order)), p.suffix))

    def close(self) -> None:
        """Terminate (then kill) the children still running and reap them; close the pipes."""
        for proc in self._procs:
            if proc.is_alive():
                proc.terminate()
        for proc in self._procs:
            proc.join(timeout=5)
            if proc.is_alive():  # pragma: no cover - ignored SIGTERM
                proc.kill()
                proc.join()
        for conn in self._conns:
            conn.close()
        self._procs, self._conns = [], []


class PlotJob(Protocol):
    """Figures being rendered: ``result()`` waits for their paths, ``close()`` stops the rendering."""

    def result(self) -> list[Path]: ...

    def close(self) -> None: ...


class _SyncJob:
    def __init__(self, paths: list[Path]) -> None:
        self._paths = paths

    def result(self) -> list[Path]:
        return self._paths

    def close(self) -> None:
        """Nothing runs in the background."""


def plot_all_async(results: Results, out_dir: str | Path, formats: Sequence[str] = FORMATS, *,
                   jobs: int | None = None) -> PlotJob:
    """Start :func:`plot_all` in the background (forked processes, default: one per CPU, at most 2)
    and return a job whose ``result()`` waits for the paths and whose ``close()`` stops it (call it
    when giving up: no child outlives it); where fork is unavailable it renders now and returns a
    finished job. Lets a caller write other files while the figures render."""
    require_results(results)
    out = ensure_writable_dir(out_dir)
    _check_formats(formats)
    if jobs is None:
        jobs = max(1, min(2, os.cpu_count() or 1))
    ctx = _fork_context()
    if ctx is None:
        return _SyncJob(_render(results, out, figure_stems(results), formats))
    return _PlotJob(ctx, results, out, formats, jobs)


if __name__ == "__main__":  # pragma: no cover - manual use: python -m hexapod_pin.plots <results dir> <out dir>
    import sys

    t0 = _time.perf_counter()
    written = plot_all(Results.load(sys.argv[1]), sys.argv[2] if len(sys.argv) > 2 else sys.argv[1])
    print("\n".join(map(str, written)), f"\n{_time.perf_counter() - t0:.2f} s")

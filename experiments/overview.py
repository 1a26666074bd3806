"""``overview.png``: one rollout seen from above, without a viewer (matplotlib, Agg).

The venue's plan (walls, door, lounge furniture), the objects' footprints where they ended, every
semantic surface projected onto the floor and coloured by its final dose fraction (the fraction
of its area at Φ_target: red 0 through yellow to green 1, as in the recording; grey where it was
not requested), the planned route (dashed), the driven path, the people's tracks, the robot's
start and end, a legend and the run's figures: success, task time, requested surfaces
disinfected and the rule violation count (RVC).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.collections import PatchCollection
from matplotlib.colors import ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, Patch, Polygon

from gat_sim.footprints import Footprint, FootprintKind
from gat_sim.recording_layout import UNREQUESTED_RGBA, dose_colors, person_color
from gat_sim.scene import Scene
from gat_sim.tracks import Tracks

__all__ = ["overview_figure", "write_overview"]

_WALL = "#4a4a4a"
_FIXED = "#b9b9b9"
_OBJECT = "#e9dfcc"
_OBJECT_EDGE = "#a08c6a"
_DRIVEN = "#ff8c00"
_PLANNED = "#4682ff"
_DPI = 110


def _rgb(rgba: Sequence[int] | np.ndarray) -> tuple[float, float, float, float]:
    r, g, b, a = (float(c) / 255.0 for c in (*rgba, 255)[:4])
    return (r, g, b, a)


def _footprint_patch(fp: Footprint) -> Polygon | Circle:
    if fp.kind is FootprintKind.CIRCLE:
        return Circle(fp.center_xy, fp.half_xy[0])
    return Polygon(fp.corners(), closed=True)


def overview_figure(
    scene: Scene,
    summary: Mapping[str, Any],
    *,
    tracks: Tracks | None = None,
    route: Sequence[np.ndarray] = (),
    end_time_s: float | None = None,
) -> Figure:
    """The overview picture of one rollout.

    Args:
        scene: The scene that was executed.
        summary: The rollout's ``summary.json`` (success, task time, RVC, ``metrics.surfaces``).
        tracks: The base's and the people's sampled positions.
        route: The planned route, (n, 2) polylines [m].
        end_time_s: Simulated time [s] at which to draw the objects (after moves); default the
            last sample of ``tracks`` (or the start).
    """
    if end_time_s is None:
        end_time_s = tracks.times_s[-1] if tracks is not None and tracks.times_s else 0.0
    room = scene.room
    b = room.bounds
    fig = Figure(figsize=(11.0, 6.4), dpi=_DPI)
    FigureCanvasAgg(fig)
    ax = fig.add_axes((0.06, 0.09, 0.66, 0.8))
    ax.set_aspect("equal")
    ax.set_xlim(b.xmin - 0.2, b.xmax + 0.2)
    ax.set_ylim(b.ymin - 0.2, b.ymax + 0.2)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_facecolor("#fbfbf8")
    # One collection per layer (hundreds of single patches cost most of the drawing time).
    walls = list(room.footprints())
    ax.add_collection(
        PatchCollection(
            [_footprint_patch(fp) for fp in walls],
            facecolors=[_WALL if fp.source == "wall" else _FIXED for fp in walls],
            edgecolors="none",
        )
    )
    objects = scene.objects_at(end_time_s)
    ax.add_collection(
        PatchCollection(
            [_footprint_patch(fp) for fp in scene.footprints(objects=objects, include_room=False)],
            facecolors=_OBJECT,
            edgecolors=_OBJECT_EDGE,
            linewidths=0.6,
            zorder=2,
        )
    )
    for o in objects:
        x, y = o.pose.x, o.pose.y
        ax.annotate(o.id, (x, y), fontsize=6, color="#5a4a30", ha="center", va="center", zorder=6)
    by_id = {s["id"]: s for s in summary["metrics"]["surfaces"]}
    surfaces = [s for o in objects for s in o.surfaces()]
    # Horizontal surfaces first, vertical ones (drawn as their floor projection, a thick line)
    # on top.
    surfaces.sort(key=lambda s: -abs(float(s.normal[2])))
    polygons, colors, widths = [], [], []
    for s in surfaces:
        info = by_id.get(s.id)
        requested = bool(info and info["requested"])
        fraction = float(info["dose_fraction"]) if info else 0.0
        rgba = dose_colors(np.array([fraction]))[0] if requested else np.array(UNREQUESTED_RGBA)
        u, v = s.half_u * s.u_axis[:2], s.half_v * s.v_axis[:2]
        c = s.center[:2]
        polygons.append(Polygon(np.array([c + u + v, c - u + v, c - u - v, c + u - v])))
        colors.append(_rgb(rgba))
        widths.append(2.0 if abs(float(s.normal[2])) < 0.5 else 0.5)
    ax.add_collection(
        PatchCollection(polygons, facecolors=colors, edgecolors=colors, linewidths=widths, zorder=3)
    )
    handles: list[Any] = []
    if tracks is not None and tracks.times_s:
        for k, person in enumerate(tracks.people):
            xy = tracks.person_xy(k)
            ax.plot(xy[:, 0], xy[:, 1], lw=0.7, alpha=0.55, color=_rgb(person_color(k)), zorder=4)
            handles.append(Line2D([], [], color=_rgb(person_color(k)), lw=1.5, label=person))
        base = tracks.base_xy
        ax.plot(base[:, 0], base[:, 1], lw=2.0, color=_DRIVEN, zorder=5)
    # The planned route over the driven path (they coincide where the robot drove as planned).
    for leg in route:
        leg = np.asarray(leg)
        ax.plot(leg[:, 0], leg[:, 1], ls=(0, (3, 3)), lw=1.0, color=_PLANNED, zorder=6)
    if tracks is not None and tracks.times_s:
        base = tracks.base_xy
        ax.plot(*base[0], marker="o", ms=8, mfc="white", mec="black", zorder=7)
        ax.plot(*base[-1], marker="s", ms=7, mfc="black", mec="black", zorder=7)
    handles = [
        Line2D([], [], color=_DRIVEN, lw=2.0, label="driven path"),
        Line2D([], [], color=_PLANNED, lw=1.2, ls="--", label="planned route"),
        Line2D([], [], ls="", marker="o", mfc="white", mec="black", label="robot start"),
        Line2D([], [], ls="", marker="s", mfc="black", mec="black", label="robot end"),
        *handles,
        Patch(facecolor=_rgb(dose_colors(np.array([1.0]))[0]), label="Φ_target on all its area"),
        Patch(facecolor=_rgb(dose_colors(np.array([0.0]))[0]), label="requested, no area dosed"),
        Patch(facecolor=_rgb(UNREQUESTED_RGBA), label="not requested"),
        Patch(facecolor=_OBJECT, edgecolor=_OBJECT_EDGE, label="object footprint"),
    ]
    fig.legend(handles=handles, loc="upper left", bbox_to_anchor=(0.73, 0.89), fontsize=8)
    cax = fig.add_axes((0.74, 0.12, 0.2, 0.025))
    ramp = np.linspace(0.0, 1.0, 256)
    cmap = ListedColormap(dose_colors(ramp)[:, :3] / 255.0)
    cax.imshow(ramp[None, :], aspect="auto", cmap=cmap, extent=(0, 100, 0, 1))
    cax.set_yticks([])
    cax.set_xlabel("area of a requested surface at Φ_target [%]", fontsize=8)
    cax.tick_params(labelsize=7)
    asked = [s for s in summary["surfaces"] if s["requested"]]
    done = sum(bool(s["disinfected"]) for s in asked)
    title = (
        f"success: {summary['success']}   task time: {summary['task_time_min']:.1f} min   "
        f"surfaces disinfected: {done}/{len(asked)} requested   "
        f"RVC (rule violations): {summary['rule_violation_count']}"
    )
    fig.suptitle(title, fontsize=11, y=0.975)
    seed = summary.get("seed")
    ax.set_title(
        f"scene seed {seed}, from above at t = {end_time_s / 60:.1f} min (simulated)"
        if seed is not None
        else f"from above at t = {end_time_s / 60:.1f} min (simulated)",
        fontsize=9,
    )
    return fig


def write_overview(
    path: str | Path,
    scene: Scene,
    summary: Mapping[str, Any],
    *,
    tracks: Tracks | None = None,
    route: Sequence[np.ndarray] = (),
) -> Path:
    """Write :func:`overview_figure` as a PNG; returns the path."""
    path = Path(path)
    fig = overview_figure(scene, summary, tracks=tracks, route=route)
    fig.savefig(path, dpi=_DPI)
    return path

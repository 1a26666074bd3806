"""Bars in an object's cloud: handles and grips, cylinders RANSAC cannot fit a plane to.

Bars: the points no plane took (the pool left, rejected patches), and those of the planes no wider
than a bar (``bar_max_radius_m`` half-width: the facets RANSAC cuts from a cylinder), are split
into connected clusters (``bar_link_m``); a cluster of at least ``bar_min_points`` elongated along
a near-horizontal axis (principal axis within ``bar_max_tilt_deg`` of horizontal, at least
``bar_min_length_m`` long and ``bar_min_aspect`` times longer than wide, at most
``bar_max_radius_m`` in radius) is a bar: a handle or grip, a cylinder RANSAC cannot fit a plane
to. A cluster that is no bar as a whole (a handle joined to the post or frame it is fixed on) is
searched again in horizontal bands ``2 * bar_max_radius_m`` thick, ``bar_max_radius_m`` apart
(one at least), keeping the bar with the most points where bands overlap; a band's cluster that
is no bar is searched once more without its points within ``bar_link_m`` of the object's planes
wider than a bar, the strays of a face the band cuts (an arm-crank trainer's handle juts out at
the end of a crank arm running 0.5 cm beside the head's side face: handle, arm and face were one
cluster whose bands held no bar), and one that is still no bar along its densest strips (the
handle and its crank arm at right angles, an L; :func:`_strip_bars`). A bar along most
of whose length (more than ``bar_max_continued``) the object's points go on right above or below
it, 1.5-4.5 cm beyond its own points, is no bar: it is a board's edge (a chair back's top, seen
from above as a strip 3-4 cm wide) or a band the height bands cut from a board (both faces of a
back 3.6 cm apart look like a cylinder's sides); on no-prior seed 0 such strips along two armless
chairs' backs were named armrests, and swept. A narrow plane whose points are mostly a bar's is
dropped for the bar; one no bar took is kept, flagged :attr:`MeasuredPlane.facet`. A bar's surface
is reported as the catalog declares a handle's, the top half's projection: a rectangle along the
axis, as wide as the bar, normal up, at the bar's top (its highest points).
``benchmarks/bench_perception.py --seeds 0 1 2``: the walkers' handles went from 0 of 6 fitted to 6
(IoU 0.74-0.83) with the facets and the bands.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from scipy.spatial import cKDTree

from gat_sim.components import pair_components
from gat_sim.perception.measured_plane import MeasuredPlane, distance_to_rectangle

if TYPE_CHECKING:
    from gat_sim.perception.planes import PlaneFitConfig

__all__ = ["board_edge", "find_bars"]


def _clusters(points: np.ndarray, link_m: float) -> list[np.ndarray]:
    """Indices of the connected clusters of ``points`` (neighbours within ``link_m``), in the
    order of their first point."""
    pairs = cKDTree(points).query_pairs(link_m, output_type="ndarray")
    n = len(points)
    label, _ = pair_components(n, pairs[:, 0], pairs[:, 1])
    order = np.argsort(label, kind="stable")
    return np.split(order, np.flatnonzero(np.diff(label[order])) + 1) if n else []


def find_bars(
    points: np.ndarray, cfg: PlaneFitConfig, planes: Sequence[MeasuredPlane] = ()
) -> list[tuple[MeasuredPlane, np.ndarray]]:
    """Bars among the left-over points (module docstring), as their top surfaces, each with the
    indices of its points.

    A cluster that is no bar as a whole (a handle joined to the frame it is fixed on) is cut
    into horizontal bands ``bar_max_radius_m`` apart and ``2 * bar_max_radius_m`` thick; each
    band's clusters are tested again, and one that is no bar is tested once more without its
    points within ``bar_link_m`` of one of the object's ``planes`` (the strays of a face the band
    cuts, which join a handle to the box it juts out of); of the bars found in overlapping bands
    the one with the most points is kept.
    """
    if len(points) < cfg.bar_min_points:
        return []
    out: list[tuple[MeasuredPlane, np.ndarray]] = []
    r = cfg.bar_max_radius_m
    stray: np.ndarray | None = None  # computed once a cluster needs its bands
    for members in _clusters(points, cfg.bar_link_m):
        if len(members) < cfg.bar_min_points:
            continue
        bar = _bar(points[members], cfg)
        if bar is not None:
            out.append((bar, members))
            continue
        if stray is None:
            stray = np.zeros(len(points), dtype=bool)
            for q in planes:
                stray |= distance_to_rectangle(points, q) <= cfg.bar_link_m
        z = points[members, 2]
        found: list[tuple[MeasuredPlane, np.ndarray]] = []
        # Bands from the lowest point up (one at least: a flat cluster is one band).
        for zc in np.arange(z.min() + r, max(float(z.max()), float(z.min()) + r) + 1e-9, r):
            found += _band_bars(points, members[np.abs(z - zc) <= r], stray, cfg)
        taken = np.zeros(len(points), dtype=bool)
        for bar, idx in sorted(found, key=lambda f: -len(f[1])):
            if not taken[idx].any():
                taken[idx] = True
                out.append((bar, idx))
    return out


def _band_bars(
    points: np.ndarray, band: np.ndarray, stray: np.ndarray | None, cfg: PlaneFitConfig
) -> list[tuple[MeasuredPlane, np.ndarray]]:
    """The bars among a band's clusters (``band``: indices into ``points``), each with its
    indices; a cluster that is no bar is searched once more without its ``stray`` points
    (:func:`find_bars`; None: not again)."""
    found: list[tuple[MeasuredPlane, np.ndarray]] = []
    if len(band) < cfg.bar_min_points:
        return found
    for sub in _clusters(points[band], cfg.bar_link_m):
        idx = band[sub]
        if len(idx) < cfg.bar_min_points:
            continue
        bar = _bar(points[idx], cfg)
        if bar is not None:
            found.append((bar, idx))
        elif stray is not None and stray[idx].any():
            found += _band_bars(points, idx[~stray[idx]], None, cfg)
        else:
            found += _strip_bars(points, idx, cfg)
    return found


#: Headings [rad] of the axes a band cluster's strips are tried along (5 degree steps).
_STRIP_HEADINGS = np.radians(np.arange(0.0, 180.0, 5.0))


def _strip_bars(
    points: np.ndarray, idx: np.ndarray, cfg: PlaneFitConfig
) -> list[tuple[MeasuredPlane, np.ndarray]]:
    """The bars along the densest strips of a band cluster that is no bar (``idx``: indices
    into ``points``), each with its indices. Of the lines along ``_STRIP_HEADINGS``, at offsets
    a ``raster_m`` apart, the one with the most of the cluster's points not in a bar yet within
    ``bar_max_radius_m`` of it is found, and the largest connected run of the cluster's points
    within that of it tested as a bar (points where two bars meet count for both; each is one
    bar's member); the search repeats until a run is no bar or a strip cut from a wider surface
    (:func:`_cut_from_wider`). An arm-crank trainer's handle and the crank arm it is fixed on,
    at right angles, are one cluster in every band (no-prior seed 0's ``hand_trainer_03``): two
    bars, which the naming tells apart by the template's layout."""
    half, step = cfg.bar_max_radius_m, cfg.raster_m
    found: list[tuple[MeasuredPlane, np.ndarray]] = []
    xy = points[idx, :2]
    free = np.ones(len(idx), dtype=bool)  # not a bar's member yet
    while np.count_nonzero(free) >= cfg.bar_min_points:
        best, best_n = np.zeros(len(idx), dtype=bool), 0
        for h in _STRIP_HEADINGS:
            s = xy @ np.array([-math.sin(h), math.cos(h)])
            on = np.sort(s[free])
            offsets = np.arange(on[0], on[-1] + step, step)
            # Free points within half of each offset, all offsets at once (sorted positions).
            counts = np.searchsorted(on, offsets + half, "right") - np.searchsorted(
                on, offsets - half, "left"
            )
            k = int(np.argmax(counts))
            if counts[k] > best_n:
                best, best_n = np.abs(s - offsets[k]) <= half, int(counts[k])
        if best_n == len(idx):
            break  # the strip is the whole cluster, which is no bar
        strip = np.flatnonzero(best)
        run = strip[max(_clusters(points[idx[strip]], cfg.bar_link_m), key=len)]
        members = run[free[run]]
        if len(members) < cfg.bar_min_points:
            break
        bar = _bar(points[idx[run]], cfg)
        if bar is None or _cut_from_wider(bar, points[idx[~best]], half, cfg):
            break
        found.append((bar, idx[members]))
        free[members] = False
    return found


def _cut_from_wider(bar: MeasuredPlane, rest: np.ndarray, half: float, cfg: PlaneFitConfig) -> bool:
    """Whether the cluster's other points (``rest``) lie beside a strip's bar (the strip
    ``half`` wide on each side of its axis), within one more strip width, along more than
    ``bar_max_continued`` of its length (``raster_m`` bins): a strip cut from a wider surface (a
    seat's band), not a bar. A crank arm at a handle's end is beside a few bins of it."""
    axis, side = bar.u_axis, np.array([-bar.u_axis[1], bar.u_axis[0], 0.0])
    step = cfg.raster_m
    n_bins = max(1, math.ceil(2 * bar.half_u / step))
    rel = rest - bar.center
    t, w = rel @ axis, np.abs(rel @ side)
    beside = (np.abs(t) <= bar.half_u) & (w > half) & (w <= 3 * half)
    bins = np.minimum(((t[beside] + bar.half_u) / step).astype(int), n_bins - 1)
    return len(np.unique(bins)) > cfg.bar_max_continued * n_bins


def _bar(p: np.ndarray, cfg: PlaneFitConfig) -> MeasuredPlane | None:
    """The top surface of the bar the points ``p`` are, or None (module docstring)."""
    c = p.mean(axis=0)
    _, _, vt = np.linalg.svd(p - c, full_matrices=False)
    axis = vt[0]
    if abs(axis[2]) > math.sin(math.radians(cfg.bar_max_tilt_deg)):
        return None
    axis = np.array([axis[0], axis[1], 0.0]) / math.hypot(axis[0], axis[1])
    side = np.array([-axis[1], axis[0], 0.0])
    t, w = (p - c) @ axis, (p - c) @ side
    # Robust extents: the fused cloud's stray points (mixed pixels at the rim) are cut.
    t_lo, t_hi = np.percentile(t, (2, 98))
    w_lo, w_hi = np.percentile(w, (5, 95))
    length, width = float(t_hi - t_lo), float(w_hi - w_lo)
    radius = width / 2
    if (
        length < cfg.bar_min_length_m
        or radius > cfg.bar_max_radius_m
        or length < cfg.bar_min_aspect * width
        or radius <= 0
    ):
        return None
    mid = c + axis * 0.5 * (t_hi + t_lo) + side * 0.5 * (w_hi + w_lo)
    top = np.array([mid[0], mid[1], float(np.percentile(p[:, 2], 90))])
    rms = float(np.sqrt(np.mean((w - w.mean()) ** 2)))
    return MeasuredPlane(
        top, np.array([0.0, 0.0, 1.0]), axis, length / 2, radius, "rect", len(p), rms, bar=True
    )


def board_edge(
    strip: MeasuredPlane, strip_points: np.ndarray, points: np.ndarray, cfg: PlaneFitConfig
) -> bool:
    """Whether the object's ``points`` go on right above or below a horizontal strip (a bar,
    or a narrow upward plane; its points ``strip_points``) along more than ``bar_max_continued``
    of its length: the edge of a board or a band the height bands cut from one, not a part of
    its own (module docstring).

    Along the strip, in ``raster_m`` bins, a bin goes on when some point within the strip's
    width (and ``raster_m``) lies 0.5-1.5 ``bar_max_radius_m`` beyond its cross-section there
    (the median height of its own points in the bin, plus or minus its half width): a board's
    face does, the gap under a handle or an armrest does not (a post at its end, or a table top
    8 cm under a grip bar, is not right below the strip's length).
    """
    if strip.half_u >= strip.half_v:
        axis, half, half_width = strip.u_axis, strip.half_u, strip.half_v
    else:
        axis, half, half_width = strip.v_axis, strip.half_v, strip.half_u
    axis = np.array([axis[0], axis[1], 0.0]) / max(math.hypot(axis[0], axis[1]), 1e-12)
    side = np.array([-axis[1], axis[0], 0.0])
    r, step = cfg.bar_max_radius_m, cfg.raster_m
    n_bins = max(1, math.ceil(2 * half / step))

    def bins(p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        rel = p - strip.center
        t = rel @ axis
        inside = (np.abs(t) <= half) & (np.abs(rel @ side) <= half_width + step)
        return np.minimum(((t[inside] + half) / step).astype(int), n_bins - 1), p[inside, 2]

    own, own_z = bins(strip_points)
    occupied = np.unique(own)
    if not len(occupied):
        return False
    level = np.full(n_bins, np.nan)
    for b in occupied:
        level[b] = np.median(own_z[own == b])
    other, z = bins(points)
    gap = np.abs(z - level[other]) - half_width  # beyond the cross-section (nan: no own point)
    goes_on = (gap >= 0.5 * r) & (gap <= 1.5 * r)
    return len(np.unique(other[goes_on])) > cfg.bar_max_continued * len(occupied)

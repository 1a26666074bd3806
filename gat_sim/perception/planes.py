"""RANSAC plane fitting on an object's fused cloud: normal, centroid, extent, area.

:func:`fit_planes` extracts planes one at a time from a :class:`FusedCloud`:

1. per-point normals by PCA of the ``k_normal`` nearest neighbours (oriented towards the cameras
   that saw the point);
2. RANSAC: ``iterations`` hypotheses from three random points; a point is an inlier when its
   distance to the plane is within ``inlier_sigmas`` times its own noise standard deviation (at
   least ``min_tol_m``), so far, noisy points get a wider band than near ones, and its normal is
   within ``normal_tol_deg`` of the plane's (so the edge faces of a 4 cm seat do not join the
   seat);
3. the best hypothesis is refined by a least-squares fit (SVD) of its inliers, twice;
4. its inliers are rasterised in the plane (``raster_m`` cells, closed by one cell) and split into
   connected components: coplanar, disjoint patches (two armrests, two pedals) become separate
   planes;
5. each component with at least ``min_points`` points and ``min_area_m2`` of area is a
   :class:`MeasuredPlane`; smaller ones are :class:`PlaneRejection` with the reason. The plane's
   points leave the pool and the search repeats, until fewer than ``min_points`` remain or
   ``max_planes`` planes are found.

Bars (handles, grips: cylinders RANSAC cannot fit a plane to) are searched among the points no
plane took: :mod:`gat_sim.perception.bars`.

Extent: the orientation of the minimum-area oriented rectangle of the component's points
(``trimesh.bounds.oriented_bounds_2D``, rotating calipers in float64); along each of its axes,
the range between the ``extent_trim`` and ``1 - extent_trim`` quantiles of the points, divided
by ``1 - 2 * extent_trim`` (unbiased for points spread evenly over the side), so the few stray
points a fused voxel leaves beyond the rim do not stretch it. ``benchmarks/bench_perception.py
--seeds 0 1 2``: median area IoU of the known categories 0.780 with the min-max rectangle (the
measured area 1.12 times the true one), 0.840 trimmed at 2 % (0.96 times).
A component whose points cover less than ``min_fill`` of that rectangle's ``raster_m`` cells
(closed by one cell) is :attr:`MeasuredPlane.sparse`: the posts and the rail of a walker's side
lie in one plane, and RANSAC's inliers of it, joined through the rail into one component, span a
0.7 x 0.6 m rectangle they cover a quarter of (zero-shot seed 3).
A component whose convex hull fills less than ``disk_fill`` of that rectangle, whose sides
differ by less than ``disk_aspect``, and whose hull fills at least ``disk_circle_fill`` of its
minimum enclosing circle is reported as a disk (a round table top: a disk's hull fills
pi/4 = 0.785 of its square and all of its circle; a rectangle's about all of its rectangle).
Planes that one surface was split into by noise are merged afterwards (normals within
``merge_deg``, offsets within ``merge_offset_m``, point sets touching). Area is the shape's area. A cloud too small
(< ``min_points``) gets one rejection and no planes; a plane whose RMS residual exceeds
``max_rms_m`` is rejected as too noisy.
"""

from __future__ import annotations

import hashlib
import math
from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any, Literal

import cv2
import numpy as np
from scipy.spatial import cKDTree

from gat_sim.errors import InvalidArgumentError
from gat_sim.perception.bars import board_edge, find_bars
from gat_sim.perception.clouds import FusedCloud, point_normals
from gat_sim.perception.measured_plane import MeasuredPlane, distance_to_rectangle, plane_basis

__all__ = [
    "UP_MIN_COS",
    "MeasuredPlane",
    "PlaneFitConfig",
    "PlaneRejection",
    "distance_to_rectangle",
    "fit_planes",
    "plane_basis",
]

#: A plane is upward (a seat, a top, a strip seen from above) when its normal is within 25° of
#: vertical: the cosine of that.
UP_MIN_COS = math.cos(math.radians(25.0))


@dataclass(frozen=True)
class PlaneFitConfig:
    """Settings of :func:`fit_planes` (see the module docstring).

    Attributes:
        iterations: RANSAC hypotheses per plane.
        score_points: Points (a random subsample) the hypotheses are scored on.
        inlier_sigmas: Inlier band in noise standard deviations [-].
        min_tol_m: Narrowest inlier band [m] (the unmodelled quantisation of the fused voxels).
        normal_tol_deg: Largest angle between a point's normal and the plane's [deg].
        k_normal: Neighbours of the per-point normal estimate.
        raster_m: Cell size of the in-plane raster [m].
        min_points: Fewest points of a plane.
        min_area_m2: Smallest plane area [m^2].
        max_rms_m: Largest RMS distance of the inliers to the plane [m].
        max_planes: Planes per object at most: a bound on the search, not a filter. At 12 the
            search stopped before the pedals of a pedal trainer (stand, column, console and
            crank housing give more faces than that); ``benchmarks/bench_perception.py --seeds
            0 1 2``: pedals with an area IoU above 0.3, 0 of 14 at 12, 8 at 20, 10 at 30, 13
            at 40.
        disk_fill: Hull-to-rectangle fill below which a near-square patch is a disk [-].
        disk_aspect: Largest side ratio of a disk's rectangle [-].
        disk_circle_fill: Smallest hull-to-enclosing-circle fill of a disk [-] (a disk's
            hull fills its circle, a square's 2 / pi = 0.64).
        extent_trim: Share of the points ignored at each end of a rectangle's side [-]; the
            range between the quantiles is scaled by ``1 / (1 - 2 * extent_trim)`` (module
            docstring); 0: the minimum-area rectangle as it is.
        merge_deg: Planes closer in normal than this may merge [deg].
        merge_offset_m: ... and closer along the normal than this [m].
        bar_link_m: Neighbour distance that links the left-over points into clusters [m].
        bar_max_radius_m: Largest radius of a bar [m] (handles and grips: 1.6-1.8 cm).
        bar_min_length_m: Shortest bar [m].
        bar_min_points: Fewest points of a bar (a cluster or band tested as one). Fewer than a
            plane's ``min_points``: the fused cloud's 1.5 cm voxels
            (:class:`~gat_sim.perception.clouds.FusionConfig` ``voxel_m``) hold a bar as the
            strip of its visible half, about 2 voxels across, so the shortest bar
            (``bar_min_length_m``) has about 10; an arm-crank trainer's 12 cm handles gave
            clusters of 10-16 and were never measured at 25.
        bar_min_aspect: Smallest length-to-width ratio of a bar [-].
        bar_max_tilt_deg: Largest angle of a bar's axis from horizontal [deg].
        bar_max_continued: Largest share of a bar's length along which the object's points go
            on right above or below it [-] (module docstring: a board's edge, not a bar).
        min_fill: A plane whose points cover less than this share of its rectangle (its
            ``raster_m`` cells, closed by one cell) is sparse [-] (module docstring). Assumption
            from the fused clouds of zero-shot seed 3 and no-prior seed 0: every plane named
            after a part covers 0.69-1.00 of its rectangle, the frames and leg sets RANSAC
            joins into one plane (a walker's side frame, a table's legs) 0.10-0.43.
    """

    iterations: int = 150
    score_points: int = 2000
    inlier_sigmas: float = 2.5
    min_tol_m: float = 0.006
    normal_tol_deg: float = 25.0
    k_normal: int = 24
    raster_m: float = 0.015
    min_points: int = 25
    min_area_m2: float = 0.003
    max_rms_m: float = 0.02
    max_planes: int = 40
    disk_fill: float = 0.88
    disk_aspect: float = 1.15
    disk_circle_fill: float = 0.85
    extent_trim: float = 0.02
    merge_deg: float = 12.0
    merge_offset_m: float = 0.02
    bar_link_m: float = 0.03
    bar_max_radius_m: float = 0.03
    bar_min_length_m: float = 0.08
    bar_min_points: int = 10
    bar_min_aspect: float = 3.0
    bar_max_tilt_deg: float = 25.0
    bar_max_continued: float = 0.5
    min_fill: float = 0.5

    def __post_init__(self) -> None:
        if self.iterations < 1 or self.min_points < 3 or self.max_planes < 1 or self.k_normal < 3:
            raise InvalidArgumentError(
                f"need iterations >= 1, min_points >= 3, max_planes >= 1, k_normal >= 3; got "
                f"{self.iterations}, {self.min_points}, {self.max_planes}, {self.k_normal}"
            )
        for name in ("inlier_sigmas", "min_tol_m", "raster_m", "min_area_m2", "max_rms_m"):
            if not getattr(self, name) > 0:
                raise InvalidArgumentError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.bar_min_points < 3:
            raise InvalidArgumentError(f"bar_min_points must be >= 3, got {self.bar_min_points}")
        if not 0 <= self.extent_trim < 0.25:
            raise InvalidArgumentError(f"extent_trim must be in [0, 0.25), got {self.extent_trim}")
        if not 0 < self.min_fill <= 1:
            raise InvalidArgumentError(f"min_fill must be in (0, 1], got {self.min_fill}")
        if not 0 <= self.bar_max_continued <= 1:
            raise InvalidArgumentError(
                f"bar_max_continued must be in [0, 1], got {self.bar_max_continued}"
            )
        if not 0 < self.normal_tol_deg < 90:
            raise InvalidArgumentError(
                f"normal_tol_deg must be in (0, 90), got {self.normal_tol_deg}"
            )


@dataclass(frozen=True)
class PlaneRejection:
    """A cloud or a plane candidate that gave no plane, and why.

    Attributes:
        reason: ``too_few_points``, ``too_small`` or ``too_noisy``.
        detail: The measured value against the limit, in words.
        n_points: Points involved.
    """

    reason: Literal["too_few_points", "too_small", "too_noisy"]
    detail: str
    n_points: int


#: Hypotheses :func:`_inlier_counts` scores at once: its (8, 2000) float64 temporaries (128 KiB
#: each) stay in a core's L2 cache and in the allocator's free lists (whole (150, 2000) ones cost
#: more in page faults than in arithmetic). On this machine's EPYC, 150 hypotheses against 2,000
#: points, 200 repeats: 1.4 ms a call at 8 against 1.7 ms at 16, 1.8 ms at 32 and 4.3 ms
#: unchunked.
_SCORE_CHUNK = 8


def _inlier_counts(
    hyp: np.ndarray,
    offset: np.ndarray,
    points: np.ndarray,
    normals: np.ndarray,
    tol: np.ndarray,
    cos_tol: float,
) -> np.ndarray:
    """For each unit plane ``hyp[i] . x = offset[i]``, how many of ``points`` lie within their
    ``tol`` of it with a normal within ``cos_tol`` of its (either sign).

    The dot products are ``einsum``'s own loops (no BLAS, whose threads contend on a busy
    machine): 1.4 ms a call against 2.8 ms for three elementwise products, and the same sums
    ``(h0 x0 + h1 x1) + h2 x2`` bit for bit with this machine's numpy (a build whose loops fused
    the multiply and the add would differ in the last bit, as BLAS builds do)."""
    pt, nt = np.ascontiguousarray(points.T), np.ascontiguousarray(normals.T)
    counts = np.empty(len(hyp), dtype=np.intp)
    for s in range(0, len(hyp), _SCORE_CHUNK):
        h = hyp[s : s + _SCORE_CHUNK]
        dist = np.einsum("ij,jk->ik", h, pt)
        dist -= offset[s : s + _SCORE_CHUNK, None]
        near = np.abs(dist, out=dist) <= tol
        cos = np.einsum("ij,jk->ik", h, nt)
        near &= np.abs(cos, out=cos) >= cos_tol
        counts[s : s + _SCORE_CHUNK] = np.count_nonzero(near, axis=1)
    return counts


def _refine(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    c = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - c, full_matrices=False)
    return c, vt[2]


#: Fits remembered in this process (:func:`fit_planes`), least recently used first out.
_FITS: OrderedDict[
    bytes, tuple[tuple[MeasuredPlane, ...], tuple[PlaneRejection, ...], Mapping[str, Any]]
] = OrderedDict()
#: How many fits :data:`_FITS` keeps.
FIT_MEMORY = 512


def fit_planes(
    cloud: FusedCloud, rng: np.random.Generator, config: PlaneFitConfig | None = None
) -> tuple[list[MeasuredPlane], list[PlaneRejection]]:
    """Planes of one object's cloud, largest first, and the rejected candidates.

    A fit is a function of the cloud, the config and the generator's state, and it leaves the
    generator in a state that is a function of the same: a fit seen before in this process is
    returned from memory with the generator set where that fit left it, bit for bit what fitting
    again gives. An E2 suite perceives the same room for every method and instruction of a seed,
    one trial after another, so its worker processes fit each object once; and a region's
    results are the fit its views' last look-ahead made of the same cloud
    (:class:`~gat_sim.perception.Perceiver`).
    """
    cfg = config if config is not None else PlaneFitConfig()
    digest = hashlib.blake2b(digest_size=20)
    for a in (cloud.points_m, cloud.std_m, cloud.to_camera):
        a = np.ascontiguousarray(a, dtype=np.float64)
        digest.update(repr(a.shape).encode())
        digest.update(a.tobytes())
    digest.update(repr(cfg).encode())
    digest.update(repr(rng.bit_generator.state).encode())
    key = digest.digest()
    seen = _FITS.get(key)
    if seen is not None:
        _FITS.move_to_end(key)
        rng.bit_generator.state = seen[2]
        return list(seen[0]), list(seen[1])
    planes, rejected = _fit_planes(cloud, rng, cfg)
    _FITS[key] = (tuple(planes), tuple(rejected), rng.bit_generator.state)
    if len(_FITS) > FIT_MEMORY:
        _FITS.popitem(last=False)
    return planes, rejected


def _fit_planes(
    cloud: FusedCloud, rng: np.random.Generator, cfg: PlaneFitConfig
) -> tuple[list[MeasuredPlane], list[PlaneRejection]]:
    """:func:`fit_planes` without its memory."""
    planes: list[MeasuredPlane] = []
    rejected: list[PlaneRejection] = []
    if len(cloud) < cfg.min_points:
        rejected.append(
            PlaneRejection(
                "too_few_points",
                f"{len(cloud)} points < {cfg.min_points} (min_points)",
                len(cloud),
            )
        )
        return planes, rejected
    pts = cloud.points_m
    tol = np.maximum(cfg.inlier_sigmas * cloud.std_m, cfg.min_tol_m)
    normals = point_normals(pts, cloud.to_camera, cfg.k_normal)
    cos_tol = math.cos(math.radians(cfg.normal_tol_deg))
    pool = np.arange(len(pts))
    groups: list[np.ndarray] = []
    failures = 0
    while len(pool) >= cfg.min_points and len(planes) < cfg.max_planes and failures < 3:
        p, t, nrm = pts[pool], tol[pool], normals[pool]
        # Score the hypotheses on a subsample (the count ranks them the same in expectation);
        # the winner's inliers are then taken over the whole pool.
        sub = rng.choice(len(pool), size=min(len(pool), cfg.score_points), replace=False)
        sample = rng.integers(0, len(pool), size=(cfg.iterations, 3))
        a, b, c = p[sample[:, 0]], p[sample[:, 1]], p[sample[:, 2]]
        hyp = np.cross(b - a, c - a)
        length = np.linalg.norm(hyp, axis=1)
        ok = length > 1e-9
        if not ok.any():
            break
        hyp = hyp[ok] / length[ok, None]
        offset = np.sum(hyp * a[ok], axis=1)
        score = _inlier_counts(hyp, offset, p[sub], nrm[sub], t[sub], cos_tol)
        best = int(np.argmax(score))
        if score[best] * len(pool) / len(sub) < cfg.min_points:
            failures += 1
            continue
        n = hyp[best]
        inl = (np.abs(p @ n - offset[best]) <= t) & (np.abs(nrm @ n) >= cos_tol)
        for _ in range(2):
            c0, n = _refine(p[inl])
            inl = (np.abs((p - c0) @ n) <= t) & (np.abs(nrm @ n) >= cos_tol)
            if inl.sum() < 3:
                break
        if inl.sum() < cfg.min_points:
            failures += 1
            pool = np.delete(pool, np.flatnonzero(inl))
            continue
        members = np.flatnonzero(inl)
        found = _components(p[members], n, nrm[members], cloud.to_camera[pool[members]], cfg)
        for comp, plane_or_reason in found:
            if isinstance(plane_or_reason, MeasuredPlane):
                planes.append(plane_or_reason)
                groups.append(pool[members[comp]])
            else:
                rejected.append(plane_or_reason)
        pool = np.delete(pool, members)
    planes, groups = _merge(planes, groups, cloud, cfg)
    # A strip no wider than a bar may be a facet RANSAC cut from one: its points join the bar
    # search with the points no plane took, and a strip a bar takes most of is that bar's.
    narrow = [i for i, q in enumerate(planes) if min(q.half_u, q.half_v) <= cfg.bar_max_radius_m]
    used = np.concatenate(groups) if groups else np.zeros(0, dtype=np.int64)
    pool = np.concatenate([np.setdiff1d(np.arange(len(pts)), used), *(groups[i] for i in narrow)])
    bars = [
        (bar, members)
        for bar, members in find_bars(
            pts[pool], cfg, [q for i, q in enumerate(planes) if i not in narrow]
        )
        if not board_edge(bar, pts[pool[members]], pts, cfg)
    ]
    in_bar = np.zeros(len(pts), dtype=bool)
    for _, members in bars:
        in_bar[pool[members]] = True
    taken = {i for i in narrow if in_bar[groups[i]].mean() > 0.5}
    facets = set(narrow) - taken
    # A narrow upward strip along a board's edge (a back's top) is the board's, as a bar is.
    taken |= {
        i
        for i in facets
        if planes[i].normal[2] >= UP_MIN_COS and board_edge(planes[i], pts[groups[i]], pts, cfg)
    }
    facets -= taken
    kept = sorted(
        (replace(q, facet=i in facets) for i, q in enumerate(planes) if i not in taken),
        key=lambda q: -q.area_m2,
    )
    return kept[: cfg.max_planes] + [bar for bar, _ in bars], rejected


def _merge(
    planes: list[MeasuredPlane], groups: list[np.ndarray], cloud: FusedCloud, cfg: PlaneFitConfig
) -> tuple[list[MeasuredPlane], list[np.ndarray]]:
    """Merge planes that are one surface split by noise: normals within ``merge_deg``, offsets
    along the normal within ``merge_offset_m``, point sets within two raster cells. Returns the
    planes and the indices of their points."""
    order = sorted(range(len(planes)), key=lambda i: -planes[i].n_points)
    planes = [planes[i] for i in order]
    groups = [groups[i] for i in order]
    cos_merge = math.cos(math.radians(cfg.merge_deg))
    pts = cloud.points_m
    changed = True
    while changed:
        changed = False
        for i in range(len(planes)):
            tree = cKDTree(pts[groups[i]])
            for j in range(i + 1, len(planes)):
                a, b = planes[i], planes[j]
                if a.normal @ b.normal < cos_merge:
                    continue
                if abs((b.center - a.center) @ a.normal) > cfg.merge_offset_m:
                    continue
                d, _ = tree.query(pts[groups[j]], k=1, distance_upper_bound=2 * cfg.raster_m)
                if not np.any(np.isfinite(d)):
                    continue
                union = np.concatenate([groups[i], groups[j]])
                new = _measure(pts[union], cloud.to_camera[union], cfg)
                if not isinstance(new, MeasuredPlane):
                    continue
                planes[i], groups[i] = new, union
                del planes[j], groups[j]
                changed = True
                break
            if changed:
                break
    return planes, groups


def _components(
    points: np.ndarray,
    normal: np.ndarray,
    point_normals: np.ndarray,
    to_camera: np.ndarray,
    cfg: PlaneFitConfig,
) -> list[tuple[np.ndarray, MeasuredPlane | PlaneRejection]]:
    """Split a plane's inliers into connected patches and measure each."""
    e1, e2 = plane_basis(normal)
    uv = np.stack([points @ e1, points @ e2], axis=1)
    lo = uv.min(axis=0)
    cells = np.floor((uv - lo) / cfg.raster_m).astype(np.int64) + 1
    shape = cells.max(axis=0) + 2
    closed = _closed_raster(cells, (int(shape[1]), int(shape[0])))
    n_lab, labels = cv2.connectedComponents(closed, connectivity=8)
    point_lab = labels[cells[:, 1], cells[:, 0]]
    out: list[tuple[np.ndarray, MeasuredPlane | PlaneRejection]] = []
    for lab in range(1, n_lab):
        idx = np.flatnonzero(point_lab == lab)
        if len(idx) == 0:
            continue
        if len(idx) < cfg.min_points:
            out.append(
                (
                    idx,
                    PlaneRejection("too_small", f"{len(idx)} points < {cfg.min_points}", len(idx)),
                )
            )
            continue
        out.append((idx, _measure(points[idx], to_camera[idx], cfg)))
    return out


def _measure(
    points: np.ndarray, to_camera: np.ndarray, cfg: PlaneFitConfig
) -> MeasuredPlane | PlaneRejection:
    c0, n = _refine(points)
    if np.sum(to_camera @ n) < 0:
        n = -n
    rms = float(np.sqrt(np.mean(((points - c0) @ n) ** 2)))
    if rms > cfg.max_rms_m:
        return PlaneRejection("too_noisy", f"rms {rms:.4f} m > {cfg.max_rms_m} m", len(points))
    e1, e2 = plane_basis(n)
    uv = np.stack([(points - c0) @ e1, (points - c0) @ e2], axis=1).astype(np.float32)
    # The minimum-area rectangle (trimesh: rotating calipers on the hull, in float64).
    import trimesh  # here: trimesh imports scipy.ndimage, which only fitting needs

    to_rect, (w, h) = trimesh.bounds.oriented_bounds_2D(uv.astype(np.float64))
    rot = to_rect[:2, :2]  # rows: the rectangle's axes in (e1, e2)
    cu, cv = -(rot.T @ to_rect[:2, 2])
    angle = math.degrees(math.atan2(rot[0, 1], rot[0, 0]))
    hull = cv2.convexHull(uv).reshape(-1, 2)
    hull_area = float(cv2.contourArea(hull))
    _, radius = cv2.minEnclosingCircle(hull)
    circle_fill = hull_area / max(math.pi * float(radius) ** 2, 1e-12)
    rect_area = max(float(w * h), 1e-12)
    a = math.radians(angle)
    u_axis = math.cos(a) * e1 + math.sin(a) * e2
    center = c0 + cu * e1 + cv * e2
    half_u, half_v = float(w) / 2, float(h) / 2
    if cfg.extent_trim > 0:
        # Along the rectangle's axes, the range between the trim quantiles, unbiased for points
        # spread evenly over the side: a few stray points at the rim no longer stretch it.
        local = uv.astype(np.float64) @ rot.T + to_rect[:2, 2]
        lo, hi = np.quantile(local, [cfg.extent_trim, 1 - cfg.extent_trim], axis=0)
        half_u, half_v = ((hi - lo) / (2 * (1 - 2 * cfg.extent_trim))).tolist()
        mid = rot.T @ ((hi + lo) / 2 - to_rect[:2, 2])
        center = c0 + mid[0] * e1 + mid[1] * e2
    shape: Literal["rect", "disk"] = "rect"
    side_ratio = max(w, h) / max(min(w, h), 1e-12)
    if (
        hull_area / rect_area < cfg.disk_fill
        and side_ratio < cfg.disk_aspect
        and circle_fill >= cfg.disk_circle_fill
    ):
        shape = "disk"
        # The disk of the hull's area (the rectangle's corners are empty).
        half_u = half_v = math.sqrt(hull_area / math.pi)
    plane = MeasuredPlane(
        center,
        n,
        u_axis,
        half_u,
        half_v,
        shape,
        len(points),
        rms,
        sparse=_fill(uv.astype(np.float64) @ rot.T + to_rect[:2, 2], w, h, cfg) < cfg.min_fill,
    )
    if plane.area_m2 < cfg.min_area_m2:
        return PlaneRejection(
            "too_small", f"area {plane.area_m2:.4f} m^2 < {cfg.min_area_m2} m^2", len(points)
        )
    return plane


def _fill(local: np.ndarray, w: float, h: float, cfg: PlaneFitConfig) -> float:
    """The share of a ``w`` x ``h`` [m] rectangle's ``raster_m`` cells that points ``local``
    (N, 2) [m] in its frame (centred on the origin, as trimesh's ``oriented_bounds_2D`` puts
    it) occupy, closed by one cell as the components are (:func:`_components`)."""
    nu, nv = max(1, math.ceil(w / cfg.raster_m)), max(1, math.ceil(h / cfg.raster_m))
    cells = np.floor((local + np.array([w, h]) / 2) / cfg.raster_m).astype(np.int64)
    cells = np.stack([np.clip(cells[:, 0], 0, nu - 1), np.clip(cells[:, 1], 0, nv - 1)], axis=1)
    return float(_closed_raster(cells, (nv, nu)).mean())


def _closed_raster(cells: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """The (rows, cols) = ``shape`` uint8 raster of occupied ``cells`` ((N, 2) column, row),
    closed by one cell (a 3 x 3 kernel): the gaps a plane's noisy points leave filled."""
    grid = np.zeros(shape, dtype=np.uint8)
    grid[cells[:, 1], cells[:, 0]] = 1
    return cv2.morphologyEx(grid, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))

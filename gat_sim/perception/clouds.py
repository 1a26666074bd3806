"""Point clouds: back-projection of detections, fusion across views, one cloud per object.

Each :class:`~gat_sim.perception.detection.Detection` of a :class:`DepthFrame` becomes a
:class:`ViewCloud`: its mask's measured points in the world frame [m], each with the range-noise
standard deviation of its depth (:attr:`DepthFrame.std_m`: the noise model's, as the depth filter
left it) and the unit vector from the
point towards the camera (which side of a surface was seen). :class:`ObjectTracks` fuses the
clouds of all views into one :class:`Track` per object:

- **association**: a new cloud joins the track whose occupied voxels (``assoc_voxel_m``, 5 cm)
  it overlaps most, if the overlap is at least ``min_overlap`` of the smaller of the two (an
  object seen again from another side shares voxels with what was seen before, two objects at
  the scene's clearance never do); otherwise it starts a new track;
- **label**: the majority of the detections' labels (ties: the first seen);
- **fragments**: before fitting, tracks whose voxels touch are merged
  (:meth:`ObjectTracks.merge_adjacent`);
- **confirmation**: a track is confirmed once ``min_views`` frames detected it (a false positive
  from clutter seldom repeats in the same place);
- **fused cloud** (:meth:`Track.fused`): points averaged per ``voxel_m`` voxel (1.5 cm; averaging
  n points divides their noise by sqrt(n)), then split into 26-connected components of
  ``component_voxel_m`` voxels (4 cm), keeping components of at least ``min_component_frac`` of
  the points: isolated noise and stray pixels go.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from gat_sim.errors import InvalidArgumentError
from gat_sim.perception.detection import Detection
from gat_sim.perception.sensing import DepthFrame

__all__ = [
    "FusedCloud",
    "FusionConfig",
    "ObjectTracks",
    "Track",
    "ViewCloud",
    "point_normals",
    "view_cloud",
]


@dataclass(frozen=True, eq=False)
class ViewCloud:
    """The measured points of one detection.

    Attributes:
        points_m: World points [m], shape (N, 3).
        std_m: Range noise standard deviation per point [m], shape (N,).
        to_camera: Unit vectors from each point towards the camera, shape (N, 3).
        label: The detection's category name.
        truth_id: Ground truth of the detection (evaluation only).
        border_px: Per point, the distance of its pixel to the nearest image edge [px], shape
            (N,) (0: the outermost row or column). A mask that reaches the edge was cut by the
            field of view: the object goes on beyond those points (the view selection's
            frontier, :class:`gat_sim.perception.viewpoints.NextBestView`). ``None``: unknown
            (points not from an image).
    """

    points_m: np.ndarray
    std_m: np.ndarray
    to_camera: np.ndarray
    label: str
    truth_id: str | None = None
    border_px: np.ndarray | None = None

    def subset(self, mask: np.ndarray) -> ViewCloud:
        """The points where ``mask`` is true."""
        return ViewCloud(
            self.points_m[mask],
            self.std_m[mask],
            self.to_camera[mask],
            self.label,
            self.truth_id,
            None if self.border_px is None else self.border_px[mask],
        )


def view_cloud(frame: DepthFrame, detection: Detection) -> ViewCloud:
    """Back-project a detection's mask of ``frame`` into the world; each point keeps its
    pixel's noise standard deviation (:attr:`DepthFrame.std_m`)."""
    valid = detection.mask & np.isfinite(frame.depth_m)
    pts = frame.points_world(valid)
    to_cam = frame.position_m - pts
    norm = np.linalg.norm(to_cam, axis=1, keepdims=True)
    to_cam = to_cam / np.maximum(norm, 1e-9)
    rows, cols = np.nonzero(valid)  # row-major, the order of points_world
    height, width = valid.shape
    border = np.minimum(np.minimum(rows, height - 1 - rows), np.minimum(cols, width - 1 - cols))
    return ViewCloud(
        pts,
        frame.std_m[valid],
        to_cam,
        detection.label,
        detection.truth_id,
        border.astype(np.int32),
    )


def point_normals(
    points: np.ndarray, to_camera: np.ndarray, k: int, which: np.ndarray | None = None
) -> np.ndarray:
    """Unit normals of ``points[which]`` (all points: ``None``) from the covariance of each one's
    ``k`` nearest neighbours among all ``points``, turned towards the cameras (``to_camera``,
    one unit vector per point). The tree is built by sliding midpoints (``balanced_tree=False``):
    the same neighbours, a fifth faster to build and query than median splits; the query runs on
    every core (its threads split the points, so the neighbours are the same)."""
    k = min(k, len(points))
    at = points if which is None else points[which]
    towards = to_camera if which is None else to_camera[which]
    _, idx = cKDTree(points, balanced_tree=False).query(at, k=k, workers=-1)
    nb = points[idx.reshape(len(at), k)]
    nb -= nb.mean(axis=1, keepdims=True)
    cov = np.empty((len(at), 3, 3))
    for i in range(3):
        for j in range(i, 3):
            cov[:, i, j] = cov[:, j, i] = np.sum(nb[:, :, i] * nb[:, :, j], axis=1)
    _, vecs = np.linalg.eigh(cov)
    n = vecs[:, :, 0]
    return n * np.sign(np.sum(n * towards, axis=1) + 1e-12)[:, None]


@dataclass(frozen=True)
class FusionConfig:
    """Settings of the fusion (see the module docstring).

    Attributes:
        assoc_voxel_m: Voxel size of the association test [m].
        min_overlap: Overlap fraction (of the smaller voxel set) to join a track [-].
        min_views: Frames that must detect a track to confirm it.
        voxel_m: Averaging voxel size of the fused cloud [m].
        component_voxel_m: Voxel size of the connected-component cleanup [m].
        min_component_frac: Components with fewer points than this fraction are dropped [-].
    """

    assoc_voxel_m: float = 0.05
    min_overlap: float = 0.2
    min_views: int = 2
    voxel_m: float = 0.015
    component_voxel_m: float = 0.04
    min_component_frac: float = 0.03

    def __post_init__(self) -> None:
        for name in ("assoc_voxel_m", "voxel_m", "component_voxel_m"):
            if not getattr(self, name) > 0:
                raise InvalidArgumentError(f"{name} must be > 0 m, got {getattr(self, name)}")
        if not 0 < self.min_overlap <= 1:
            raise InvalidArgumentError(f"min_overlap must be in (0, 1], got {self.min_overlap}")
        if self.min_views < 1:
            raise InvalidArgumentError(f"min_views must be >= 1, got {self.min_views}")
        if not 0 <= self.min_component_frac < 1:
            raise InvalidArgumentError(
                f"min_component_frac must be in [0, 1), got {self.min_component_frac}"
            )


@dataclass(frozen=True, eq=False)
class FusedCloud:
    """A track's cloud after fusion: voxel means.

    Attributes:
        points_m: Points [m], shape (N, 3).
        std_m: Noise standard deviation of each averaged point [m], shape (N,).
        to_camera: Mean unit vector towards the cameras that saw the voxel, shape (N, 3).
    """

    points_m: np.ndarray
    std_m: np.ndarray
    to_camera: np.ndarray

    def __len__(self) -> int:
        return len(self.points_m)


def _voxel_codes(points: np.ndarray, size: float) -> np.ndarray:
    """Sorted unique int64 codes of the voxels the points occupy (21 bits per axis)."""
    cells = np.floor(points / size).astype(np.int64) + (1 << 20)
    return np.unique((cells[:, 0] << 42) | (cells[:, 1] << 21) | cells[:, 2])


_OFFSETS = np.array(
    [(dx << 42) + (dy << 21) + dz for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)],
    dtype=np.int64,
)


def _grow(codes: np.ndarray) -> np.ndarray:
    """The voxel codes and their 26 neighbours (codes of :func:`_voxel_codes`)."""
    return np.unique((codes[:, None] + _OFFSETS[None, :]).ravel())


@dataclass(eq=False)
class Track:
    """One object as fused so far."""

    index: int
    clouds: list[ViewCloud] = field(default_factory=list)
    voxels: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    views: int = 0

    @property
    def label(self) -> str:
        """The label most of its detections gave (the first seen of those tied)."""
        votes = Counter(c.label for c in self.clouds)
        best = max(votes.values())
        return next(c.label for c in self.clouds if votes[c.label] == best)

    @property
    def label_tied(self) -> bool:
        """Whether two labels have the most votes (one frame of two confused a category)."""
        counts = sorted(Counter(c.label for c in self.clouds).values(), reverse=True)
        return len(counts) > 1 and counts[0] == counts[1]

    @property
    def truth_id(self) -> str | None:
        """The most frequent ground-truth id of its detections (evaluation only)."""
        ids = Counter(c.truth_id for c in self.clouds)
        return ids.most_common(1)[0][0]

    def n_points(self) -> int:
        return sum(len(c.points_m) for c in self.clouds)

    def fused(self, config: FusionConfig) -> FusedCloud:
        """Voxel-averaged, cleaned cloud (see the module docstring)."""
        pts = np.concatenate([c.points_m for c in self.clouds])
        var = np.concatenate([c.std_m for c in self.clouds]) ** 2
        cam = np.concatenate([c.to_camera for c in self.clouds])
        if len(pts) == 0:
            return FusedCloud(np.zeros((0, 3)), np.zeros(0), np.zeros((0, 3)))
        cells = np.floor(pts / config.voxel_m).astype(np.int64) + (1 << 20)
        keys = (cells[:, 0] << 42) | (cells[:, 1] << 21) | cells[:, 2]
        _, inv, counts = np.unique(keys, return_inverse=True, return_counts=True)
        inv = inv.ravel()
        n = len(counts)
        mean = (
            np.stack([np.bincount(inv, pts[:, i], n) for i in range(3)], axis=1) / counts[:, None]
        )
        cam_m = np.stack([np.bincount(inv, cam[:, i], n) for i in range(3)], axis=1)
        cam_m = cam_m / np.maximum(np.linalg.norm(cam_m, axis=1, keepdims=True), 1e-9)
        std = np.sqrt(np.bincount(inv, var, n) / counts) / np.sqrt(counts)
        keep = _large_components(mean, config.component_voxel_m, config.min_component_frac)
        return FusedCloud(mean[keep], std[keep], cam_m[keep])


def _large_components(points: np.ndarray, voxel_m: float, min_frac: float) -> np.ndarray:
    """Mask of points in 26-connected voxel components holding >= ``min_frac`` of the points."""
    cells = np.floor(points / voxel_m).astype(np.int64)
    cells -= cells.min(axis=0)
    grid = np.zeros(cells.max(axis=0) + 1, dtype=bool)
    grid[tuple(cells.T)] = True
    from scipy import ndimage  # here: commands that never fuse a cloud skip its import

    labels, n = ndimage.label(grid, structure=np.ones((3, 3, 3), dtype=bool))
    point_label = labels[tuple(cells.T)]
    sizes = np.bincount(point_label, minlength=n + 1)
    return sizes[point_label] >= min_frac * len(points)


class ObjectTracks:
    """All tracks of a perception run (see the module docstring)."""

    def __init__(self, config: FusionConfig | None = None) -> None:
        self.config = config if config is not None else FusionConfig()
        self.tracks: list[Track] = []

    def add(self, cloud: ViewCloud) -> Track | None:
        """Fuse one view cloud; the track it joined or started (``None``: empty cloud)."""
        if len(cloud.points_m) == 0:
            return None
        keys = _voxel_codes(cloud.points_m, self.config.assoc_voxel_m)
        best, best_overlap = None, 0.0
        for t in self.tracks:
            shared = np.intersect1d(keys, t.voxels, assume_unique=True).size
            overlap = shared / min(len(keys), len(t.voxels))
            if overlap > best_overlap:
                best, best_overlap = t, overlap
        if best is None or best_overlap < self.config.min_overlap:
            best = Track(len(self.tracks))
            self.tracks.append(best)
        best.clouds.append(cloud)
        best.voxels = np.union1d(best.voxels, keys)
        best.views += 1
        return best

    def merge_adjacent(self) -> int:
        """Merge tracks whose voxels touch (26-neighbours at ``assoc_voxel_m``): fragments of one
        object seen apart (a bar seen alone from afar). Objects of a scene stand at least the
        robot's width apart, far more than a voxel. Returns the number of merges."""
        merges = 0
        changed = True
        while changed:
            changed = False
            for i, a in enumerate(self.tracks):
                grown = _grow(a.voxels)
                for b in self.tracks[i + 1 :]:
                    if np.intersect1d(grown, b.voxels, assume_unique=True).size:
                        a.clouds += b.clouds
                        a.voxels = np.union1d(a.voxels, b.voxels)
                        a.views += b.views
                        self.tracks.remove(b)
                        merges += 1
                        changed = True
                        break
                if changed:
                    break
        for k, t in enumerate(self.tracks):
            t.index = k
        return merges

    def confirmed(self) -> list[Track]:
        """Tracks detected in at least ``min_views`` frames."""
        return [t for t in self.tracks if t.views >= self.config.min_views]

"""Edge-preserving smoothing of a depth frame before back-projection (a bilateral filter).

Each pixel's depth becomes the weighted mean of the returns in the ``(2 radius_px + 1)``-pixel
square around it, a neighbour ``j`` of pixel ``i`` weighing

    w_ij = exp(-(d_j - d_i)^2 / (2 (range_sigmas * sigma_i)^2)),

where ``sigma_i`` is pixel ``i``'s own noise standard deviation (:attr:`DepthFrame.std_m`,
:class:`~gat_sim.perception.sensing.DepthNoiseModel`): neighbours on the same surface average,
a neighbour across a depth step of several ``sigma_i`` (an object's rim over the floor behind it)
hardly counts, and a pixel with no return counts not at all. The filtered pixel's standard
deviation is reported as ``sqrt(sum_j w_ij^2 sigma_j^2) / sum_j w_ij``, the figure for fixed
weights, which the fusion and the plane fit's inlier band read. The weights are not fixed: they
favour neighbours near the centre pixel's own noisy depth, so part of its noise stays, and on a
flat frame at 1 % noise the filtered depth's error is about 1.45 times the reported figure
(0.29-0.31 sigma against 0.20 sigma at ``range_sigmas`` 2; 1.1-1.2 times at 3; tested).

Why: the fusion averages points per 1.5 cm voxel (:class:`~gat_sim.perception.clouds.FusionConfig`),
and with 1 % depth noise (1 cm at 1 m) the points of a surface fall into two or three layers of
voxels, so the fused cloud of a 12 x 10 cm pedal is a slab 3-4 cm thick. The normals of its
points from their 24 nearest neighbours (:attr:`~gat_sim.perception.planes.PlaneFitConfig.k_normal`)
were 24-40° off (median; no-prior seed 0's fused clouds, half beyond the fit's 25° normal
test) and even a 0.4 x 0.44 m seat's 16-19°; RANSAC's inliers of a small plane were then a
self-consistent tilted slice of the slab, and pedals were fitted 9-26° off level, some too tilted
to be named. A filter on the image, where a surface's neighbours are known, removes that before
the points are binned. ``benchmarks/bench_perception.py --seeds 0 1 2`` (known categories):
median normal error 0.44° -> 0.08°, centroid 9.2 -> 5.4 mm, area IoU 0.831 -> 0.832, names
93.9 -> 98.2 %; pedals' median normal error 12.4° -> 1.4° (largest 26.4° -> 3.1°), all 14
named (11); zero-shot IoU 0.82 -> 0.94; 0.80 s per object (0.79).

Assumption (stated because it flatters the filter): the noise model draws every pixel's noise
independently, so averaging n neighbours divides it by about sqrt(n). A real time-of-flight
camera's noise is partly correlated between neighbouring pixels (multipath, the sensor's own
on-chip filtering: the pmd Royale pipeline filters spatially before its "1 % of distance"), so
on a real flexx2 this step gains less than it does here.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from gat_sim.errors import InvalidArgumentError
from gat_sim.perception.sensing import DepthFrame

__all__ = ["DepthFilterConfig", "smooth_depth"]


@dataclass(frozen=True)
class DepthFilterConfig:
    """Settings of :func:`smooth_depth` (see the module docstring).

    Attributes:
        radius_px: Half size of the square neighbourhood [px]; 0 turns the filter off. 2 (5 x 5)
            against 1 (3 x 3) in ``bench_perception.py --seeds 0 1 2``: names 98.2 against
            96.5 %, pedals' median normal error 1.4° against 2.3° (largest 3.1° against 6.7°),
            zero-shot IoU 0.94 against 0.89.
        range_sigmas: Depth difference, in the centre pixel's noise standard deviations, at
            which a neighbour's weight falls to exp(-1/2) [-]. Two noisy returns of one surface
            differ by sqrt(2) sigma in the mean, so at 2 they keep most of their weight (0.78 on
            average), while a step of 6 sigma keeps exp(-4.5) = 1 %. At 3 (``bench_perception.py
            --seeds 0 1 2``): names 97.4 %, IoU 0.824, pedals' largest normal error 7.1°.
    """

    radius_px: int = 2
    range_sigmas: float = 2.0

    def __post_init__(self) -> None:
        if self.radius_px < 0:
            raise InvalidArgumentError(f"radius_px must be >= 0, got {self.radius_px}")
        if not self.range_sigmas > 0:
            raise InvalidArgumentError(f"range_sigmas must be > 0, got {self.range_sigmas}")


def smooth_depth(frame: DepthFrame, config: DepthFilterConfig | None = None) -> DepthFrame:
    """``frame`` with its depth and noise standard deviation filtered (module docstring);
    pixels with no return stay without one. ``radius_px == 0``: the frame itself."""
    cfg = config if config is not None else DepthFilterConfig()
    r = cfg.radius_px
    if r == 0:
        return frame
    valid = np.isfinite(frame.depth_m)
    depth = np.where(valid, frame.depth_m, 0.0)
    var = np.where(valid, frame.std_m, 0.0) ** 2
    h, w = depth.shape
    pad_d, pad_var, pad_ok = np.pad(depth, r), np.pad(var, r), np.pad(valid, r)
    with np.errstate(divide="ignore"):
        inv = np.where(valid, 1.0 / (2.0 * cfg.range_sigmas**2 * np.maximum(var, 1e-300)), 0.0)
    total = np.zeros((h, w))
    weight = np.zeros((h, w))
    weight_var = np.zeros((h, w))
    for dy in range(2 * r + 1):
        for dx in range(2 * r + 1):
            d = pad_d[dy : dy + h, dx : dx + w]
            wt = pad_ok[dy : dy + h, dx : dx + w] * np.exp(-((d - depth) ** 2) * inv)
            total += wt * d
            weight += wt
            weight_var += wt**2 * pad_var[dy : dy + h, dx : dx + w]
    out_depth = np.full((h, w), np.inf)
    out_std = np.full((h, w), np.inf)
    out_depth[valid] = total[valid] / weight[valid]
    out_std[valid] = np.sqrt(weight_var[valid]) / weight[valid]
    return replace(frame, depth_m=out_depth, std_m=out_std)

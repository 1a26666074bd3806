"""The depth frame's edge-preserving filter: noise down, steps kept, no return stays none."""

import numpy as np
import pytest

from gat_sim.errors import InvalidArgumentError
from gat_sim.perception.depth_filter import DepthFilterConfig, smooth_depth
from gat_sim.perception.sensing import DepthFrame, DepthNoiseModel, Intrinsics

H, W = 40, 50
NOISE = DepthNoiseModel()


def _frame(exact: np.ndarray, seed: int = 0) -> DepthFrame:
    """A frame of ``exact`` depth [m] (inf: no return) with the default noise model's noise."""
    rng = np.random.default_rng(seed)
    returns = np.isfinite(exact)
    measured = np.full(exact.shape, np.inf)
    measured[returns] = exact[returns] * (1.0 + NOISE.relative_std * rng.normal(size=returns.sum()))
    std = np.full(exact.shape, np.inf)
    std[returns] = NOISE.std_m(measured[returns])
    return DepthFrame(
        0.0,
        measured,
        std,
        np.full(exact.shape, -1),
        Intrinsics.from_fovy(W, H, 45.0),
        np.zeros(3),
        np.eye(3),
    )


def test_a_flat_surfaces_noise_falls_by_the_filters_own_estimate():
    exact = np.full((H, W), 1.0)
    out = smooth_depth(_frame(exact))
    inner = (slice(2, -2), slice(2, -2))
    err = (out.depth_m - exact)[inner]
    # 25 neighbours at weights averaging about 0.8: the noise falls to about a third.
    assert np.std(err) < 0.35 * 0.01
    assert abs(np.mean(err)) < 0.001
    # The reported figure is the fixed-weight one; the weights' pull towards the centre pixel's
    # own noise leaves about 1.45 times it (module docstring).
    reported = float(np.median(out.std_m[inner]))
    assert 1.2 * reported < np.std(err) < 1.7 * reported


def test_a_step_of_many_sigmas_is_kept_where_a_plain_mean_would_blur_it():
    exact = np.full((H, W), 1.0)
    exact[:, W // 2 :] = 1.3  # an object's rim 0.3 m in front of what is behind it: 30 sigma
    frame = _frame(exact)
    edge = (slice(2, -2), slice(W // 2 - 2, W // 2 + 2))
    kept = smooth_depth(frame)
    blurred = smooth_depth(frame, DepthFilterConfig(range_sigmas=1e6))
    assert np.max(np.abs(kept.depth_m - exact)[edge]) < 0.03
    assert np.max(np.abs(blurred.depth_m - exact)[edge]) > 0.1


def test_pixels_with_no_return_stay_without_one_and_pull_no_neighbour():
    exact = np.full((H, W), 2.0)
    exact[10:20, 10:20] = np.inf
    out = smooth_depth(_frame(exact))
    assert np.isinf(out.depth_m[10:20, 10:20]).all()
    assert np.isinf(out.std_m[10:20, 10:20]).all()
    ring = np.isfinite(out.depth_m)
    assert np.max(np.abs(out.depth_m[ring] - 2.0)) < 0.05


def test_radius_zero_is_no_filter_and_bad_settings_are_named():
    frame = _frame(np.full((H, W), 1.0))
    assert smooth_depth(frame, DepthFilterConfig(radius_px=0)) is frame
    with pytest.raises(InvalidArgumentError, match="radius_px"):
        DepthFilterConfig(radius_px=-1)
    with pytest.raises(InvalidArgumentError, match="range_sigmas"):
        DepthFilterConfig(range_sigmas=0.0)

"""Fusion: association by voxel overlap, confirmation, fragment merging, voxel averaging."""

import numpy as np
import pytest

from gat_sim.errors import InvalidArgumentError
from gat_sim.perception.clouds import FusionConfig, ObjectTracks, Track, ViewCloud


def _cloud(center, n=400, std=0.01, label="chair", seed=0, size=0.3):
    rng = np.random.default_rng(seed)
    pts = np.asarray(center) + rng.uniform(-size / 2, size / 2, (n, 3))
    to_cam = np.tile([0.0, 0.0, 1.0], (n, 1))
    return ViewCloud(pts, np.full(n, std), to_cam, label, "obj")


def test_views_of_one_object_join_one_track_and_confirm_it():
    tracks = ObjectTracks()
    a = tracks.add(_cloud((1, 1, 0.5), seed=0))
    b = tracks.add(_cloud((1.02, 1, 0.5), seed=1, label="leg_trainer"))
    assert a is b and len(tracks.tracks) == 1
    assert tracks.confirmed() == [a] and a.views == 2
    # Tie of votes: the first label seen.
    assert a.label == "chair"


def test_an_object_two_metres_away_starts_its_own_unconfirmed_track():
    tracks = ObjectTracks()
    tracks.add(_cloud((1, 1, 0.5)))
    tracks.add(_cloud((1, 1, 0.5), seed=2))
    tracks.add(_cloud((3, 1, 0.5)))
    assert len(tracks.tracks) == 2
    assert len(tracks.confirmed()) == 1


def test_touching_fragments_merge_and_distant_ones_do_not():
    tracks = ObjectTracks()
    tracks.add(_cloud((1.0, 1, 0.5), size=0.1))
    tracks.add(_cloud((1.14, 1, 0.5), size=0.1, seed=3))  # 4 cm gap: adjacent voxels
    tracks.add(_cloud((2.0, 1, 0.5), size=0.1, seed=4))
    assert len(tracks.tracks) == 3
    assert tracks.merge_adjacent() == 1
    assert sorted(t.views for t in tracks.tracks) == [1, 2]


def test_fused_points_average_per_voxel_and_divide_the_noise():
    cloud = ViewCloud(
        np.array([[0.001, 0.001, 0.001], [0.003, 0.003, 0.003], [0.5, 0.5, 0.5]]),
        np.array([0.02, 0.02, 0.02]),
        np.tile([0.0, 0.0, 1.0], (3, 1)),
        "chair",
    )
    tracks = ObjectTracks(FusionConfig(min_component_frac=0.0))
    t = tracks.add(cloud)
    fused = t.fused(tracks.config)
    assert len(fused) == 2
    i = int(np.argmin(fused.points_m[:, 0]))
    np.testing.assert_allclose(fused.points_m[i], [0.002] * 3)
    assert fused.std_m[i] == pytest.approx(0.02 / np.sqrt(2))


def test_isolated_specks_are_dropped_from_the_fused_cloud():
    main = _cloud((1, 1, 0.5), n=2000)
    speck = ViewCloud(np.array([[3.0, 3.0, 0.5]]), np.array([0.01]), np.array([[0.0, 0, 1]]), "c")
    tracks = ObjectTracks()
    t = tracks.add(main)
    t.clouds.append(speck)
    fused = t.fused(tracks.config)
    assert fused.points_m[:, 0].max() < 2.0


def test_fusion_config_rejects_bad_values():
    with pytest.raises(InvalidArgumentError, match="min_views"):
        FusionConfig(min_views=0)


def test_a_view_cloud_knows_how_far_each_point_lies_from_the_image_edge():
    from gat_sim.perception.clouds import view_cloud
    from gat_sim.perception.detection import Detection
    from gat_sim.perception.sensing import DepthFrame, DepthNoiseModel, Intrinsics

    h, w = 6, 8
    depth = np.full((h, w), 2.0)
    depth[0, 3] = np.inf  # no return: no point
    mask = np.zeros((h, w), dtype=bool)
    mask[0:3, 2:5] = True  # reaches the top row
    frame = DepthFrame(
        0.0,
        depth,
        DepthNoiseModel().std_m(depth),
        np.full((h, w), -1),
        Intrinsics.from_fovy(w, h, 45.0),
        np.zeros(3),
        np.eye(3),
    )
    cloud = view_cloud(frame, Detection("chair", 1.0, mask))
    rows, cols = np.nonzero(mask & np.isfinite(depth))
    expect = np.minimum(np.minimum(rows, h - 1 - rows), np.minimum(cols, w - 1 - cols))
    assert cloud.border_px is not None
    assert cloud.border_px.tolist() == expect.tolist()
    assert len(cloud.border_px) == len(cloud.points_m) == 8
    assert sorted(set(cloud.border_px.tolist())) == [0, 1, 2]
    keep = cloud.border_px > 0
    assert cloud.subset(keep).border_px.tolist() == cloud.border_px[keep].tolist()


def test_a_tied_label_vote_is_reported_and_the_first_seen_label_wins_it():
    def one(label):
        return ViewCloud(np.zeros((1, 3)), np.full(1, 0.01), np.array([[0.0, 0, 1]]), label)

    track = Track(0, [one("leg_trainer"), one("chair")], views=2)
    assert track.label_tied and track.label == "leg_trainer"
    track.clouds.append(one("chair"))
    assert not track.label_tied and track.label == "chair"
    assert not Track(1, [one("chair")], views=1).label_tied


def test_point_normals_of_some_points_are_those_of_all_points_at_them():
    from gat_sim.perception.clouds import point_normals

    rng = np.random.default_rng(5)
    # A noisy wall x = 2 seen from the origin, and a floor patch beside it.
    wall = np.column_stack([np.full(300, 2.0), rng.uniform(-0.5, 0.5, 300), rng.uniform(0, 1, 300)])
    floor = np.column_stack([rng.uniform(0, 1.5, 200), rng.uniform(-0.5, 0.5, 200), np.zeros(200)])
    pts = np.vstack([wall, floor]) + rng.normal(0, 0.002, (500, 3))
    to_cam = -pts / np.linalg.norm(pts, axis=1, keepdims=True)
    to_cam[300:] = [0.0, 0.0, 1.0]  # the floor seen from above
    every = point_normals(pts, to_cam, 24)
    some = np.array([3, 50, 299, 300, 420])
    np.testing.assert_array_equal(point_normals(pts, to_cam, 24, some), every[some])
    inner = (np.abs(wall[:, 1]) < 0.4) & (wall[:, 2] > 0.1) & (wall[:, 2] < 0.9)
    assert np.all(every[:300][inner] @ [-1.0, 0, 0] > 0.99)  # turned towards the camera
    assert np.median(every[300:] @ [0, 0, 1.0]) > 0.99

"""gat-sim transfer: the NN kept over GAT runs, measured alone on held-out patrols."""

import json

import numpy as np
import pytest

from experiments import transfer
from experiments.cli import main
from gat_sim.errors import InvalidArgumentError
from planners.generators.nn import NNGenerator


@pytest.mark.slow
def test_the_saved_weights_reproduce_the_after_gap_and_the_curve_ends_there(tmp_path):
    weights = tmp_path / "nn.npz"
    doc = transfer.run_transfer(8, [5, 6], [1], tmp_path, save_weights=weights)
    on_disk = json.loads((tmp_path / "transfer.json").read_text())
    assert on_disk["train_seeds"] == [5, 6] and on_disk["test_seeds"] == [1]
    assert len(on_disk["nn_gap_before"]) == len(on_disk["nn_gap_after"]) == 1
    assert len(on_disk["curve"]) == 3 and on_disk["curve"][-1] == on_disk["nn_gap_after"][0]
    assert on_disk["curve"][0] == on_disk["nn_gap_before"][0]
    problem, best = transfer.held_out_instance(8, 1)
    assert transfer.nn_alone_gap(NNGenerator.load(weights), problem, best, 1) == pytest.approx(
        doc["nn_gap_after"][0],
        abs=1e-6,  # weights are stored as float32
    )
    assert transfer.nn_alone_gap(NNGenerator.pretrained(), problem, best, 1) == pytest.approx(
        doc["nn_gap_before"][0]
    )
    assert (tmp_path / "learning_curve.png").stat().st_size > 5_000


@pytest.mark.parametrize(
    ("train", "test", "message"),
    [
        ([1, 2], [2], "in both sets: \\[2\\]"),
        ([], [0], "--train-seeds needs at least one seed"),
        ([1, 1], [0], "--train-seeds has repeats"),
        ([1], [-4], "--test-seeds must be non-negative"),
    ],
)
def test_bad_seed_sets_are_refused_before_any_run(tmp_path, train, test, message):
    with pytest.raises(InvalidArgumentError, match=message):
        transfer.run_transfer(8, train, test, tmp_path)
    assert not (tmp_path / "transfer.json").exists()


def test_the_command_exits_2_with_one_line_on_overlapping_seeds(tmp_path, capsys):
    code = main(["transfer", "--train-seeds", "3", "--test-seeds", "3", "--out", str(tmp_path)])
    assert code == 2
    err = capsys.readouterr().err.strip()
    assert "in both sets: [3]" in err and len(err.splitlines()) == 1


@pytest.mark.slow
@pytest.mark.parametrize("features", ["base", "tour"])
def test_fitting_the_am_tours_trains_the_nn_and_is_recorded_as_such(tmp_path, features):
    doc = transfer.run_transfer(
        8, [5, 6], [1], tmp_path, fit="tours", features=features, save_weights=tmp_path / "w.npz"
    )
    on_disk = json.loads((tmp_path / "transfer.json").read_text())
    assert (on_disk["fit"], on_disk["features"]) == ("tours", features)
    trained = NNGenerator.load(tmp_path / "w.npz")
    assert trained.config.tour_features == (features == "tour")
    shipped = NNGenerator.pretrained().params["W1"].astype("float32")
    assert not (trained.params["W1"][: len(shipped)] == shipped).all()
    if features == "tour":  # the added inputs were learned, not left at zero
        assert np.abs(trained.params["W1"][len(shipped) :]).max() > 0.01
    assert len(doc["curve"]) == 3
    # Both start from the pretrained network's behaviour: the same gap before.
    problem, best = transfer.held_out_instance(8, 1)
    assert doc["nn_gap_before"][0] == pytest.approx(
        transfer.nn_alone_gap(NNGenerator.pretrained(), problem, best, 1)
    )


def test_an_unknown_fit_or_feature_set_is_refused_naming_the_valid_ones(tmp_path):
    with pytest.raises(InvalidArgumentError, match="fit must be one of gat, tours, got 'lkh'"):
        transfer.run_transfer(8, [5], [1], tmp_path, fit="lkh")
    with pytest.raises(InvalidArgumentError, match="features must be one of tour, base, got 'x'"):
        transfer.run_transfer(8, [5], [1], tmp_path, features="x")


@pytest.mark.slow
def test_saved_weights_go_into_a_new_folder_and_the_record_names_the_file_written(tmp_path):
    weights = tmp_path / "nodir" / "sub" / "w.npz"
    doc = transfer.run_transfer(8, [5], [1], tmp_path / "out", save_weights=weights)
    on_disk = json.loads((tmp_path / "out" / "transfer.json").read_text())
    assert on_disk["weights"] == doc["weights"] == str(weights)
    assert sorted(p.name for p in weights.parent.iterdir()) == ["w.npz"]  # no temporary left
    problem, best = transfer.held_out_instance(8, 1)
    assert transfer.nn_alone_gap(NNGenerator.load(weights), problem, best, 1) == pytest.approx(
        doc["nn_gap_after"][0], abs=1e-6
    )


def _no_training(monkeypatch):
    def trained(*args, **kwargs):
        raise AssertionError("trained before refusing --save-weights")

    monkeypatch.setattr(transfer, "held_out_instance", trained)
    monkeypatch.setattr(transfer, "run_gat", trained)


@pytest.mark.parametrize(
    ("where", "message"),
    [
        (".", "cannot write --save-weights {tmp}: it is a folder"),
        ("w", "--save-weights must name a .npz file, got {tmp}/w (e.g. {tmp}/w.npz)"),
        ("w.npy", "--save-weights must name a .npz file, got {tmp}/w.npy (e.g. {tmp}/w.npy.npz)"),
        ("a_file/w.npz", "cannot create output folder {tmp}/a_file: "),
    ],
)
def test_a_weights_path_that_cannot_be_written_is_refused_before_any_training(
    tmp_path, monkeypatch, capsys, where, message
):
    _no_training(monkeypatch)
    (tmp_path / "a_file").write_text("")
    out = tmp_path / "out"
    weights = tmp_path / where if where != "." else tmp_path
    argv = ["transfer", "--train-seeds", "5", "--test-seeds", "1", "--out", str(out)]
    assert main([*argv, "--save-weights", str(weights)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1
    assert err.startswith(f"gat-sim transfer: error: {message.format(tmp=tmp_path)}")
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]

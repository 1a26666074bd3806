import numpy as np
import pytest

from gat_sim.errors import ModelError
from gat_sim.rules import Rule
from gat_sim.tasks import Op, Subtask
from planners.analytical_model import AnalyticalModel
from planners.gat import random_permutation_sequence
from planners.generators.base import Feedback, Generator
from planners.generators.nn import FEATURES, TOUR_FEATURES, NNConfig, NNGenerator
from planners.generators.train import random_problem
from planners.logic import (
    count_by_rule,
    object_order,
    repair,
    sequence_path_length_m,
    verify,
)
from planners.problem import PlanningProblem, ProblemKind


def _mean_violations(gen, problem, seed, n=8, feedback=None):
    rng = np.random.default_rng(seed)
    seqs = [gen.propose(problem, feedback or Feedback(), rng) for _ in range(n)]
    viol = [len(verify(s, problem)) for s in seqs]
    length = [sequence_path_length_m(repair(s, problem), problem) for s in seqs]
    return float(np.mean(viol)), float(np.mean(length)), seqs


def test_both_generators_follow_the_protocol():
    assert isinstance(NNGenerator(seed=0), Generator)


def test_an_untrained_network_makes_the_mistakes_of_an_untrained_planner():
    p = random_problem(np.random.default_rng(1), ProblemKind.DISINFECTION, n_targets=6)
    _, _, seqs = _mean_violations(NNGenerator(seed=0), p, seed=0)
    counts = count_by_rule(v for s in seqs for v in verify(s, p))
    for rule in (
        Rule.NAVIGATE_BEFORE_DISINFECT,
        Rule.LAMP_ON_BEFORE_DISINFECT,
        Rule.EACH_SURFACE_ONCE,
        Rule.VISIT_EACH_TARGET_ONCE,
    ):
        assert counts[rule.value] > 0, rule


def test_the_pretrained_network_makes_fewer_mistakes_than_an_untrained_one():
    rng = np.random.default_rng(7)
    problems = [random_problem(rng) for _ in range(6)]
    untrained = [_mean_violations(NNGenerator(seed=0), p, seed=1, n=3)[0] for p in problems]
    pretrained = [_mean_violations(NNGenerator.pretrained(), p, seed=1, n=3)[0] for p in problems]
    assert np.mean(pretrained) < 0.2 * np.mean(untrained)


@pytest.mark.slow
def test_fine_tuning_on_the_am_sequence_lowers_loss_violations_and_path_length():
    p = random_problem(np.random.default_rng(2), ProblemKind.DISINFECTION, n_targets=8)
    am = AnalyticalModel(p)
    target = am.evaluate(random_permutation_sequence(p, np.random.default_rng(0)), seed=0).sequence
    gen = NNGenerator(seed=3)
    fb = Feedback(best_sequence=tuple(target))
    v0, l0, _ = _mean_violations(gen, p, seed=4, feedback=fb)
    losses = []
    for _ in range(15):
        gen.propose(p, fb, np.random.default_rng(0))  # the context it learns in
        losses.append(gen.learn(p, target))
    v1, l1, _ = _mean_violations(gen, p, seed=4, feedback=fb)
    assert losses[-1] < 0.3 * losses[0]
    assert v1 < 0.3 * v0
    assert l1 < l0


def test_the_analytic_gradient_matches_finite_differences():
    p = random_problem(np.random.default_rng(4), ProblemKind.DISINFECTION, n_targets=3)
    gen = NNGenerator(seed=5)
    target = repair([], p)
    batch = gen.replay(p, target, hint=object_order(target, p))
    _, grads = gen.loss_and_grads(*batch)
    rng = np.random.default_rng(0)
    for key in ("W1", "b1", "w2"):
        idx = tuple(rng.integers(0, s) for s in gen.params[key].shape)
        h = 1e-6
        gen.params[key][idx] += h
        up = gen.loss_and_grads(*batch)[0]
        gen.params[key][idx] -= 2 * h
        down = gen.loss_and_grads(*batch)[0]
        gen.params[key][idx] += h
        assert grads[key][idx] == pytest.approx((up - down) / (2 * h), rel=1e-4, abs=1e-8)


def test_a_proposal_is_reproducible_from_its_seed_and_varies_with_it():
    p = PlanningProblem.patrol(np.random.default_rng(0).uniform(0, 20, (30, 2)))
    gen = NNGenerator.pretrained()
    a = gen.propose(p, Feedback(), np.random.default_rng(1))
    b = gen.propose(p, Feedback(), np.random.default_rng(1))
    c = gen.propose(p, Feedback(), np.random.default_rng(2))
    assert a == b and a != c


def test_a_large_patrol_proposal_is_a_full_sequence():
    p = PlanningProblem.patrol(np.random.default_rng(0).uniform(0, 20, (125, 2)))
    seq = NNGenerator.pretrained().propose(p, Feedback(), np.random.default_rng(0))
    assert 100 <= len(seq) <= 4 * 125 + 10


def test_weights_round_trip_and_mismatched_files_are_refused(tmp_path):
    gen = NNGenerator(seed=1)
    gen.save(tmp_path / "w.npz", note="test")
    back = NNGenerator.load(tmp_path / "w.npz")
    assert np.allclose(back.params["W1"], gen.params["W1"], atol=1e-6)
    np.savez(
        tmp_path / "bad.npz",
        features=np.asarray(FEATURES[:-1]),
        W1=np.zeros((2, 2)),
        b1=np.zeros(2),
        w2=np.zeros(2),
    )
    with pytest.raises(ModelError, match="trained on features"):
        NNGenerator.load(tmp_path / "bad.npz")
    with pytest.raises(ModelError, match="must have shape"):
        NNGenerator({"W1": np.zeros((2, 2)), "b1": np.zeros(2), "w2": np.zeros(2)})


def test_tour_features_added_at_zero_weight_leave_the_proposals_as_they_were():
    base = NNGenerator.pretrained()
    tour = base.with_tour_features()
    assert tour.config.features == FEATURES + TOUR_FEATURES
    assert tour.params["W1"].shape == (len(FEATURES) + len(TOUR_FEATURES), base.config.hidden)
    p = PlanningProblem.patrol(np.random.default_rng(3).uniform(0, 20, (30, 2)))
    q = random_problem(np.random.default_rng(5), ProblemKind.DISINFECTION, n_targets=6)
    for problem in (p, q):
        for seed in (0, 1):
            a = base.propose(problem, Feedback(), np.random.default_rng(seed))
            b = tour.propose(problem, Feedback(), np.random.default_rng(seed))
            assert a == b
    with pytest.raises(ModelError, match="already has the tour features"):
        tour.with_tour_features()


def test_tour_features_of_a_patrol_on_a_line():
    # Start at 0; targets at x = 1, 2, 10 (scale: the median nearest-neighbour distance, 1 m).
    p = PlanningProblem.patrol(
        np.asarray([[1.0, 0.0], [2.0, 0.0], [10.0, 0.0]]), start_pose=(0, 0, 0)
    )
    gen = NNGenerator.pretrained().with_tour_features()
    first = [Subtask(Op.NAVIGATE, target=p.targets[0].object_id)]
    X, starts, _ = gen.replay(p, first)
    col = {name: len(FEATURES) + i for i, name in enumerate(TOUR_FEATURES)}
    nav = slice(3, 6)  # NAVIGATE rows of the three targets
    at_start, after_one = X[starts[0] :][nav], X[starts[1] :][nav]
    # Nearest other unvisited target: 1, 1 and 8 m at the start; after visiting x = 1, the
    # target at x = 2 has no near one left (x = 10 is 8 m away).
    assert np.allclose(at_start[:, col["log_nearest_other_unvisited"]], np.log1p([1, 1, 8]))
    assert np.allclose(after_one[:, col["log_nearest_other_unvisited"]], np.log1p([1, 8, 8]))
    assert np.allclose(at_start[:, col["unvisited_within_2_scales"]], [0.1, 0.1, 0.0])
    assert np.allclose(at_start[:, col["log_distance_to_start"]], np.log1p([1, 2, 10]))
    assert np.allclose(after_one[:, col["visited_frac"]], 1 / 3)
    assert np.allclose(
        after_one[:, col["log_distance_to_start_x_visited_frac"]], np.log1p([1, 2, 10]) / 3
    )
    # From 0 to x = 1: going on to x = 2 or 10 moves away from the start by 1 or 9 m.
    assert np.allclose(at_start[:, col["away_from_previous"]], 0.0)
    assert np.allclose(after_one[:, col["away_from_previous"]], np.tanh([0.0, 1.0, 9.0]))


def test_tour_feature_weights_round_trip_and_a_config_that_disagrees_is_refused(tmp_path):
    tour = NNGenerator(seed=2).with_tour_features()
    tour.params["W1"][len(FEATURES) :] = 0.5
    tour.save(tmp_path / "t.npz")
    back = NNGenerator.load(tmp_path / "t.npz")
    assert back.config.tour_features
    assert np.allclose(back.params["W1"], tour.params["W1"], atol=1e-6)
    with pytest.raises(
        ModelError, match="has tour features, the config asks for tour_features=False"
    ):
        NNGenerator.load(tmp_path / "t.npz", NNConfig())


def test_the_gradient_with_tour_features_matches_finite_differences():
    p = PlanningProblem.patrol(np.random.default_rng(7).uniform(0, 10, (8, 2)))
    gen = NNGenerator(seed=3, config=NNConfig(tour_features=True))
    target = repair([], p)
    batch = gen.replay(p, target, hint=())
    _, grads = gen.loss_and_grads(*batch)
    for row in range(len(FEATURES), len(FEATURES) + len(TOUR_FEATURES)):
        h = 1e-6
        gen.params["W1"][row, 0] += h
        up = gen.loss_and_grads(*batch)[0]
        gen.params["W1"][row, 0] -= 2 * h
        down = gen.loss_and_grads(*batch)[0]
        gen.params["W1"][row, 0] += h
        assert grads["W1"][row, 0] == pytest.approx((up - down) / (2 * h), rel=1e-4, abs=1e-8)

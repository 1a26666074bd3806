import numpy as np
import pytest

from gat_sim.errors import ModelError
from gat_sim.rules import Rule
from planners.analytical_model import AnalyticalModel
from planners.gat import random_permutation_sequence
from planners.generators.base import Feedback, Generator
from planners.generators.nn import FEATURES, NNGenerator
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

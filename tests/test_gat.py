import itertools
import json

import numpy as np
import pytest

from gat_sim.errors import InvalidArgumentError
from gat_sim.tasks import sequence_from_json
from planners.gat import GATConfig, run_gat, run_generator_only
from planners.generators.nn import NNGenerator
from planners.generators.train import random_problem
from planners.logic import verify
from planners.problem import PlanningProblem, ProblemKind


def _patrol(n, seed):
    return PlanningProblem.patrol(np.random.default_rng(seed).uniform(0, 20, (n, 2)))


def _check_e1(n, seed):
    p = _patrol(n, seed)
    cfg = GATConfig(seed=seed)
    res = run_gat(p, NNGenerator.pretrained(), cfg)
    assert res.converged and len(res.history) <= cfg.k_max + 1
    assert verify(res.sequence, p) == []
    assert res.history[-1].violations["logic"] == 0
    base = run_generator_only(p, NNGenerator.pretrained(), res.generator_calls, seed=seed)
    assert res.path_length_m < base.path_length_m
    # Both curves fall: the AM's length never rises and ends below S_0's, the NN's loss ends
    # below where it started.
    am = [h.L_am for h in res.history]
    assert all(b <= a + 1e-9 for a, b in itertools.pairwise(am)) and am[-1] < res.L_0
    losses = [h.nn_loss for h in res.history]
    assert len(losses) >= 2 and losses[-1] < losses[0]
    return res, base


@pytest.mark.slow
def test_gat_converges_on_51_waypoints_and_beats_the_generator_alone():
    _check_e1(51, seed=0)


@pytest.mark.slow
def test_gat_converges_on_125_waypoints_and_beats_the_generator_alone():
    _check_e1(125, seed=1)


def test_lambda_falls_by_theta_to_its_floor_and_epsilon_follows_algorithm_1():
    p = _patrol(40, 3)
    cfg = GATConfig(k_max=7, theta=0.02, lambda_min=0.8, grad_min=-1e9)  # cannot converge
    res = run_gat(p, NNGenerator.pretrained(), cfg)
    assert not res.converged and [h.k for h in res.history] == list(range(1, 9))  # K > K_max
    lam = [h.lambda_k for h in res.history]
    assert lam[0] == 1.0
    for h, nxt in zip(res.history, lam[1:], strict=False):
        floor = max(0.8, h.L_am / res.L_approx)
        assert nxt == pytest.approx(max(floor, h.lambda_k - 0.02))
    assert lam[-1] < 1.0
    for h in res.history:
        assert h.epsilon_k == pytest.approx(h.L_nn - h.lambda_k * res.L_approx)
        assert h.violations["spatial"] == h.epsilon_k
        assert h.grad_gat == pytest.approx(
            h.violations["logic"] + h.epsilon_k / res.L_approx + h.violations["temporal"] / 60.0
        )


def test_on_iteration_sees_each_record_as_it_ends_and_changes_nothing():
    p = _patrol(30, 4)
    cfg = GATConfig(k_max=5, grad_min=-1e9)  # cannot converge: K_max + 1 iterations
    seen = []
    res = run_gat(p, NNGenerator.pretrained(), cfg, on_iteration=seen.append)
    assert seen == res.history and len(seen) == cfg.k_max + 1
    plain = run_gat(p, NNGenerator.pretrained(), cfg)
    assert plain.sequence == res.sequence and plain.path_length_m == res.path_length_m


def test_the_target_never_asks_for_less_than_the_am_has_reached():
    # Waypoints on a circle: Christofides' tour is the optimal one, so L_c = L_approx and a
    # target λ_K L_approx < L_c could never be met; the floor keeps λ_K at 1 and GAT converges.
    angles = np.linspace(0.0, 2 * np.pi, 16, endpoint=False)
    p = PlanningProblem.patrol(
        np.c_[5 + 4 * np.cos(angles), 5 + 4 * np.sin(angles)], start_pose=(5.0, 1.0, 0.0)
    )
    res = run_gat(p, NNGenerator(seed=0), GATConfig(lambda_min=0.5))
    assert res.converged and len(res.history) > 3
    assert res.path_length_m == pytest.approx(res.L_approx)
    assert all(h.lambda_k * res.L_approx >= res.path_length_m - 1e-9 for h in res.history)


def test_a_disinfection_plan_over_budget_drops_targets_and_fits():
    p = random_problem(
        np.random.default_rng(5), ProblemKind.DISINFECTION, n_targets=6, time_budget_s=150.0
    )
    res = run_gat(p, NNGenerator.pretrained(), GATConfig(k_max=10))
    assert res.dropped and res.time.total_s <= 150.0
    assert verify(res.sequence, res.problem) == []
    assert res.problem.n_targets == p.n_targets - len(res.dropped)


def test_the_json_document_has_the_plan_command_format():
    p = random_problem(np.random.default_rng(6), ProblemKind.DISINFECTION, n_targets=4)
    doc = json.loads(json.dumps(run_gat(p, NNGenerator.pretrained(), GATConfig(k_max=3)).to_json()))
    assert {"sequence", "path_length_m", "planned_time_s", "history"} <= set(doc)
    assert verify(sequence_from_json(doc), p) == []
    assert {"k", "L_nn", "L_am", "violations", "nn_loss"} <= set(doc["history"][0])
    assert set(doc["history"][0]["violations"]) == {"logic", "spatial", "temporal"}


@pytest.mark.parametrize(
    ("kw", "message"),
    [({"theta": 1.0}, "theta"), ({"k_max": -1}, "k_max"), ({"lambda_min": 0.0}, "lambda_min")],
)
def test_bad_constants_are_refused(kw, message):
    with pytest.raises(InvalidArgumentError, match=message):
        GATConfig(**kw)


NAN, INF = float("nan"), float("inf")


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("k_max", True, "k_max must be an int >= 0, got True"),
        ("k_max", 1.0, "k_max must be an int >= 0, got 1.0"),
        ("theta", "x", "theta (as in Algorithm 1) must be a finite number in [0, 1), got 'x'"),
        ("theta", NAN, "theta (as in Algorithm 1) must be a finite number in [0, 1), got nan"),
        ("lambda_min", NAN, "lambda_min must be a finite number in (0, 1], got nan"),
        ("epsilon_min_rel", NAN, "epsilon_min_rel must be a finite number >= 0, got nan"),
        ("alpha", NAN, "alpha must be a finite number >= 0, got nan"),  # made every ∇L_GAT NaN
        ("beta", -1.0, "beta must be a finite number >= 0, got -1.0"),
        ("gamma", INF, "gamma must be a finite number >= 0, got inf"),
        ("grad_min", NAN, "grad_min must be a number (not NaN) in [-inf, inf], got nan"),
        ("grad_min", "0.5", "grad_min must be a number (not NaN) in [-inf, inf], got '0.5'"),
        ("learn", 1, "learn must be a bool, got 1"),
        ("seed", -1, "seed must be an int >= 0, got -1"),  # numpy's ValueError at run time
        ("seed", "a", "seed must be an int >= 0, got 'a'"),
        ("seed", 1.5, "seed must be an int >= 0, got 1.5"),
        ("am", None, "am must be an AMConfig, got NoneType"),
    ],
)
def test_every_constant_is_checked_at_construction_naming_it_and_its_range(field, value, message):
    with pytest.raises(InvalidArgumentError) as err:
        GATConfig(**{field: value})
    assert str(err.value) == message


def test_the_generator_only_baseline_checks_its_seed_and_call_count():
    p = _patrol(5, 0)
    with pytest.raises(InvalidArgumentError, match=r"^seed must be an int >= 0, got -1$"):
        run_generator_only(p, NNGenerator.pretrained(), 2, seed=-1)
    with pytest.raises(InvalidArgumentError, match=r"^n_calls must be an int >= 1, got True$"):
        run_generator_only(p, NNGenerator.pretrained(), True)


@pytest.mark.slow
def test_an_untrained_generator_learns_the_rules_from_the_am_inside_the_loop():
    p = random_problem(np.random.default_rng(0), ProblemKind.DISINFECTION, n_targets=10)
    res = run_gat(p, NNGenerator(seed=0), GATConfig(seed=0))
    logic = [h.violations["logic"] for h in res.history]
    losses = [h.nn_loss for h in res.history]
    assert res.converged and logic[-1] == 0
    assert np.mean(logic[:3]) > 10 * max(1.0, np.mean(logic[-3:]))
    assert losses[-1] < 0.2 * losses[0]
    assert verify(res.sequence, p) == []


def test_the_generator_registry_makes_each_name_and_refuses_others():
    from gat_sim.errors import UnknownNameError
    from planners.generators.nn import NNGenerator
    from planners.generators.registry import GENERATOR_NAMES, make_generator

    assert GENERATOR_NAMES == ("nn", "llm")
    assert isinstance(make_generator("nn"), NNGenerator)
    with pytest.raises(UnknownNameError, match=r"unknown generator 'gpt'; valid: nn, llm"):
        make_generator("gpt")

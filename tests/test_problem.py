import numpy as np
import pytest

from gat_sim.errors import InvalidArgumentError, UnknownNameError
from planners.problem import PlanningProblem, ProblemKind, SurfaceTask, TargetObject


def _chair(oid="chair_01", xy=(1.0, 0.0), known=True):
    return TargetObject(
        oid,
        (*xy, 0.0),
        (SurfaceTask(f"{oid}/seat", 10.0, 4.0), SurfaceTask(f"{oid}/back", 12.0, 5.0)),
        known=known,
    )


def test_the_euclidean_fallback_measures_straight_lines_from_the_start():
    p = PlanningProblem.euclidean(
        [_chair("a", (3.0, 4.0)), _chair("b", (3.0, 0.0))], (0.0, 0.0, 0.0)
    )
    assert p.distance_m[0, 1] == pytest.approx(5.0)
    assert p.distance_m[1, 2] == pytest.approx(4.0)
    assert p.node_of("b") == 2
    assert p.path_length_m([0, 1, 2]) == pytest.approx(9.0)


def test_a_closed_path_returns_to_the_start():
    p = PlanningProblem.patrol([(3.0, 4.0)], closed=True)
    assert p.kind is ProblemKind.PATROL
    assert p.path_length_m([0, 1]) == pytest.approx(10.0)
    assert p.target_ids == ("wp_000",)


def test_removing_a_target_keeps_the_others_distances():
    p = PlanningProblem.euclidean(
        [_chair("a", (3.0, 4.0)), _chair("b", (3.0, 0.0)), _chair("c", (0.0, 1.0))]
    )
    q = p.without(["b"])
    assert q.target_ids == ("a", "c")
    assert q.distance_m[1, 2] == pytest.approx(p.distance_m[1, 3])
    assert q.distance_m.shape == (3, 3)


def test_unknown_names_list_the_valid_ones():
    p = PlanningProblem.euclidean([_chair("a")])
    with pytest.raises(UnknownNameError, match="valid: a"):
        p.node_of("zzz")
    with pytest.raises(UnknownNameError, match="a/seat"):
        p.surface("a/top")


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: PlanningProblem([_chair()], np.zeros((3, 3))), r"must be \(2, 2\)"),
        (lambda: PlanningProblem([_chair()], np.array([[0, 1.0], [2.0, 0]])), "symmetric"),
        (lambda: PlanningProblem([_chair()], np.array([[0, np.inf], [np.inf, 0]])), "finite"),
        (lambda: PlanningProblem([_chair(), _chair()], np.zeros((3, 3))), "duplicate target ids"),
        (lambda: PlanningProblem.euclidean([_chair()], base_speed_m_per_s=0.0), "> 0"),
        (lambda: PlanningProblem.euclidean([_chair()], time_budget_s=-5.0), ">= 0"),
        (lambda: SurfaceTask("seat", 1.0), "object/part"),
        (lambda: SurfaceTask("a/seat", 0.0), "dwell_s must be > 0"),
        (lambda: TargetObject("a", (0, 0, 0), (SurfaceTask("b/seat", 1.0),)), "another object"),
        (lambda: TargetObject("a", (0, 0)), "three finite numbers"),
        (lambda: TargetObject("a", (0, 0, 0), usage_history=(1, -2)), "counts >= 0"),
        (lambda: PlanningProblem.euclidean([TargetObject("a", (0, 0, 0))]), "no requested surface"),
    ],
)
def test_bad_problems_are_refused_with_a_message_that_says_why(make, message):
    with pytest.raises(InvalidArgumentError, match=message):
        make()


def test_a_problem_round_trips_through_json():
    import json

    from planners.problem import problem_from_json, problem_to_json

    p = PlanningProblem.euclidean(
        [_chair("a", (3.0, 4.0)), _chair("b", (3.0, 0.0), known=False)], time_budget_s=600.0
    )
    q = problem_from_json(json.loads(json.dumps(problem_to_json(p))))
    assert q.targets == p.targets and np.array_equal(q.distance_m, p.distance_m)
    assert q.time_budget_s == 600.0 and q.kind is ProblemKind.DISINFECTION
    with pytest.raises(InvalidArgumentError, match="unknown problem keys"):
        problem_from_json({"targets": [], "colour": 1})


def _timed(travel):
    return PlanningProblem.euclidean(
        [_chair("a", (3.0, 4.0)), _chair("b", (3.0, 0.0))],
        travel_time_s=np.asarray(travel, dtype=float),
    )


def test_travel_times_replace_length_over_speed_and_survive_drops_and_json():
    import json

    from planners.problem import problem_from_json, problem_to_json

    travel = [[0.0, 11.0, 7.0], [11.0, 0.0, 9.0], [7.0, 9.0, 0.0]]
    p = _timed(travel)
    # 0 -> a -> b: 11 s + 9 s, not (5 m + 4 m) / 0.5 m/s.
    assert p.path_time_s([0, 1, 2]) == pytest.approx(20.0)
    assert PlanningProblem.euclidean([_chair("a", (3.0, 4.0))]).path_time_s([0, 1]) == 10.0
    q = p.without(["a"])
    assert q.travel_time_s is not None and q.travel_time_s.tolist() == [[0.0, 7.0], [7.0, 0.0]]
    back = problem_from_json(json.loads(json.dumps(problem_to_json(p))))
    assert back.travel_time_s is not None
    assert back.travel_time_s.tolist() == travel


@pytest.mark.parametrize(
    ("travel", "message"),
    [
        (np.zeros((2, 2)), r"travel_time_s must be \(3, 3\)"),
        ([[0, 1.0, 1], [2.0, 0, 1], [1, 1, 0]], "symmetric within 1e-06 s, differs by 1"),
        ([[0, np.inf, 1], [np.inf, 0, 1], [1, 1, 0]], "finite and >= 0"),
        ([[1.0, 1, 1], [1, 0, 1], [1, 1, 0]], "zero diagonal"),
    ],
)
def test_bad_travel_times_are_refused_with_what_is_wrong(travel, message):
    with pytest.raises(InvalidArgumentError, match=message):
        _timed(travel)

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
        (  # the bound a DISINFECT's dwell is held to (gat_sim.tasks), so the plan can hold it
            lambda: SurfaceTask("a/seat", 1e308),
            r"a/seat: dwell_s must be at most 86400 s, the longest time budget .*, got 1e\+308",
        ),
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


def _patrol_json(**extra):
    """Two waypoints as problem JSON, with ``extra`` top-level fields."""
    targets = [
        {"id": "wp_000", "approach_pose": [1, 2, 0]},
        {"id": "wp_001", "approach_pose": [3, 2, 0]},
    ]
    return {"targets": targets, "kind": "patrol", **extra}


def _chair_json(**fields):
    """One chair with one surface as problem JSON, ``fields`` set on its target entry."""
    target = {"id": "c", "approach_pose": [1, 1, 0], "surfaces": [{"id": "c/seat", "dwell_s": 5}]}
    return {"targets": [{**target, **fields}]}


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (
            _patrol_json(distance_m=[["a", "b", "c"], [1, 2, 3], [1, 2, 3]]),
            "distance_m[0][0] must be a finite number, got 'a'",
        ),
        (
            _patrol_json(distance_m=[[0, 1], [1]]),
            "distance_m must be 3 lists of 3 finite numbers (2 targets + the start), got 2 rows",
        ),
        (
            _patrol_json(distance_m=[[0, 1, 1], [1, 0], [1, 1, 0]]),
            "distance_m must be 3 lists of 3 finite numbers (2 targets + the start); row 1 has "
            "2 numbers",
        ),
        (
            _patrol_json(distance_m=[[0, 1, 1], [1, 0, True], [1, 1, 0]]),
            "distance_m[1][2] must be a finite number, got True",
        ),
        (
            _patrol_json(travel_time_s="x"),
            "travel_time_s must be 3 lists of 3 finite numbers (2 targets + the start), got 'x'",
        ),
        (
            _patrol_json(closed="false"),
            "closed must be a JSON boolean (true or false), got 'false'",
        ),
        (_patrol_json(kind=1), "kind must be one of ['disinfection', 'patrol'], got 1"),
        (_patrol_json(start_pose="123"), "start_pose must be a list of three numbers"),
        (
            _chair_json(known="no"),
            "targets[0] 'c': known must be a JSON boolean (true or false), got 'no'",
        ),
        (
            _chair_json(colour="red"),
            "targets[0] 'c': unknown keys ['colour']; valid: ['approach_pose', 'id', 'known', "
            "'surfaces', 'usage_history']",
        ),
        (
            _chair_json(surfaces=[{"id": "c/seat", "dwell_s": 5, "lamp": 1}]),
            "targets[0] 'c': surfaces[0] 'c/seat': unknown keys ['lamp']; valid: ['arm_time_s', "
            "'dwell_s', 'id']",
        ),
        (
            _chair_json(surfaces=[{"id": "c/seat", "dwell_s": "5"}]),
            "targets[0] 'c': surfaces[0] 'c/seat': dwell_s must be a finite number, got '5'",
        ),
        (
            _chair_json(surfaces=[{"id": "c/seat"}]),
            "targets[0] 'c': surfaces[0] 'c/seat' needs 'id' and 'dwell_s', got keys ['id']",
        ),
        (_chair_json(approach_pose=[True, 0, 0]), "targets[0] 'c': approach_pose must be a list"),
        (
            _chair_json(approach_pose=[float("nan"), 0, 0]),
            "targets[0] 'c': approach_pose must be three finite numbers (x, y, yaw), got (nan,",
        ),
        (_chair_json(usage_history="12"), "targets[0] 'c': usage_history must be a list of counts"),
        (_chair_json(usage_history=[1, 2.5]), "targets[0] 'c': usage_history must be counts >= 0"),
        (
            {"targets": [{"id": 5, "approach_pose": [1, 1, 0]}]},
            "targets[0]: id must be a string, got 5",
        ),
        ({"targets": ["chair"]}, "targets[0] must be an object with keys ['approach_pose', 'id',"),
        (
            {"targets": [{"id": "c"}]},
            "targets[0] 'c' needs 'id' and 'approach_pose', got keys ['id']",
        ),
        ({"targets": {"id": "c"}}, "targets must be a list of target objects, got {'id': 'c'}"),
        ({"kind": "patrol"}, "a problem needs 'targets' (a list of target objects)"),
    ],
)
def test_a_problem_file_is_checked_field_by_field_naming_the_field_and_the_value(data, message):
    from planners.problem import problem_from_json

    with pytest.raises(InvalidArgumentError) as err:
        problem_from_json(data)
    assert str(err.value).startswith(message)


def test_json_booleans_and_string_ids_are_read_as_given():
    from planners.problem import problem_from_json

    closed = problem_from_json(_patrol_json(closed=False))
    assert closed.closed is False and closed.target_ids == ("wp_000", "wp_001")
    unknown = problem_from_json(_chair_json(known=False, usage_history=[0, 3]))
    assert unknown.targets[0].known is False and unknown.targets[0].usage_history == (0, 3)

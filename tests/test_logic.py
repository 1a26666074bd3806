import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from gat_sim.rules import Rule
from gat_sim.tasks import Op, Subtask
from planners.generators.train import random_problem
from planners.logic import (
    LogicConfig,
    count_by_rule,
    object_order,
    repair,
    sequence_path_length_m,
    verify,
)
from planners.problem import PlanningProblem, ProblemKind, SurfaceTask, TargetObject

N, ON, OFF, P = Op.NAVIGATE, Op.UVC_ON, Op.UVC_OFF, Op.PERCEIVE


def _problem():
    chair = TargetObject(
        "chair", (1.0, 0.0, 0.0), (SurfaceTask("chair/seat", 10.0), SurfaceTask("chair/back", 8.0))
    )
    rack = TargetObject("rack", (4.0, 0.0, 0.0), (SurfaceTask("rack/shelf_1", 20.0),), known=False)
    return PlanningProblem.euclidean([chair, rack])


def _d(sid, dwell=None):
    return Subtask(Op.DISINFECT, target=sid, dwell_s=dwell)


GOOD = [
    Subtask(N, target="chair"),
    Subtask(ON),
    _d("chair/seat"),
    _d("chair/back"),
    Subtask(OFF),
    Subtask(N, target="rack"),
    Subtask(P, target="rack"),
    Subtask(ON),
    _d("rack/shelf_1"),
    Subtask(OFF),
]


def _rules(seq, problem=None, config=None):
    return [(v.rule, v.position) for v in verify(seq, problem or _problem(), config)]


def test_a_correct_sequence_has_no_violation():
    assert verify(GOOD, _problem()) == []


def test_disinfecting_away_from_the_object_is_a_navigation_violation():
    seq = [Subtask(N, target="rack"), Subtask(ON), _d("chair/seat"), *GOOD[3:]]
    assert (Rule.NAVIGATE_BEFORE_DISINFECT.value, 2) in _rules(seq)


def test_disinfecting_with_the_lamp_off_and_driving_with_it_on_are_lamp_violations():
    seq = [
        Subtask(N, target="chair"),
        _d("chair/seat"),
        Subtask(ON),
        _d("chair/back"),
        Subtask(N, target="rack"),
        Subtask(P, target="rack"),
        _d("rack/shelf_1"),
    ]
    rules = _rules(seq)
    assert (Rule.LAMP_ON_BEFORE_DISINFECT.value, 1) in rules
    assert (Rule.LAMP_OFF_WHILE_NAVIGATING.value, 4) in rules
    assert (Rule.LAMP_OFF_AT_END.value, len(seq)) in rules


def test_the_lamp_may_stay_on_while_driving_when_the_config_allows_it():
    seq = [
        *GOOD[:4],
        Subtask(N, target="rack"),
        Subtask(P, target="rack"),
        _d("rack/shelf_1"),
        Subtask(OFF),
    ]
    assert Rule.LAMP_OFF_WHILE_NAVIGATING.value in [r for r, _ in _rules(seq)]
    assert _rules(seq, config=LogicConfig(allow_lamp_on_while_navigating=True)) == []


def test_missing_and_repeated_surfaces_are_each_counted():
    seq = [*GOOD[:3], _d("chair/seat"), *GOOD[4:]]  # seat twice, back never
    rules = _rules(seq)
    assert (Rule.EACH_SURFACE_ONCE.value, 3) in rules
    assert (Rule.EACH_SURFACE_ONCE.value, len(seq)) in rules
    assert count_by_rule(verify(seq, _problem()))[Rule.EACH_SURFACE_ONCE.value] == 2


def test_an_object_outside_the_prior_must_be_perceived_first():
    seq = [*GOOD[:6], *GOOD[7:]]  # no PERCEIVE rack
    assert _rules(seq) == [(Rule.PERCEIVE_BEFORE_DISINFECT_UNKNOWN.value, 7)]


def test_unknown_targets_are_reported_once_and_otherwise_ignored():
    seq = [*GOOD, Subtask(N, target="sofa"), _d("chair/armrest"), Subtask(N, pose=(0.0, 0.0, 0.0))]
    assert _rules(seq) == [
        (Rule.KNOWN_TARGET.value, 10),
        (Rule.KNOWN_TARGET.value, 11),
        (Rule.KNOWN_TARGET.value, 12),
    ]


def test_a_dwell_shorter_than_the_dose_needs_is_a_violation():
    seq = list(GOOD)
    seq[2] = _d("chair/seat", 9.0)
    assert _rules(seq) == [(Rule.DWELL_MEETS_DOSE.value, 2)]
    seq[2] = _d("chair/seat", 10.0)
    assert _rules(seq) == []


def test_a_patrol_must_visit_every_waypoint_exactly_once():
    p = PlanningProblem.patrol([(1, 0), (2, 0), (3, 0)])
    seq = [Subtask(N, target="wp_000"), Subtask(N, target="wp_002"), Subtask(N, target="wp_000")]
    assert _rules(seq, p) == [
        (Rule.VISIT_EACH_TARGET_ONCE.value, 2),
        (Rule.VISIT_EACH_TARGET_ONCE.value, 3),
    ]


def test_repair_keeps_the_object_order_and_inserts_forgotten_targets_where_they_cost_least():
    p = PlanningProblem.patrol([(1, 0), (2, 0), (3, 0), (0, 10)], closed=False)
    seq = [Subtask(N, target="wp_003"), Subtask(N, target="wp_000"), Subtask(N, target="wp_002")]
    fixed = repair(seq, p)
    assert verify(fixed, p) == []
    # wp_001 (x=2) goes between wp_000 (x=1) and wp_002 (x=3); the given order is kept.
    assert object_order(fixed, p) == ["wp_003", "wp_000", "wp_001", "wp_002"]


def test_repair_keeps_the_surface_order_and_raises_short_dwells_to_the_dose():
    seq = [Subtask(N, target="chair"), _d("chair/back", 1.0), _d("chair/seat", 99.0)]
    fixed = repair(seq, _problem())
    assert verify(fixed, _problem()) == []
    dis = [(s.target, s.dwell_s) for s in fixed if s.op is Op.DISINFECT]
    assert dis == [("chair/back", 8.0), ("chair/seat", 99.0), ("rack/shelf_1", 20.0)]


def test_path_length_follows_the_navigations():
    p = _problem()
    assert sequence_path_length_m(GOOD, p) == np.float64(4.0)


_STEP = st.one_of(
    st.sampled_from([Subtask(ON), Subtask(OFF)]),
    st.builds(lambda i: Subtask(N, target=f"obj_{i:02d}"), st.integers(0, 13)),
    st.builds(lambda i: Subtask(P, target=f"obj_{i:02d}"), st.integers(0, 13)),
    st.builds(
        lambda i, part, d: Subtask(Op.DISINFECT, target=f"obj_{i:02d}/{part}", dwell_s=d),
        st.integers(0, 13),
        st.sampled_from(["seat", "back", "top", "handle", "pedal"]),
        st.one_of(st.none(), st.floats(0.5, 80.0)),
    ),
)


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 2**31), seq=st.lists(_STEP, max_size=40), patrol=st.booleans())
def test_repair_of_any_sequence_has_no_violation_and_keeps_every_target(seed, seq, patrol):
    kind = ProblemKind.PATROL if patrol else ProblemKind.DISINFECTION
    p = random_problem(np.random.default_rng(seed), kind, n_targets=int(seed % 12) + 1)
    if patrol:
        seq = [
            Subtask(s.op, target=s.target.replace("obj_", "wp_0")) if s.op is N else s for s in seq
        ]
    fixed = repair(seq, p)
    assert verify(fixed, p) == []
    assert {s.target for s in fixed if s.op is N} == set(p.target_ids)
    requested = {sid for t in p.targets for sid in t.surface_ids}
    assert [s.target for s in fixed if s.op is Op.DISINFECT].__len__() == len(requested)
    assert {s.target for s in fixed if s.op is Op.DISINFECT} == requested
    given_order = object_order(seq, p)
    kept = [o for o in object_order(fixed, p) if o in given_order]
    assert kept == given_order

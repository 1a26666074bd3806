"""Tests of experiments.closed_loop: execute, watch, re-plan the rest."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401  (registers the env)
from envs.options import MOVE_EVENT_SPAN_FRACTION
from experiments import closed_loop
from experiments.agent import cheapest_fitting, plan_episode, top_up_reserve
from experiments.closed_loop import clear_start_s, planned_subtask_times_s, run_closed_loop
from experiments.problems import PAUSE_RESERVE_FRACTION, TOP_UP_MIN_RESERVE_S
from gat_sim.bystanders import Bystander
from gat_sim.execution_config import ExecutorConfig
from gat_sim.footprints import Footprint, FootprintKind
from gat_sim.navigation import OccupancyGrid
from gat_sim.people_tracking import PeopleTracker, Track
from planners.gat import GATConfig
from planners.generators.registry import make_generator
from planners.interaction import TaskSpec
from planners.policies import OpenLoop, ReplanOnEvents, Trigger

CHAIRS = "disinfect all chairs and tables"


def walker_tracker(x0: float, v: float) -> PeopleTracker:
    box = Footprint(
        "box", FootprintKind.RECT, np.array([9.5, 9.5]), np.array([0.1, 0.1]), 0.0, 0.0, 1.0, "b"
    )
    tracker = PeopleTracker(OccupancyGrid.from_footprints([box], (0, 0, 10, 10), 0.3))
    hist = [(t, x0 + v * t, 5.0) for t in np.arange(-10.0, 0.01, 0.5)]
    tracker.tracks = [Track(0, np.array([x0, 5.0]), np.array([v, 0.0]), 0.0, 0.0, hist)]
    return tracker


def test_the_dwell_starts_once_the_predicted_person_has_passed():
    # A person at x = 2 walking +x at 1 m/s past a target at x = 4: within 1 m of it from
    # t = 1 s to t = 3 s (constant velocity over the tracker's 8 s horizon): a 2 s dwell can
    # start at t = 3 s.
    tracker = walker_tracker(2.0, 1.0)
    where = np.array([[4.0, 5.0]])
    assert clear_start_s(tracker, where, 1.0, 0.0, 2.0, 10.0) == pytest.approx(3.0)
    # Waiting would not help a dwell longer than the wait allows: go at once (None).
    assert clear_start_s(tracker, where, 1.0, 0.0, 2.0, 2.0) is None
    # Nobody near: start now.
    assert clear_start_s(tracker, np.array([[4.0, 1.0]]), 1.0, 0.0, 2.0, 10.0) == 0.0


@pytest.mark.slow
def test_planned_times_per_subtask_add_up_to_the_plans_time():
    env = gym.make("gat_sim/Disinfection-v0", lidar=False)
    env.reset(seed=0, options={"scene_seed": 0, "n_objects": 5})
    planned = plan_episode(env.unwrapped, make_generator("nn"), instruction="disinfect all chairs")
    times = planned_subtask_times_s(planned.sequence, planned.problem)
    assert len(times) == len(planned.sequence)
    assert sum(times) == pytest.approx(planned.result.time.total_s, rel=1e-9)
    env.close()


def test_a_sweep_the_time_budget_cuts_short_is_not_reported_completed():
    env = gym.make("gat_sim/Disinfection-v0", lidar=False)
    u = env.unwrapped
    surfaces = ["chair_00/seat", "chair_00/back"]
    env.reset(seed=0, options={"scene_seed": 0, "n_objects": 2, "surfaces": surfaces})
    planned = plan_episode(u, make_generator("nn"), instruction="disinfect the chair")
    assert [s.target for s in planned.sequence][2] == "chair_00/seat"
    # The budget runs out 40 s into the task: during the seat's sweep, after the drive.
    u.episode.ledger.time_budget_s = u.episode.ledger.planning_s + 40.0
    run = run_closed_loop(env, make_generator("nn"), planned, policy=OpenLoop())
    assert run.end_reason.startswith("time budget")
    drive, lamp, seat = run.timings
    assert drive.completed and lamp.completed
    assert seat.subtask["target"] == "chair_00/seat" and not seat.completed
    assert seat.executed_s < seat.planned_s
    env.close()


class _Estimates:
    """A stand-in env whose sweep estimates are given: planned time [s], None for infeasible."""

    def __init__(self, times):
        self.times = times

    def sweep_estimates(self, ids):
        return {
            s: {"reachable": self.times[s] is not None, "planned_time_s": self.times[s] or 0.0}
            for s in ids
        }


def test_the_time_left_is_asked_for_the_cheapest_sweeps_that_fit_together_in_the_given_order():
    env = _Estimates({"cab/side": 170.0, "cab/top": 110.0, "cab/strip": 60.0, "cab/back": None})
    ids = ["cab/side", "cab/top", "cab/strip", "cab/back"]
    assert cheapest_fitting(env, ids, 200.0) == ["cab/top", "cab/strip"]
    assert cheapest_fitting(env, ids, 59.0) == []
    assert cheapest_fitting(env, ids, None) == ["cab/side", "cab/top", "cab/strip"]
    assert cheapest_fitting(env, [], 100.0) == []
    assert cheapest_fitting(env, ids, 200.0, at_most=1) == ["cab/strip"]
    assert cheapest_fitting(env, ids, None, at_most=2) == ["cab/top", "cab/strip"]


def test_a_plan_for_the_time_left_keeps_its_share_free_and_at_least_the_minimum():
    class Episode:
        def __init__(self, t):
            self.t = t

        def task_time_s(self):
            return self.t

    class Env:
        knowledge = None

        def __init__(self, t):
            self.episode = Episode(t)

    spec = TaskSpec("disinfect the chair", ("chair_00/seat",), 600.0)
    assert top_up_reserve(Env(0.0), spec) == PAUSE_RESERVE_FRACTION  # 10 % of 600 s > 20 s
    assert top_up_reserve(Env(500.0), spec) == pytest.approx(TOP_UP_MIN_RESERVE_S / 100.0)
    assert top_up_reserve(Env(600.0 - TOP_UP_MIN_RESERVE_S), spec) is None  # nothing to plan in
    assert top_up_reserve(Env(1e6), TaskSpec("x", ("a/b",))) == PAUSE_RESERVE_FRACTION  # no budget


#: The surfaces the temporal level drops in :func:`_run_with_time_left`'s plan.
DROPPED = {"chair_01/seat", "chair_01/back"}
TIME_LEFT = ReplanOnEvents(
    triggers=frozenset({Trigger.TIME_LEFT}), verify_before_approach=False, people_wait_s=0.0
)


def _run_with_time_left(env, policy):
    """Seed 0's three objects planned in 3 min (the temporal level drops ``chair_01``), run
    with the budget grown to 10 min after planning (as when execution runs ahead of the
    estimates): the loop and the surfaces it swept."""
    u = env.unwrapped
    env.reset(seed=0, options={"scene_seed": 0, "n_objects": 3, "time_budget_min": 3.0})
    planned = plan_episode(u, make_generator("nn"), instruction=CHAIRS)
    assert [d.object_id for d in planned.result.dropped] == ["chair_01"]
    u.episode.ledger.time_budget_s = 600.0
    u.episode.knowledge = dataclasses.replace(u.knowledge, time_budget_s=600.0)
    loop = run_closed_loop(env, make_generator("nn"), planned, policy=policy)
    return loop, {str(s.target) for s in loop.executed if s.op.value == "DISINFECT"}


def test_a_plan_done_with_time_left_plans_again_what_the_temporal_level_dropped():
    env = gym.make("gat_sim/Disinfection-v0", lidar=False)
    loop, swept = _run_with_time_left(env, TIME_LEFT)
    assert [e["kind"] for e in loop.events].count("time_left") == 1
    assert len(loop.replans) == 1
    done = {s["id"] for s in loop.info["metrics"]["surfaces"] if s["disinfected"]}
    assert DROPPED <= swept & done
    _, swept = _run_with_time_left(env, OpenLoop())
    assert not DROPPED & swept
    env.close()


def test_a_time_left_request_dropped_whole_is_asked_again_with_one_surface_fewer(monkeypatch):
    """The temporal level drops whole objects: a request whose estimates fit the time left but
    whose plan with the drives does not comes back empty. The loop asks again without the
    costliest surface of the request (here: any request of more than one surface is dropped)."""
    env = gym.make("gat_sim/Disinfection-v0", lidar=False)
    real = closed_loop.plan_surfaces
    asked = []

    def plan_surfaces(u, generator, spec, surface_ids, **kwargs):
        out = real(u, generator, spec, surface_ids, **kwargs)
        asked.append(sorted(surface_ids))
        if len(surface_ids) > 1:
            out = dataclasses.replace(out, result=dataclasses.replace(out.result, sequence=()))
        return out

    monkeypatch.setattr(closed_loop, "plan_surfaces", plan_surfaces)
    loop, swept = _run_with_time_left(env, TIME_LEFT)
    first = asked[0]  # all of chair_01's surfaces fit the time left by their estimates
    assert DROPPED <= set(first)
    estimates = env.unwrapped.sweep_estimates(first)
    by_cost = sorted(first, key=lambda s: (estimates[s]["planned_time_s"], s))
    n = len(first)
    assert asked[:n] == [sorted(by_cost[:k]) for k in range(n, 0, -1)]
    # The cheapest is swept alone; what is left then is a new request, asked for the same way.
    assert loop.executed and set(first) <= swept
    assert asked[n] == sorted(by_cost[1:])
    env.close()


@pytest.mark.slow
def test_a_target_removed_since_the_map_is_found_gone_and_replanned_without_a_violation():
    env = gym.make("gat_sim/Disinfection-v0", lidar=False)
    u = env.unwrapped
    options = {"scene_seed": 7, "n_objects": 4, "prior_removed": 1}
    env.reset(seed=7, options=options)
    gone = sorted(set(u.knowledge.object_ids) - set(u.scene.object_ids))
    assert gone == ["chair_01"]
    planned = plan_episode(u, make_generator("nn"), instruction=CHAIRS, config=GATConfig(seed=7))
    assert "chair_01" in {s.object_id for s in planned.sequence}
    run = run_closed_loop(env, make_generator("nn"), planned, policy=ReplanOnEvents())
    metrics = run.info["metrics"]
    assert any(e["kind"] == "object_missing" and e["object"] == gone[0] for e in run.events)
    assert len(run.replans) >= 1
    assert metrics["rule_violation_count"] == 0
    existing = [s for s in metrics["surfaces"] if s["requested"] and s["exists"]]
    assert existing and all(s["disinfected"] for s in existing)
    # The open loop drives into the empty spot: refused as known_target.
    env.reset(seed=7, options=options)
    planned = plan_episode(u, make_generator("nn"), instruction=CHAIRS, config=GATConfig(seed=7))
    blind = run_closed_loop(env, make_generator("nn"), planned, policy=OpenLoop())
    assert blind.info["metrics"]["violations_by_rule"]["known_target"] >= 1
    assert not blind.replans
    env.close()


@pytest.mark.slow
def test_a_person_standing_at_the_target_ends_the_episode_unsuccessful_and_never_in_the_light(
    monkeypatch,
):
    import envs.disinfection as env_module

    sample = env_module.sample_scene

    def person_at_the_chair(seed, **kwargs):
        scene = sample(seed, **kwargs)
        c = scene.object("chair_00").pose
        x, y = c.x + 0.9, c.y  # beside the chair, within the radius of wherever the lamp works
        still = Bystander("person_0", ((x, y), (x + 1e-3, y)), 0.0)
        return dataclasses.replace(scene, bystanders=(still,))

    monkeypatch.setattr(env_module, "sample_scene", person_at_the_chair)
    env = gym.make("gat_sim/Disinfection-v0", executor=ExecutorConfig(record_trace=True))
    u = env.unwrapped
    options = {"scene_seed": 0, "n_objects": 3, "n_bystanders": 1, "time_budget_min": 15.0}
    env.reset(seed=0, options={**options, "surfaces": ["chair_00/seat", "chair_00/back"]})
    planned = plan_episode(u, make_generator("nn"), instruction="disinfect the chair")
    run = run_closed_loop(env, make_generator("nn"), planned, policy=ReplanOnEvents())
    metrics = run.info["metrics"]
    assert metrics["success"] is False
    assert run.end_reason.startswith("a person stayed within the safety radius at chair_00/")
    assert "paused for safety over 600.0 s" in run.end_reason
    # The lamp was never on with the person inside the radius, not even for a control step.
    radius = u.executor.config.safety.radius_m
    trace = u.executor.trace
    assert trace and not any(lamp and near < radius for _, lamp, near, _ in trace)
    assert min(near for _, _, near, _ in trace) < radius  # the person was there
    assert metrics["lamp_exposure_s"] == 0.0
    assert not any(s["disinfected"] for s in metrics["surfaces"] if s["requested"])
    env.close()


@pytest.mark.slow
def test_an_object_moving_during_the_task_is_looked_at_again_and_the_rest_re_planned():
    env = gym.make("gat_sim/Disinfection-v0", lidar=False)
    u = env.unwrapped
    env.reset(
        seed=17,
        options={"scene_seed": 17, "n_objects": 4, "n_events": 1, "time_budget_min": 20.0},
    )
    (move,) = u.scene.events
    # Drawn over the expected task span (40 % of the 20 min budget), not the whole budget.
    assert move.object_id == "chair_00" and move.time_s <= MOVE_EVENT_SPAN_FRACTION * 1200.0
    generator = make_generator("nn")
    planned = plan_episode(
        u, generator, instruction="disinfect all chairs", config=GATConfig(seed=17)
    )
    assert planned.sequence[0].target == "chair_00"  # the robot is at it when it moves
    run = run_closed_loop(env, generator, planned, policy=ReplanOnEvents())
    moved = [e for e in run.events if e["kind"] == "object_moved" and e["object"] == "chair_00"]
    assert moved and min(e["t_s"] for e in moved) == pytest.approx(move.time_s, abs=1e-3)
    assert len(run.replans) >= 1
    assert not run.timings[2].completed  # the seat's sweep was cut short by the move
    metrics = run.info["metrics"]
    assert metrics["success"] and metrics["rule_violation_count"] == 0
    assert u.knowledge.object("chair_00").instance.pose == move.after
    env.close()


def _seed_2_chair_beside_a_removed_table(max_replans: int):
    """Scene seed 2 with E2's changed room (no people): ``chair_03`` moved next to where the
    removed ``table_01`` still stands on the map, so on the believed map its seat and left
    armrest have no lamp pose."""
    from experiments.rollout import DEMO_DYNAMICS
    from planners.methods import method_policy

    env = gym.make("gat_sim/Disinfection-v0", lidar=False)
    options = {"scene_seed": 2, "n_bystanders": 0}
    options |= {k if k != "move_events" else "n_events": v for k, v in DEMO_DYNAMICS.items()}
    env.reset(seed=2, options=options)
    text = "Disinfect the chair closest to the rack."
    planned = plan_episode(env.unwrapped, make_generator("nn"), instruction=text)
    policy = dataclasses.replace(method_policy("gat"), people_wait_s=0.0, max_replans=max_replans)
    run = run_closed_loop(env, make_generator("nn"), planned, policy=policy, progress=False)
    env.close()
    return run


@pytest.mark.slow
def test_a_removed_neighbour_blocking_a_moved_target_is_looked_at_and_the_target_finished():
    run = _seed_2_chair_beside_a_removed_table(max_replans=20)
    looked = [s.target for s in run.executed if s.op.value == "PERCEIVE"]
    assert looked[:2] == ["chair_03", "table_01"]
    assert any(e["kind"] == "object_missing" and e["object"] == "table_01" for e in run.events)
    metrics = run.info["metrics"]
    requested = [s for s in metrics["surfaces"] if s["requested"]]
    assert len(requested) == 4 and all(s["disinfected"] for s in requested)
    assert metrics["success"] and run.end_reason is None


@pytest.mark.slow
def test_surfaces_the_loop_cannot_replan_are_reported_given_up_never_dropped_silently():
    # One re-plan allowed: the look at table_01 cannot make a second, so two surfaces stay out.
    run = _seed_2_chair_beside_a_removed_table(max_replans=1)
    gave_up = [e for e in run.events if e["kind"] == "surface_given_up"]
    assert [e["surface"] for e in gave_up] == ["chair_03/seat", "chair_03/armrest_left"]
    assert all("no sweep of" in e["reason"] for e in gave_up)
    assert not run.info["metrics"]["success"]
    assert "given up, never swept: chair_03/seat, chair_03/armrest_left" in run.end_reason


def test_a_plan_naming_a_target_the_env_does_not_know_is_a_violation_not_a_crash():
    # A generator's plan executed as written (an LLM's reply "chair_00/seat 48.1").
    from gat_sim.tasks import Op

    env = gym.make("gat_sim/Disinfection-v0", lidar=False)
    env.reset(seed=0, options={"scene_seed": 0, "n_objects": 5})
    generator = make_generator("nn")
    planned = plan_episode(env.unwrapped, generator, instruction="disinfect all chairs")
    sequence = list(planned.result.sequence)
    k = next(i for i, s in enumerate(sequence) if s.op is Op.DISINFECT)
    sequence[k] = dataclasses.replace(sequence[k], target=f"{sequence[k].target} 48.1")
    result = dataclasses.replace(planned.result, sequence=tuple(sequence))
    run = run_closed_loop(
        env,
        generator,
        dataclasses.replace(planned, result=result),
        policy=OpenLoop(),
        progress=False,
    )
    violations = run.info["metrics"]["violations"]
    assert [(v["rule"], v["step"]) for v in violations] == [("known_target", k)]
    assert not run.info["metrics"]["success"]  # that surface was never swept
    env.close()

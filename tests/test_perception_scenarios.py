"""Tests of the no-prior and zero-shot scenarios: perception through the executor's PERCEIVE,
planning on measured surfaces with the dose on the true ones, and the CLI's --scenario."""

import dataclasses

import gymnasium as gym
import numpy as np
import pytest

import envs  # noqa: F401  (registers the ids)
from envs.perceived import perception_report
from experiments.cli import main
from experiments.perception_stage import ground_open_vocabulary, perception_interest
from gat_sim.catalog_zero_shot import with_zero_shot_objects
from gat_sim.errors import InvalidArgumentError
from gat_sim.executor import Executor
from gat_sim.perception import PerceiverConfig
from gat_sim.perception.detection import SIMILAR, DetectorConfig
from gat_sim.perception.instances import perceived_instance
from gat_sim.perception.perceiver import PerceivedObject
from gat_sim.perception.planes import MeasuredPlane
from gat_sim.scene import sample_scene
from gat_sim.surfaces import SemanticSurface
from gat_sim.tasks import Op, Subtask

# Scene seed 0 with 2 objects; small images keep it fast.
TWO = {"scene_seed": 0, "n_objects": 2}
SMALL_IMAGES = PerceiverConfig(width=112, height=86)


def make(perceiver=SMALL_IMAGES):
    return gym.make("gat_sim/Disinfection-v0", lidar=False, perceiver=perceiver)


def _perceive_all(env):
    """PERCEIVE room, then every region; the PERCEIVE steps' durations [s]."""
    u = env.unwrapped
    durations = []
    for target in ["room"]:
        _, _, _, _, info = env.step(Subtask(Op.PERCEIVE, target=target))
        durations.append(
            info["subtask_result"]["end_time_s"] - info["subtask_result"]["start_time_s"]
        )
    for rid in u.knowledge.region_ids:
        _, _, _, _, info = env.step(Subtask(Op.PERCEIVE, target=rid))
        durations.append(
            info["subtask_result"]["end_time_s"] - info["subtask_result"]["start_time_s"]
        )
    return durations, info


@pytest.mark.slow
def test_no_prior_fills_the_knowledge_from_perception_at_a_real_time_cost():
    env = make()
    u = env.unwrapped
    _, info = env.reset(seed=0, options={**TWO, "scenario": "no_prior"})
    assert u.knowledge.objects == ()
    start = u.executor.robot_q()
    durations, info = _perceive_all(env)
    p = u.episode.perception
    # Each scan and capture holds for perceive_s, and the robot drove between them.
    hold_s = u.executor.config.perceive_s
    assert durations[0] > p.scans * hold_s and p.scans >= 1
    assert sum(durations[1:]) > p.views * hold_s and p.views >= 2
    assert not np.allclose(u.executor.robot_q()[:2], start[:2])
    # The knowledge holds what was perceived, under perceived ids, with measured surfaces.
    ids = u.knowledge.object_ids
    assert ids and all("_p" in i for i in ids)
    true = {o.category.value for o in u.scene.objects}
    vocabulary = true | {c for t in true for c in SIMILAR.get(t, ())}  # the detector may confuse
    assert {o.category.value for o in u.knowledge.present_objects()} <= vocabulary
    for s in u.knowledge.surfaces():
        assert s.id in u.executor.measured_surfaces
        assert s.id in info["target_table"]
    # The summary block: values by the evaluation's association.
    report = perception_report(u.episode)
    assert report["true_objects"] == 2 and report["views"] == p.views
    assert 0 < report["views_arm_on_the_way"] == p.arm_on_the_way <= p.views
    assert report["perception_time_s"] == pytest.approx(sum(durations), abs=1e-9)
    tp = round(report["recall"] * 2)
    assert report["precision"] == pytest.approx(tp / report["detected"])
    assert len(report["not_found"]) == 2 - tp
    env.close()


@pytest.mark.slow
def test_an_object_never_detected_is_reported_not_found():
    blind = dataclasses.replace(
        SMALL_IMAGES, detector=DetectorConfig(p_max=0.0, fp_rate_per_frame=0.0)
    )
    env = make(blind)
    u = env.unwrapped
    env.reset(seed=0, options={"scene_seed": 0, "n_objects": 1, "scenario": "no_prior"})
    _perceive_all(env)
    report = perception_report(u.episode)
    assert u.knowledge.objects == ()
    assert report["detected"] == 0 and report["recall"] == 0.0
    assert report["not_found"] == [o.id for o in u.scene.objects]
    # Every requested surface stays requested and is reported with the reason.
    assert [x["id"] for x in report["unmeasured"]] == list(u.requested)
    assert {x["reason"] for x in report["unmeasured"]} == {"its object was never detected"}
    env.close()


def _offset_seat(scene, offset_m):
    true = scene.surface("chair_00/seat")
    plane = MeasuredPlane(
        true.center + offset_m * true.u_axis,
        true.normal,
        true.u_axis,
        true.half_u,
        true.half_v,
        "rect",
        100,
        0.001,
    )
    return perceived_instance(PerceivedObject(0, "chair", (plane,), ("seat",), (), 3, 100), 0.0)


@pytest.mark.slow
def test_plan_on_the_measured_plane_dose_on_the_true_one():
    """A measured seat 4 cm off leaves part of the true seat under-dosed; the exact one does not."""
    scene = sample_scene(0, n_objects=2, n_bystanders=0)
    fractions = {}
    for offset in (0.0, 0.04):
        ex = Executor(scene, surfaces_tracked=["chair_00/seat"])
        obj = _offset_seat(scene, offset)
        ex.measured_surfaces = {s.id: s for s in obj.surfaces()}
        for sub in (
            Subtask(Op.NAVIGATE, target=obj.id),
            Subtask(Op.UVC_ON),
            Subtask(Op.DISINFECT, target=f"{obj.id}/seat"),
            Subtask(Op.UVC_OFF),
        ):
            assert ex.execute(sub, 0).accepted
        ex.finish()
        ex.dose.flush(ex.data)
        assert "chair_p00/seat" not in ex.dose.surface_dose_fraction()  # never dosed itself
        fractions[offset] = ex.dose.surface_dose_fraction()["chair_00/seat"]
    assert fractions[0.0] == 1.0
    assert fractions[0.04] < 0.99


def test_a_perceived_instance_gives_back_the_measured_planes():
    scene = sample_scene(0, n_objects=2, n_bystanders=0)
    obj = _offset_seat(scene, 0.0)
    (s,) = obj.surfaces()
    true = scene.surface("chair_00/seat")
    assert isinstance(s, SemanticSurface) and s.id == "chair_p00/seat"
    np.testing.assert_allclose(s.center, true.center, atol=1e-9)
    np.testing.assert_allclose(s.normal, true.normal, atol=1e-9)
    assert (s.half_u, s.half_v) == pytest.approx((true.half_u, true.half_v))
    assert obj.category.value == "chair" and obj.usage.counts == ()


def test_open_vocabulary_grounding_selects_a_zero_shot_object_by_its_label():
    scene = with_zero_shot_objects(sample_scene(0, n_bystanders=0))
    spec = ground_open_vocabulary(
        "disinfect the walker and the chair seats", scene.objects, scene.room
    )
    walker = {s.id for s in scene.object("walker_00").surfaces()}
    assert walker <= set(spec.surface_ids)
    assert all(s.endswith("/seat") for s in set(spec.surface_ids) - walker)
    assert not any(s.startswith("bedside_cabinet") for s in spec.surface_ids)


@pytest.mark.parametrize("command", ["demo", "rollout", "plan", "scene"])
def test_an_unknown_scenario_is_refused_naming_the_three(command, capsys):
    extra = {"rollout": ["--plan", "x.json"], "scene": ["--seed", "0"]}.get(command, [])
    with pytest.raises(SystemExit) as exit_info:
        main([command, *extra, "--scenario", "oracle"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "'oracle'" in err
    assert "with_prior, no_prior, zero_shot" in err


def test_scene_places_the_zero_shot_categories(capsys):
    assert main(["scene", "--seed", "0", "--scenario", "zero_shot", "--json", "-"]) == 0
    out = capsys.readouterr().out
    assert '"walker_00"' in out and '"bedside_cabinet_00"' in out


def test_a_view_from_where_the_base_stands_moves_the_arm_without_driving(monkeypatch):
    from gat_sim.perception.driven import DrivenPerception
    from gat_sim.perception.viewpoints import Region
    from gat_sim.robot import ARM, BASE

    scene = sample_scene(0, n_objects=1, n_bystanders=0)
    ex = Executor(scene)
    labels = {o.id: o.category.value for o in scene.objects}
    perception = DrivenPerception(ex, labels, SMALL_IMAGES)
    here = ex.robot_q()
    raised = here.copy()
    raised[ARM] = (0.8, 0.0, -0.3)
    away = raised.copy()
    away[BASE] = here[BASE] + np.array([0.5, 0.0, 0.0])
    drives = []
    monkeypatch.setattr(
        DrivenPerception,
        "_drive",
        lambda self, ex, pose, result, keep_lift=False: drives.append(pose) or True,
    )
    # No arm moving on the way (as near people): the drive, then the arm.
    monkeypatch.setattr(DrivenPerception, "_drive_moving_arm", lambda self, ex, target: None)
    moved = []

    def views(data, region, move, wanted):
        moved.append(move(tuple(raised)))  # from here: the arm only
        moved.append(move(tuple(away)))  # elsewhere: a drive first (stubbed: it stays)

    monkeypatch.setattr(perception.perceiver, "perceive_region", views)
    from gat_sim.execution_config import SubtaskResult
    from gat_sim.fsm import ExecState

    sub = Subtask(Op.PERCEIVE, target="region_00")
    result = SubtaskResult(0, sub, True, ExecState.PERCEIVING, ex.time_s, ex.time_s)
    perception._perceive(ex, Region((0.0, 0.0), (0.1, 0.1), 0.0, 1.0), result)
    assert moved == [True, True]
    assert len(drives) == 1 and np.allclose(drives[0], away[BASE])
    np.testing.assert_allclose(ex.robot_q()[ARM], raised[ARM], atol=1e-6)
    assert perception.views == 2
    perception.close()


@pytest.mark.slow
def test_the_arm_moves_on_a_drive_between_views_unless_people_are_near(monkeypatch):
    from gat_sim.perception.driven import DrivenPerception
    from gat_sim.robot import ARM, BASE, STOWED_ARM, TRAVEL_LIFT_MAX_M
    from gat_sim.sweep import safe_move
    from gat_sim.trajectory import base_trajectory

    scene = sample_scene(0, n_objects=1, n_bystanders=0)
    ex = Executor(scene)
    perception = DrivenPerception(ex, {o.id: o.category.value for o in scene.objects}, SMALL_IMAGES)
    here = ex.robot_q()
    here[ARM] = (1.0, 0.0, -0.3)  # raised at a view
    ex.data.qpos[ex.index.qpos_adr] = here
    target = here.copy()
    target[BASE] = here[BASE] + np.array([0.0, -1.2, 0.4])
    target[ARM] = (1.1, 0.2, -0.4)
    motion = perception._drive_moving_arm(ex, target)
    assert motion is not None
    np.testing.assert_allclose(motion.final, target, atol=1e-6)
    # Against folding with the base standing, driving, and raising with the base standing.
    travel = np.array([TRAVEL_LIFT_MAX_M, *STOWED_ARM[1:]])
    limits = (ex.base_limits, ex.arm_limits, ex.config.sweep.collision_check_dt_s)
    fold = safe_move(ex.ik, ex.data.qpos.copy(), here, np.r_[here[BASE], travel], *limits)
    drive = base_trajectory(np.array([here[:2], target[:2]]), here[2], target[2], ex.base_limits)
    raise_ = safe_move(ex.ik, ex.data.qpos.copy(), np.r_[target[BASE], travel], target, *limits)
    assert fold is not None and raise_ is not None
    standing_s = fold.duration_s + drive.duration_s + raise_.duration_s
    assert motion.duration_s < 0.7 * standing_s
    # Someone within the interlock's radius of the way: no arm moving on it.
    near = here[:2] + np.array([0.5, -0.6])
    monkeypatch.setattr(type(ex.control), "bystanders_xy", lambda self, t: near[None, :])
    assert perception._drive_moving_arm(ex, target) is None
    perception.close()


@pytest.mark.slow
def test_a_drive_between_views_keeps_the_lift_up_to_the_travel_cap_and_a_navigate_folds_it():
    from gat_sim.execution_config import SubtaskResult
    from gat_sim.fsm import ExecState
    from gat_sim.robot import ARM, BASE, STOWED_ARM, TRAVEL_LIFT_MAX_M

    ex = Executor(sample_scene(0, n_objects=1, n_bystanders=0))
    sub = Subtask(Op.PERCEIVE, target="region_00")
    start = ex.robot_q()

    def drive_from(arm, goal, **kw):
        q = ex.robot_q()
        q[ARM] = arm
        ex.data.qpos[ex.index.qpos_adr] = q
        result = SubtaskResult(0, sub, True, ExecState.PERCEIVING, ex.time_s, ex.time_s)
        t0 = ex.time_s
        ex._drive(tuple(goal), "test", result, **kw)
        np.testing.assert_allclose(ex.robot_q()[BASE], goal, atol=0.02)
        return ex.robot_q()[ARM], ex.time_s - t0

    away = start[BASE] + np.array([0.0, -0.5, 0.0])
    arm, kept_s = drive_from((1.1, 0.0, -0.3), away, keep_lift=True)
    np.testing.assert_allclose(arm, (TRAVEL_LIFT_MAX_M, *STOWED_ARM[1:]), atol=1e-6)
    arm, _ = drive_from((0.5, 0.0, -0.3), start[BASE], keep_lift=True)  # below the cap: kept
    np.testing.assert_allclose(arm, (0.5, *STOWED_ARM[1:]), atol=1e-6)
    arm, folded_s = drive_from((1.1, 0.0, -0.3), away)  # a NAVIGATE's drive: all folded
    np.testing.assert_allclose(arm, STOWED_ARM, atol=1e-6)
    # The lift's 0.5 m less of travel at 0.15 m/s: over 3 s shorter.
    assert folded_s - kept_s > 3.0


@pytest.mark.slow
def test_a_region_of_an_unwanted_object_is_left_after_a_glance():
    env = make()
    u = env.unwrapped
    seen = []
    for wanted in (None, lambda label: seen.append(label) or label == "no such category"):
        env.reset(seed=0, options={**TWO, "scenario": "no_prior"})
        u.set_perception_interest(wanted)
        _perceive_all(env)
        report = perception_report(u.episode)
        if wanted is None:
            full = report
            continue
        # Every region stopped once its object was confirmed: two frames each, not the full
        # next-best views; the objects are still detected and their glance's planes fitted.
        min_views = u.episode.perception.perceiver.config.fusion.min_views
        assert report["glanced_regions"] == report["regions"] == full["regions"]
        assert report["views"] == min_views * report["regions"] < full["views"]
        assert report["perception_time_s"] < full["perception_time_s"]
        assert report["detected"] == full["detected"] == 2
        assert set(seen) <= {o.category.value for o in u.scene.objects} | {
            c for o in u.scene.objects for c in SIMILAR.get(o.category.value, ())
        }
    assert full["glanced_regions"] == 0
    env.close()


def test_perception_interest_is_refused_before_a_reset():
    env = make()
    with pytest.raises(InvalidArgumentError, match="reset"):
        env.unwrapped.set_perception_interest(None)
    env.close()


@pytest.mark.parametrize(
    ("instruction", "wanted", "unwanted"),
    [
        (
            "disinfect the seats of the chairs and the walker",
            ["chair", "walker"],
            ["table", "rack", "bedside_cabinet", "leg_trainer"],
        ),
        (
            "the table tops and the training devices",
            ["table", "hand_trainer", "leg_trainer"],
            ["chair"],
        ),
        ("the round tables near the door", ["table"], ["chair", "walker"]),
        ("the pedals of the recumbent bikes", ["leg_trainer"], ["chair", "hand_trainer"]),
    ],
)
def test_perception_interest_wants_the_categories_the_instruction_names(
    instruction, wanted, unwanted
):
    interest = perception_interest(instruction)
    assert interest is not None
    assert all(interest(label) for label in wanted)
    assert not any(interest(label) for label in unwanted)


@pytest.mark.parametrize(
    "instruction",
    [
        None,
        "disinfect everything",
        "the seats",
        "the 2 most used objects",
        "all chairs except chair_02",
        "everything but not the racks",
        "disinfect the walker",
    ],
)
def test_perception_interest_wants_everything_when_the_words_may_select_any(instruction):
    assert perception_interest(instruction) is None

"""Tests of gat_sim/Disinfection-v0."""

import dataclasses
import re
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence

import envs  # noqa: F401  (registers the ids)
from envs.disinfection import DisinfectionEnv
from gat_sim.errors import InvalidArgumentError, UnknownNameError
from gat_sim.tasks import Op, Subtask

# Scene seed 0 with 3 objects: chair_00 (2 surfaces), chair_01 (4), rack_00 (3).
SMALL = {"scene_seed": 0, "n_objects": 3}
CHAIR_ID = "chair_00"
CHAIR = ["chair_00/seat", "chair_00/back"]


def make(**kwargs):
    kwargs.setdefault("lidar", False)
    return gym.make("gat_sim/Disinfection-v0", **kwargs)


def chair_sequence(surfaces=CHAIR):
    return [
        Subtask(Op.NAVIGATE, target=CHAIR_ID),
        Subtask(Op.UVC_ON),
        *(Subtask(Op.DISINFECT, target=s) for s in surfaces),
        Subtask(Op.UVC_OFF),
    ]


def run(env, sequence, *, end=True):
    """Step a sequence (then END); returns the list of (reward, terminated, truncated, info)."""
    out = []
    for sub in [*sequence, *([None] if end else [])]:
        action = env.unwrapped.encode(sub)
        _, reward, terminated, truncated, info = env.step(action)
        assert reward == sum(info["reward_terms"].values())
        out.append((reward, terminated, truncated, info))
        if terminated or truncated:
            break
    return out


def rules(info):
    return [(v["rule"], v["level"], v["step"]) for v in info["metrics"]["violations"]]


@pytest.mark.slow
def test_check_env_passes_without_any_warning_with_default_arguments():
    env = gym.make("gat_sim/Disinfection-v0", render_mode="rgb_array")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    env.close()
    assert [str(w.message) for w in caught] == []


def test_make_with_default_arguments_works_headless_and_observes_the_lidar():
    env = gym.make("gat_sim/Disinfection-v0")
    obs, info = env.reset(seed=0, options=SMALL)
    assert obs in env.observation_space
    scan = obs["lidar_m"]
    assert scan.shape == (16, 180)
    # Indoors every horizontal beam hits a wall or an object well within 100 m.
    assert np.all(scan[8] < 20.0) and np.all(scan > 0.0)
    assert info["scenario"] == "with_prior" and info["target_table"][0] == "chair_00"
    env.close()


def test_a_correct_sequence_disinfects_every_requested_surface_with_zero_violations():
    env = make()
    _, info = env.reset(seed=0, options={**SMALL, "surfaces": CHAIR})
    assert info["requested"] == CHAIR
    steps = run(env, chair_sequence(), end=False)
    _, terminated, truncated, info = steps[-1]
    assert terminated and not truncated  # all requested done and the lamp off
    m = info["metrics"]
    assert m["success"] and m["rule_violation_count"] == 0
    assert all(s["disinfected"] and s["dose_min_mj_per_cm2"] >= 25.0 for s in m["surfaces"])
    assert sum(r for r, *_ in steps) == pytest.approx(
        len(CHAIR) * 1.0 + len(CHAIR) * 1.0 + 10.0 - 0.05 * m["task_time_min"], abs=1e-9
    )
    assert m["task_time_min"] == pytest.approx(m["execution_time_min"])
    assert 1.0 < m["task_time_min"] < 10.0
    env.close()


def test_lamp_left_on_is_a_lamp_off_at_end_violation_and_not_a_success():
    env = make()
    env.reset(seed=0, options={**SMALL, "surfaces": CHAIR[:1]})
    steps = run(env, chair_sequence(CHAIR[:1])[:-1])  # no UVC_OFF, then END
    info = steps[-1][3]
    assert rules(info) == [("lamp_off_at_end", "logic", 3)]
    assert info["violations_by_rule"]["lamp_off_at_end"] == 1
    assert info["violations_by_level"]["logic"] == 1
    assert not info["metrics"]["success"]
    assert steps[-1][3]["reward_terms"]["violations"] == -1.0
    env.close()


def test_disinfect_before_navigate_is_rejected_and_counted():
    env = make()
    env.reset(seed=0, options={**SMALL, "surfaces": CHAIR[:1]})
    steps = run(
        env,
        [Subtask(Op.UVC_ON), Subtask(Op.DISINFECT, target=CHAIR[0]), Subtask(Op.UVC_OFF)],
    )
    second = steps[1][3]
    assert not second["accepted"]
    assert [(v["rule"], v["level"], v["step"]) for v in second["violations"]] == [
        ("navigate_before_disinfect", "logic", 1)
    ]
    assert second["dose_map"][CHAIR[0]]["fraction"] == 0.0
    assert rules(steps[-1][3]) == [("navigate_before_disinfect", "logic", 1)]
    env.close()


def test_disinfect_with_the_lamp_off_is_a_lamp_on_before_disinfect_violation():
    env = make()
    env.reset(seed=0, options={**SMALL, "surfaces": CHAIR[:1]})
    steps = run(
        env, [Subtask(Op.NAVIGATE, target=CHAIR_ID), Subtask(Op.DISINFECT, target=CHAIR[0])]
    )
    assert rules(steps[-1][3]) == [("lamp_on_before_disinfect", "logic", 1)]
    env.close()


def test_unknown_targets_and_malformed_actions_are_counted_not_executed():
    env = make()
    env.reset(seed=0, options={**SMALL, "surfaces": CHAIR[:1]})
    u = env.unwrapped
    empty_slot = {"op": 0, "target": 250, "dwell": np.zeros(1), "pose": np.zeros(3)}
    _, reward, _, _, info = env.step(empty_slot)
    assert [v["rule"] for v in info["violations"]] == ["known_target"]
    assert reward == pytest.approx(-1.0) and info["execution_time_s"] == 0.0
    object_slot = u.table.slot_of("chair_00")
    _, _, _, _, info = env.step(
        {"op": 3, "target": object_slot, "dwell": np.zeros(1), "pose": np.zeros(3)}
    )
    assert [(v["rule"], v["level"]) for v in info["violations"]] == [
        ("subtask_form", "interaction")
    ]
    assert info["violations_by_level"]["interaction"] == 1
    env.close()


def test_a_disinfection_repeated_and_one_too_short_are_counted():
    env = make()
    env.reset(seed=0, options={**SMALL, "surfaces": CHAIR[:2]})
    steps = run(
        env,
        [
            Subtask(Op.NAVIGATE, target=CHAIR_ID),
            Subtask(Op.UVC_ON),
            Subtask(Op.DISINFECT, target=CHAIR[1], dwell_s=1.0),  # far below the dose's dwell
            Subtask(Op.DISINFECT, target=CHAIR[0]),
            Subtask(Op.DISINFECT, target=CHAIR[0]),
            Subtask(Op.UVC_OFF),
        ],
    )
    assert rules(steps[-1][3]) == [
        ("dwell_meets_dose", "temporal", 2),
        ("each_surface_once", "logic", 4),
    ]
    assert steps[-1][3]["violations_by_level"]["temporal"] == 1
    env.close()


def test_a_surface_a_neighbours_sweep_dosed_fully_is_not_a_repeat_when_its_own_runs():
    # Scene 8's hand trainer: a 300 s sweep of its top brings the grip bar to Φ_target too.
    top, grip = "hand_trainer_00/top", "hand_trainer_00/grip_bar"
    env = make()
    env.reset(seed=0, options={"scene_seed": 8, "n_objects": 4, "surfaces": [top, grip]})
    steps = run(
        env,
        [
            Subtask(Op.NAVIGATE, target="hand_trainer_00"),
            Subtask(Op.UVC_ON),
            Subtask(Op.DISINFECT, target=top, dwell_s=300.0),
            Subtask(Op.DISINFECT, target=grip),  # already at Φ_target, but its first sweep
            Subtask(Op.DISINFECT, target=grip),  # a repeat
            Subtask(Op.UVC_OFF),
        ],
    )
    assert steps[2][3]["dose_map"][grip]["disinfected"]
    assert rules(steps[-1][3]) == [("each_surface_once", "logic", 4)]
    env.close()


def test_a_removed_object_is_a_known_target_violation_and_its_surfaces_are_missing():
    env = make()
    _, info = env.reset(seed=4, options={"scene_seed": 4, "n_objects": 4, "prior_removed": 1})
    u = env.unwrapped
    gone = u.scene.prior.removed[0]
    assert gone in info["target_table"]
    assert "requested_missing" not in info  # hidden truth: only in the final metrics
    _, _, _, _, info = env.step(u.encode(Subtask(Op.NAVIGATE, target=gone)))
    assert [v["rule"] for v in info["violations"]] == ["known_target"]
    assert info["events"][0]["kind"] == "object_missing"
    assert u.knowledge.object(gone).absent
    _, _, terminated, _, info = env.step(u.encode(None))
    assert terminated
    missing = info["metrics"]["requested_missing"]
    assert missing and all(s.startswith(gone + "/") for s in missing)
    assert all(not s["exists"] for s in info["metrics"]["surfaces"] if s["id"] in missing)
    env.close()


def test_perceiving_a_removed_object_finds_it_gone_without_a_violation():
    env = make()
    env.reset(seed=4, options={"scene_seed": 4, "n_objects": 4, "prior_removed": 1})
    u = env.unwrapped
    gone = u.scene.prior.removed[0]
    _, _, _, _, info = env.step(u.encode(Subtask(Op.PERCEIVE, target=gone)))
    assert info["violations"] == [] and info["accepted"]
    assert [e["kind"] for e in info["events"]] == ["object_missing"]
    assert info["events"][0]["object_id"] == gone
    assert u.knowledge.object(gone).absent
    # It took the PERCEIVE's time (the robot looked).
    assert info["execution_time_s"] == pytest.approx(u.executor.config.perceive_s)
    env.close()


def test_perceive_reveals_the_true_pose_of_a_moved_object():
    env = make()
    env.reset(seed=0, options={"scene_seed": 3, "n_objects": 3, "prior_moved": 1})
    u = env.unwrapped
    moved = u.scene.prior.moved[0]
    assert u.knowledge.object(moved).instance.pose != u.scene.object(moved).pose
    _, _, _, _, info = env.step(u.encode(Subtask(Op.PERCEIVE, target=moved)))
    assert info["accepted"] and "perceived" in info["fsm_events"]
    assert u.knowledge.object(moved).instance.pose == u.scene.object(moved).pose
    assert info["execution_time_s"] == pytest.approx(1.0)  # ExecutorConfig.perceive_s
    env.close()


def test_the_time_budget_truncates_and_is_a_temporal_violation():
    env = make()
    env.reset(seed=0, options={**SMALL, "surfaces": CHAIR[:1], "time_budget_min": 0.05})
    _, _, terminated, truncated, info = env.step(env.unwrapped.encode(chair_sequence()[0]))
    assert truncated and not terminated
    assert "time_budget_exceeded" in info["fsm_events"]
    assert ("time_budget", "temporal", 0) in rules(info)
    assert not info["metrics"]["success"]
    env.close()


def test_planning_time_counts_in_the_task_time_and_the_budget():
    env = make()
    _, info = env.reset(seed=0, options={**SMALL, "planning_time_s": 30.0, "time_budget_min": 1.0})
    assert info["task_time_min"] == pytest.approx(0.5)
    env.unwrapped.add_planning_time(45.0)
    _, _, _, truncated, info = env.step(env.unwrapped.encode(Subtask(Op.UVC_ON)))
    assert truncated and info["planning_time_s"] == 75.0
    assert info["reward_terms"]["time"] == pytest.approx(-0.05 * 45.0 / 60.0)
    assert info["metrics"]["planning_time_min"] == pytest.approx(1.25)
    assert ("time_budget", "temporal", 0) in rules(info)
    env.close()


def test_instruction_and_requested_surfaces_are_stored_and_set_after_grounding():
    env = make(lidar=True)
    _, info = env.reset(seed=0, options={**SMALL, "instruction": "Disinfect the chair seats."})
    assert info["instruction"] == "Disinfect the chair seats."
    assert env.unwrapped.knowledge.instruction == "Disinfect the chair seats."
    env.unwrapped.set_requested(["chair_00/seat", "chair_01/seat"])
    table = env.unwrapped.table
    with pytest.raises(UnknownNameError, match="chair_00/seat"):
        env.unwrapped.set_requested(["chair_00/lid"])
    obs, *_, info = env.step(env.unwrapped.encode(Subtask(Op.UVC_ON)))
    assert np.flatnonzero(obs["requested"]).tolist() == sorted(
        [table.slot_of("chair_00/seat"), table.slot_of("chair_01/seat")]
    )
    assert set(info["dose_map"]) == {"chair_00/seat", "chair_01/seat"}
    assert obs in env.observation_space  # the LiDAR follows the rebuilt executor
    with pytest.raises(InvalidArgumentError, match="before the first step"):
        env.unwrapped.set_requested(["chair_00/seat"])
    env.close()


def test_no_prior_and_zero_shot_reset_with_the_room_and_no_object():
    env = make()
    for scenario in ("no_prior", "zero_shot"):
        _, info = env.reset(seed=0, options={"scene_seed": 0, "scenario": scenario})
        assert info["knowledge"]["objects"] == [] and info["target_table"] == ["room"]
        # The evaluator's request (every true surface by default) is not the planner's.
        assert env.unwrapped.requested == tuple(s.id for s in env.unwrapped.scene.surfaces())
        assert info["knowledge"]["requested"] == []
    zero = {o.category.value for o in env.unwrapped.scene.objects}
    assert {"walker", "bedside_cabinet"} <= zero
    env.close()


def test_bad_options_are_refused_with_the_valid_ones_named():
    env = make()
    with pytest.raises(InvalidArgumentError, match="unknown reset options"):
        env.reset(options={"objects": 3})
    with pytest.raises(InvalidArgumentError, match="time_budget_min"):
        env.reset(options={**SMALL, "time_budget_min": 0})
    with pytest.raises(UnknownNameError, match="known surface"):
        env.reset(options={**SMALL, "surfaces": ["table_07/top"]})
    with pytest.raises(InvalidArgumentError, match="mode"):
        DisinfectionEnv(mode="teleport")
    with pytest.raises(InvalidArgumentError, match=r"\('uniform', 'optimal'\), got 'even'"):
        DisinfectionEnv(dwell_allocation="even")  # type: ignore[arg-type]
    optimal = DisinfectionEnv(dwell_allocation="optimal")
    assert optimal._exec_config.sweep.dwell_allocation == "optimal"


def test_same_seed_gives_identical_rollouts_and_different_seeds_differ():
    def rollout(seed):
        env = make(lidar=True)
        obs, info = env.reset(seed=seed, options={"n_objects": 3})
        out = [(obs, info)]
        env.action_space.seed(seed)
        first = env.unwrapped.table.ids[0]
        seq = [
            env.unwrapped.encode(Subtask(Op.NAVIGATE, target=first)),
            env.unwrapped.encode(Subtask(Op.UVC_ON)),
            env.action_space.sample(),
        ]
        for a in seq:
            obs, r, te, tr, info = env.step(a)
            out.append((obs, r, te, tr, info))
            if te or tr:
                break
        env.close()
        return out

    a, b, c = rollout(5), rollout(5), rollout(6)
    assert data_equivalence(a, b, exact=True)
    assert a[0][1]["scene_seed"] != c[0][1]["scene_seed"]
    assert not np.array_equal(a[1][0]["base_pose"], c[1][0]["base_pose"])


@pytest.mark.parametrize("vector_mode", ["sync", "async"])
def test_vector_envs_run(vector_mode):
    venv = gym.make_vec(
        "gat_sim/Disinfection-v0", num_envs=2, vectorization_mode=vector_mode, lidar=False
    )
    obs, _ = venv.reset(seed=[0, 1], options={"n_objects": 2})
    assert obs["base_pose"].shape == (2, 3)
    action = {
        "op": np.array([2, 2]),  # UVC_ON in both
        "target": np.array([0, 0]),
        "dwell": np.zeros((2, 1)),
        "pose": np.zeros((2, 3)),
    }
    obs, reward, _, _, _ = venv.step(action)
    assert obs["lamp"][:, 0].tolist() == [1, 1] and reward.shape == (2,)
    venv.close()


def test_render_draws_a_small_frame():
    env = make(render_mode="rgb_array", render_size=(80, 60))
    env.reset(seed=0, options=SMALL)
    frame = env.render()
    assert frame.shape == (60, 80, 3) and frame.dtype == np.uint8 and frame.std() > 0
    env.close()


def test_bystanders_pause_the_lamp_and_are_reported_as_events():
    env = make()
    env.reset(
        seed=0,
        options={
            "scene_seed": 1826701614,
            "n_objects": 5,
            "n_bystanders": 3,
            "n_events": 4,
            "time_budget_min": 20,
            "surfaces": ["rack_00/shelf_4"],
        },
    )
    steps = run(
        env,
        [
            Subtask(Op.NAVIGATE, target="rack_00"),
            Subtask(Op.UVC_ON),
            Subtask(Op.DISINFECT, target="rack_00/shelf_4"),
        ],
        end=False,
    )
    info = steps[-1][3]
    kinds = [e["kind"] for e in info["events"]]
    assert "bystander_entered" in kinds and "bystander_cleared" in kinds
    assert all(e["source"] == "fsm" for e in info["events"])
    assert info["subtask_result"]["paused_s"] > 0
    # The interlock's stop is a safety stop, not a rule violation, and nobody was exposed.
    assert info["violations"] == [] and info["rule_violation_count"] == 0
    # One stop per intrusion in which the plan wanted the lamp on.
    assert info["safety_stops"] == kinds.count("bystander_entered") >= 1
    assert info["lamp_exposure_s"] == 0.0
    env.close()


def test_objects_moving_during_the_episode_are_reported_once_and_hidden_from_the_knowledge():
    env = make()
    env.reset(seed=0, options={**SMALL, "n_events": 3, "time_budget_min": 2.0})
    u = env.unwrapped
    first = u.scene.events[0]
    believed = u.knowledge.object(first.object_id).instance.pose
    reported = []
    for target in ["chair_00", "rack_00", "chair_01", "chair_00", "rack_00", "chair_01"]:
        _, _, te, tr, info = env.step(u.encode(Subtask(Op.NAVIGATE, target=target)))
        reported += [e for e in info["events"] if e["source"] == "scene"]
        if te or tr or info["execution_time_s"] > first.time_s:
            break
    assert info["execution_time_s"] >= first.time_s
    assert reported[0]["object_id"] == first.object_id
    assert reported[0]["time_s"] == pytest.approx(first.time_s, abs=1e-6)
    assert len({(e["object_id"], e["time_s"]) for e in reported}) == len(reported)
    assert u.knowledge.object(first.object_id).instance.pose == believed
    env.close()


def test_camera_observations_follow_the_robot():
    env = make(cameras=("top_camera", "lamp_depth_camera"), camera_size=(32, 24))
    obs0, _ = env.reset(seed=0, options={**SMALL, "surfaces": CHAIR[:1]})
    assert obs0["image_top_camera"].shape == (24, 32, 3)
    assert obs0["image_top_camera"].dtype == np.uint8
    depth = obs0["image_lamp_depth_camera"]
    assert depth.shape == (24, 32) and depth.dtype == np.float32
    assert np.all((depth >= 0) & (depth <= 4.0))
    obs1, *_ = env.step(env.unwrapped.encode(Subtask(Op.NAVIGATE, target="rack_00")))
    assert obs1 in env.observation_space
    assert not np.array_equal(obs0["image_top_camera"], obs1["image_top_camera"])
    env.close()


@pytest.mark.slow
def test_physics_mode_runs_the_same_plan_to_the_same_dose():
    doses = {}
    for mode in ("kinematic", "physics"):
        env = make(mode=mode)
        env.reset(seed=0, options={**SMALL, "surfaces": CHAIR[:2]})
        steps = run(env, chair_sequence(CHAIR[:2]), end=False)
        m = steps[-1][3]["metrics"]
        assert m["success"] and m["rule_violation_count"] == 0
        doses[mode] = np.array([s["dose_min_mj_per_cm2"] for s in m["surfaces"]])
        env.close()
    np.testing.assert_allclose(doses["physics"], doses["kinematic"], rtol=0.02)


def test_metrics_carry_the_fields_of_the_demo_summary():
    env = make()
    env.reset(seed=0, options={**SMALL, "surfaces": CHAIR[:1]})
    steps = run(env, chair_sequence(CHAIR[:1]))
    m = steps[-1][3]["metrics"]
    assert isinstance(m["success"], bool) and isinstance(m["task_time_min"], float)
    assert isinstance(m["rule_violation_count"], int)
    assert all({"rule", "level", "step"} <= set(v) for v in m["violations"])
    assert {"id", "requested", "dose_min_mj_per_cm2", "target_mj_per_cm2", "disinfected"} <= set(
        m["surfaces"][0]
    )
    assert m["surfaces"][0]["target_mj_per_cm2"] == 25.0  # the sars_cov_2 preset
    assert set(m["violations_by_level"]) == {
        "interaction",
        "logic",
        "spatial",
        "temporal",
        "control",
    }
    env.close()


def test_another_pathogen_preset_sets_the_target_dose():
    env = make(pathogen="s_aureus")
    env.reset(seed=0, options={**SMALL, "surfaces": CHAIR[:1]})
    assert env.unwrapped.criterion.target_mj_per_cm2 == 6.0
    assert env.unwrapped.knowledge.criterion.target_mj_per_cm2 == 6.0
    # The executor plans and judges by the same one value.
    assert env.unwrapped.executor.config.criterion is env.unwrapped.criterion
    env.close()


def test_the_planning_graph_covers_the_requested_objects_from_the_robot():
    env = make()
    env.reset(seed=0, options={**SMALL, "surfaces": [*CHAIR[:1], "rack_00/shelf_0"]})
    names, matrix, poses, _ = env.unwrapped.planning_graph()
    assert names == ["robot", CHAIR_ID, "rack_00"] and set(poses) == {CHAIR_ID, "rack_00"}
    assert matrix[0, 1] > 0 and np.allclose(matrix, matrix.T)
    env.close()


def test_step_accepts_a_subtask_or_its_json_object_as_the_same_action():
    env = make()
    env.reset(seed=0, options={**SMALL, "surfaces": CHAIR[:1]})
    obs, *_, info = env.step({"op": "NAVIGATE", "target": "chair_01"})
    assert info["subtask"] == {"op": "NAVIGATE", "target": "chair_01"} and info["accepted"]
    obs, *_, info = env.step(Subtask(Op.UVC_ON))
    assert obs["lamp"].tolist() == [1, 0]  # planned on, physically off until a DISINFECT
    env.close()


@pytest.mark.parametrize("source", ["prior", "prior_and_lidar"])
def test_the_executor_map_source_is_selectable(source):
    env = make(map_source=source)
    env.reset(seed=0, options={**SMALL, "surfaces": CHAIR[:1]})
    steps = run(env, chair_sequence(CHAIR[:1]), end=False)
    assert steps[-1][3]["metrics"]["success"]
    env.close()


def test_the_readme_environment_snippet_runs_and_succeeds(capsys):
    from pathlib import Path

    readme = (Path(__file__).parent.parent / "README.md").read_text(encoding="utf-8")
    section = readme.split("## Environments", 1)[1]
    code = section.split("```python\n", 1)[1].split("```", 1)[0]
    exec(compile(code, "README.md", "exec"), {})
    assert capsys.readouterr().out.startswith("True ")


def test_the_subtask_cap_truncates_and_runs_the_end_checks():
    env = make(max_subtasks=2)
    env.reset(seed=0, options={**SMALL, "surfaces": CHAIR[:1]})
    steps = run(env, [Subtask(Op.NAVIGATE, target=CHAIR_ID), Subtask(Op.UVC_ON)], end=False)
    _, terminated, truncated, info = steps[-1]
    assert truncated and not terminated
    assert rules(info) == [("lamp_off_at_end", "logic", 2)]  # the lamp was left on
    with pytest.raises(InvalidArgumentError, match="call reset"):
        env.step(env.unwrapped.encode(Subtask(Op.UVC_OFF)))
    env.close()


def test_tracking_all_surfaces_reports_the_dose_that_spills_onto_others():
    env = make(track_all_surfaces=True)
    env.reset(seed=0, options={**SMALL, "surfaces": CHAIR[:1]})
    steps = run(env, chair_sequence(CHAIR[:1]), end=False)
    dose_map = steps[-1][3]["dose_map"]
    assert set(dose_map) == set(env.unwrapped.table.ids) & {
        s.id for s in env.unwrapped.scene.surfaces()
    }
    assert dose_map[CHAIR[0]]["disinfected"]
    assert dose_map[CHAIR[1]]["min_mj_per_cm2"] >= 0.0
    env.close()


def test_reward_weights_are_checked():
    from envs.disinfection import RewardConfig

    with pytest.raises(InvalidArgumentError, match="time_per_min"):
        RewardConfig(time_per_min=-1.0)
    env = make(reward=RewardConfig(success=0.0, time_per_min=0.0))
    env.reset(seed=0, options={**SMALL, "surfaces": CHAIR[:1]})
    steps = run(env, chair_sequence(CHAIR[:1]), end=False)
    assert sum(r for r, *_ in steps) == pytest.approx(2.0)  # dose progress 1 + surface done 1
    env.close()


def test_with_an_exact_prior_the_planning_graph_uses_the_executors_approach_poses():
    env = make()
    env.reset(seed=0, options={**SMALL, "surfaces": [*CHAIR, "rack_00/shelf_2"]})
    u = env.unwrapped
    _, _, poses, _ = u.planning_graph()
    for oid, pose in poses.items():
        np.testing.assert_allclose(pose, u.executor.approach_pose_of(oid), atol=1e-9)
    env.close()


def test_sweep_estimates_come_from_the_believed_room():
    env = make()
    env.reset(seed=0, options={"scene_seed": 3, "n_objects": 3, "prior_moved": 1})
    u = env.unwrapped
    moved = u.scene.prior.moved[0]
    surfaces = [s for s in u.requested if s.startswith(moved + "/")]
    est = u.sweep_estimates(surfaces)
    assert set(est) == set(surfaces)
    for e in est.values():
        if e["reachable"]:
            assert 0 < e["dwell_s"] < e["planned_time_s"] and e["viewpoints"] >= 1
        else:
            assert e["message"]
    believed = u.episode.believed.executor.scene.object(moved).pose
    assert believed == u.knowledge.object(moved).instance.pose != u.scene.object(moved).pose
    with pytest.raises(UnknownNameError):
        u.sweep_estimates(["chair_09/seat"])
    env.close()


@pytest.mark.parametrize("empty", [[], ()])
def test_an_empty_request_is_refused_at_reset_and_after_grounding(empty):
    env = make()
    with pytest.raises(InvalidArgumentError, match=r"surfaces .* needs at least one surface"):
        env.reset(seed=0, options={**SMALL, "surfaces": empty})
    env.reset(seed=0, options={**SMALL, "surfaces": CHAIR})
    with pytest.raises(InvalidArgumentError, match="needs at least one surface"):
        env.unwrapped.set_requested(empty)
    assert env.unwrapped.requested == tuple(CHAIR)  # the request stands
    env.close()


@pytest.mark.parametrize("instruction", [123, ["disinfect the chairs"], "   ", b"chairs"])
def test_an_instruction_that_is_not_text_is_refused_not_stored_as_its_repr(instruction):
    env = make()
    with pytest.raises(
        InvalidArgumentError,
        match=rf"options\['instruction'\] .* got {re.escape(repr(instruction))}",
    ):
        env.reset(seed=0, options={**SMALL, "instruction": instruction})
    env.close()


def test_none_or_an_empty_instruction_means_no_instruction_not_the_text_none():
    env = make()
    for none in (None, ""):
        _, info = env.reset(seed=0, options={**SMALL, "instruction": none})
        assert info["instruction"] == "" and env.unwrapped.knowledge.instruction == ""
    env.close()


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("dwell", np.array([50.0])),
        ("dwell", np.array([-3.0])),
        ("pose", np.array([50.0, 50.0, 0.0])),
        ("foo", 1),
    ],
)
def test_an_action_outside_the_space_is_refused_and_takes_no_step(field, value):
    env = make()
    env.reset(seed=0, options={**SMALL, "surfaces": CHAIR})
    u = env.unwrapped
    good = u.encode(Subtask(Op.DISINFECT, target=CHAIR[0]))
    with pytest.raises(InvalidArgumentError, match=rf"{field}.*{re.escape(repr(value))}"):
        env.step({**good, field: value})
    _, _, _, _, info = env.step(u.encode(Subtask(Op.UVC_ON)))
    assert info["step"] == 1 and info["accepted"] and info["rule_violation_count"] == 0
    assert info["task_time_min"] == pytest.approx(0.0)
    env.close()


@pytest.mark.parametrize("seed", ["abc", 1.7, 2.0, True])
def test_a_scene_seed_that_is_not_an_integer_is_refused_not_truncated(seed):
    env = make()
    with pytest.raises(InvalidArgumentError, match=rf"scene_seed.*got {seed!r}"):
        env.reset(options={**SMALL, "scene_seed": seed})
    with pytest.raises(InvalidArgumentError, match="seed"):
        env.reset(options={**SMALL, "scene_seed": -1})
    env.close()


def test_a_pose_action_of_the_wrong_shape_is_refused_and_the_episode_goes_on():
    env = make()
    env.reset(seed=0, options=SMALL)
    bad = {"op": 0, "target": 0, "dwell": np.zeros(1, np.float32), "pose": np.zeros(7)}
    with pytest.raises(InvalidArgumentError, match=r"shape \(3,\), got shape \(7,\)"):
        env.step(bad)
    _, _, _, _, info = env.step(env.unwrapped.encode(Subtask(Op.UVC_ON)))
    assert info["step"] == 1 and info["accepted"] and info["rule_violation_count"] == 0
    env.close()


def test_a_subtask_given_directly_is_executed_at_full_precision():
    env = make()
    env.reset(seed=0, options={**SMALL, "surfaces": CHAIR[:1]})
    dwell_s = 12.345678901234567
    for sub in chair_sequence(CHAIR[:1])[:2]:
        env.step(sub)
    _, _, _, _, info = env.step(Subtask(Op.DISINFECT, target=CHAIR[0], dwell_s=dwell_s))
    assert info["subtask"]["dwell_s"] == dwell_s and info["accepted"]
    env.close()
    env = make()
    env.reset(seed=0, options={**SMALL, "surfaces": CHAIR[:1]})
    u = env.unwrapped
    for sub in chair_sequence(CHAIR[:1])[:2]:
        env.step(u.encode(sub))
    action = u.encode(Subtask(Op.DISINFECT, target=CHAIR[0], dwell_s=dwell_s))
    _, _, _, _, info = env.step(action)
    # The float32 action carries the dwell to its resolution, not exactly.
    assert info["subtask"]["dwell_s"] == pytest.approx(dwell_s, rel=1e-7)
    env.close()


def test_subtasks_given_directly_that_name_nothing_are_counted_not_raised():
    env = make()
    env.reset(seed=0, options=SMALL)
    _, reward, _, _, info = env.step(Subtask(Op.NAVIGATE, target="chair_09"))
    assert [v["rule"] for v in info["violations"]] == ["known_target"] and not info["accepted"]
    assert reward == pytest.approx(-1.0) and info["subtask"] == {}
    _, _, _, _, info = env.step({"op": "FLY"})
    assert [v["rule"] for v in info["violations"]] == ["subtask_form"]
    _, _, _, _, info = env.step(Subtask(Op.DISINFECT, target=CHAIR[0], dwell_s=1e4))
    assert [v["rule"] for v in info["violations"]] == ["subtask_form"]
    assert "exceeds" in info["violations"][0]["message"]
    # Longer than any time budget: no Subtask holds it (gat_sim.tasks), the JSON form is counted.
    _, _, _, _, info = env.step({"op": "DISINFECT", "target": CHAIR[0], "dwell_s": 1e7})
    assert [v["rule"] for v in info["violations"]] == ["subtask_form"]
    assert "dwell_s must be at most 86400 s" in info["violations"][0]["message"]
    env.close()


def test_a_failed_reset_leaves_no_half_built_episode_behind():
    env = make()
    env.reset(seed=0, options=SMALL)
    with pytest.raises(UnknownNameError, match="table_07/top"):
        env.reset(options={**SMALL, "surfaces": ["table_07/top"]})
    u = env.unwrapped
    assert u.executor is None and u.knowledge is None and u.requested == ()
    with pytest.raises(InvalidArgumentError, match="call reset"):
        env.step(Subtask(Op.UVC_ON))
    with pytest.raises(InvalidArgumentError, match="call reset"):
        u.metrics()
    env.close()


def test_a_plans_dwell_is_scaled_to_the_sweep_from_here_when_its_viewpoints_differ(monkeypatch):
    from envs.execution import retimed

    env = make()
    env.reset(seed=0, options={**SMALL, "surfaces": CHAIR[:1]})
    u = env.unwrapped
    env.step(u.encode(Subtask(Op.NAVIGATE, target=CHAIR_ID)))
    ep, cfg = u.episode, u._exec_config
    est = u.sweep_estimates([CHAIR[0]])[CHAIR[0]]
    sub = Subtask(Op.DISINFECT, target=CHAIR[0], dwell_s=0.8 * est["dwell_s"])  # a short plan
    # From the approach pose the executor runs the estimate's viewpoints: the dwell is the plan's.
    assert retimed(ep, cfg, sub).dwell_s == sub.dwell_s
    # Another stand-off with twice the lamp-on time: the plan's 80 % carries over to it.
    here = ep.executor.sweeps.plan(CHAIR[0])
    other = dataclasses.replace(
        here, standoff_m=here.standoff_m + 0.05, lamp_intervals_s=((0.0, 2 * est["dwell_s"]),)
    )
    monkeypatch.setattr(ep.executor.sweeps, "plan", lambda sid, *a, **k: other)
    assert retimed(ep, cfg, sub).dwell_s == pytest.approx(1.6 * est["dwell_s"], rel=1e-12)
    assert retimed(ep, cfg, Subtask(Op.DISINFECT, target=CHAIR[0])).dwell_s is None
    env.close()


def test_a_plan_files_dwell_basis_is_what_its_dwell_is_scaled_from():
    """Seed 12's regression: the plan was made on a shorter sweep than the one that executes,
    while the execution-time estimate agrees with the execution; the plan's basis decides."""
    from envs.execution import retimed

    env = make()
    env.reset(seed=0, options={**SMALL, "surfaces": CHAIR[:1]})
    u = env.unwrapped
    env.step(u.encode(Subtask(Op.NAVIGATE, target=CHAIR_ID)))
    ep, cfg = u.episode, u._exec_config
    here = ep.executor.sweeps.plan(CHAIR[0]).irradiation_time_s
    u.set_dwell_basis({CHAIR[0]: 0.5 * here})  # the plan's sweep had half the lamp-on time
    sub = Subtask(Op.DISINFECT, target=CHAIR[0], dwell_s=0.5 * here)  # its full dose
    assert retimed(ep, cfg, sub).dwell_s == pytest.approx(here, rel=1e-12)
    # A new plan's estimate replaces the basis: the same sweep, the dwell as planned.
    u.sweep_estimates([CHAIR[0]])
    assert ep.dwell_basis_s[CHAIR[0]] == pytest.approx(here, rel=1e-12)
    assert retimed(ep, cfg, sub).dwell_s == pytest.approx(0.5 * here, rel=1e-12)
    for bad in (0.0, -1.0, float("nan"), "10", True):
        with pytest.raises(InvalidArgumentError, match="dwell basis of"):
            u.set_dwell_basis({CHAIR[0]: bad})
    env.close()


@pytest.mark.parametrize("size", [5, (-5, 10), (True, 3)])
def test_a_bad_camera_size_is_refused_naming_camera_size(size):
    with pytest.raises(InvalidArgumentError, match=r"^camera_size must be \(width, height\)"):
        make(cameras=("top_camera",), camera_size=size)

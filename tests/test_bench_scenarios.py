"""benchmarks/bench_scenarios.py's classification of the requested surfaces short of Φ_target."""

import importlib.util
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_scenarios.py"
_spec = importlib.util.spec_from_file_location("bench_scenarios", SCRIPT)
assert _spec is not None and _spec.loader is not None
bench_scenarios = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench_scenarios)


def _disinfect(target, completed):
    return {"subtask": {"op": "DISINFECT", "target": target}, "completed": completed}


def _summary():
    """A chair measured as chair_p00 and a walker (unknown category) as walker_p01."""
    surfaces = {
        "chair_00/seat": False,  # swept, still short
        "chair_00/back": False,  # no plane
        "chair_00/armrest_left": False,  # no feasible sweep
        "chair_00/armrest_right": False,  # its sweep cut short by the budget
        "chair_00/top": True,
        "walker_00/seat": False,  # one of the walker's planes was swept
        "table_00/top": False,  # the temporal level dropped the table
        "chair_00/armrest_top": False,  # fitted, but no plane of chair_p00 got its name
    }
    return {
        "surfaces": [
            {"id": sid, "requested": True, "disinfected": done} for sid, done in surfaces.items()
        ]
        + [{"id": "rack_00/shelf_0", "requested": False, "disinfected": False}],
        "perception": {
            "objects": [
                {"id": "chair_p00", "truth_id": "chair_00"},
                {"id": "walker_p01", "truth_id": "walker_00"},
                {"id": "table_p02", "truth_id": "table_00"},
            ],
            "unmeasured": [{"id": "chair_00/back"}],
            "perception_time_s": 600.0,
            "views": 12,
            "glanced_regions": 1,
        },
        "unplanned": [{"id": "chair_p00/armrest_left"}],
        "planned_surfaces": [
            "chair_p00/seat",
            "chair_p00/armrest_right",
            "walker_p01/plane_0",
            "walker_p01/plane_1",
            "table_p02/top",
        ],
        "subtask_times": [
            _disinfect("chair_p00/seat", True),
            _disinfect("chair_p00/armrest_right", False),
            _disinfect("walker_p01/plane_1", True),
        ],
        "dropped": [{"object_id": "table_p02"}],
        "safety_stops": 2,
        "lamp_exposure_s": 0.5,
        "planned_vs_executed_s": {"planned": 3000.0, "executed": 3300.0, "paused": 120.0},
        "rule_violation_count": 1,
        "task_time_min": 60.0,
        "end_reason": "time budget: time budget 3588.00 s exceeded",
    }


def test_every_short_surface_gets_the_reason_it_fell_short():
    r = bench_scenarios.classify(_summary())
    assert (r["requested"], r["disinfected"]) == (8, 1)
    assert r["failed"] == {
        "unmeasured": ["chair_00/back"],
        "unnamed": ["chair_00/armrest_top"],
        "unplanned": ["chair_00/armrest_left"],
        "not swept": ["chair_00/armrest_right", "table_00/top"],
        "under-dosed": ["chair_00/seat", "walker_00/seat"],
    }
    assert r["dropped"] == ["table_p02"] and r["perception_time_min"] == 10.0
    assert (r["views"], r["glanced_regions"]) == (12, 1)


def test_an_unknown_objects_surface_is_not_swept_when_none_of_its_planes_was():
    summary = _summary()
    summary["subtask_times"] = [t for t in summary["subtask_times"] if "walker" not in str(t)]
    assert "walker_00/seat" in bench_scenarios.classify(summary)["failed"]["not swept"]


def test_a_with_prior_run_has_nothing_unmeasured_and_its_people_figures_are_summed():
    """No perception report: the request is the plan's (``requested``), the true ids."""
    summary = _summary()
    summary["perception"] = None
    summary["requested"] = ["chair_00/seat", "chair_00/armrest_right", "table_00/top"]
    del summary["planned_surfaces"]
    summary["unplanned"] = [{"id": "chair_00/armrest_left"}]
    summary["subtask_times"] = [_disinfect("chair_00/seat", True)]
    r = bench_scenarios.classify(summary)
    assert r["failed"]["unmeasured"] == r["failed"]["unnamed"] == []
    assert r["failed"]["unplanned"] == ["chair_00/armrest_left"]
    assert r["failed"]["under-dosed"] == ["chair_00/seat"]
    assert "chair_00/armrest_right" in r["failed"]["not swept"]
    assert (r["views"], r["perception_time_min"]) == (0, 0.0)
    runs = [{"scenario": "with_prior", **r}, {"scenario": "with_prior", **r}]
    totals = bench_scenarios._totals(runs, "with_prior")
    people = tuple(totals[k] for k in ("safety_stops", "lamp_exposure_s", "paused_min"))
    assert people == (4, 1.0, 4.0)

"""Tests of planners.planning_cost: the task time planning costs, independent of the machine."""

import pytest

from gat_sim.errors import InvalidArgumentError
from planners.planning_cost import (
    GAT_ITERATION_S,
    GRAPH_NODE_S,
    SWEEP_PLAN_S,
    PlanningCostModel,
    PlanningWork,
)


def test_the_cost_is_each_unit_at_its_stated_cost_plus_the_recorded_latency():
    work = PlanningWork(sweeps=29, graph_nodes=13, gat_iterations=3, recorded_latency_s=12.5)
    expected = 29 * SWEEP_PLAN_S + 13 * GRAPH_NODE_S + 3 * GAT_ITERATION_S + 12.5
    assert PlanningCostModel().cost_s(work) == pytest.approx(expected)
    free = PlanningCostModel(sweep_plan_s=0.0, graph_node_s=0.0, gat_iteration_s=1.0)
    assert free.cost_s(work) == pytest.approx(3.0 + 12.5)
    assert PlanningCostModel().cost_s(PlanningWork()) == 0.0


def test_bad_work_and_costs_are_refused_with_the_value():
    with pytest.raises(InvalidArgumentError, match="sweeps must be an int >= 0, got -1"):
        PlanningWork(sweeps=-1)
    with pytest.raises(InvalidArgumentError, match="recorded_latency_s"):
        PlanningWork(recorded_latency_s=float("nan"))
    with pytest.raises(InvalidArgumentError, match="gat_iteration_s"):
        PlanningCostModel(gat_iteration_s=-0.1)

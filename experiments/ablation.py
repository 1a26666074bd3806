"""The ablation of E1: what GAT's generator adds when the analytical model's search is bounded.

On E1's sizes the AM (Christofides plus an unbounded local search) solves the patrol alone in its
first iteration, so GAT's result does not depend on its generator (``docs/e1``). The paper argues
for "rapid iterations" between the AM and the generator instead of one exhaustive search. This
suite takes that literally and asks where the generator then matters:

- every AM call gets a **move budget**: its local search may apply at most
  ``ceil(b · n)`` improving moves (2-opt / Or-opt, descents after kicks included;
  :attr:`planners.analytical_model.AMConfig.max_moves_per_node` = b), with the AM's default
  kicks per node; a budget in moves, not in seconds, so every number but the wall times is the
  same on every machine;
- every arm makes exactly ``K`` AM calls (``--iterations``; the convergence test is off), so the
  arms spend the same search budget;
- patrols of up to :data:`VENUE_MAX_WAYPOINTS` waypoints are E1's instances (the venue's
  geodesic distances: 51 and 125 are E1's own); 500 and 1,000 waypoints do not fit the venue
  (:func:`gat_sim.patrol.max_patrol_waypoints`) and are uniform random points at
  :data:`UNIFORM_DENSITY_PER_M2` with Euclidean distances.

The arms (:data:`ABLATION_ARMS`):

- ``am_only``: the AM iterated on its own output from GAT's random start S_0, no generator
  (:class:`planners.generators.baselines.CurrentGenerator`); the local search starts from S_c;
- ``am_christofides``: the same with Algorithm 2's start (Christofides' tour when it is shorter
  than the candidate, so from K = 1 on);
- ``gat_random``: GAT whose generator proposes a fresh random permutation per call; the search
  starts from the candidate;
- ``gat_nn``: GAT with the pretrained NN, fine-tuned online; the search starts from the candidate
  (the paper's "a bounded local search started from the generator's candidate");
- ``gat_nn_christofides``: GAT with the NN and Algorithm 2's start;
- ``am_christofides_wall``: ``am_christofides`` given the moves ``gat_nn``'s wall time would buy:
  the per-call budget times the measured wall-time ratio of ``gat_nn`` to ``am_christofides``
  (its own wall time is reported; this arm alone depends on the machine).

Records go to ``OUT/ablation.jsonl`` (key: waypoints, seed, budget, arm; resumable; a run recorded
with another ``iterations`` is refused, :class:`experiments.results.ResultsLog`) and the table
to ``OUT/ablation.md`` (:func:`write_summary`); ``gat-sim ablation`` runs both.
"""

from __future__ import annotations

import math
import time
from collections import defaultdict
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from experiments.results import ResultsLog, output_dir, write_atomic
from gat_sim.errors import InvalidArgumentError
from planners.analytical_model import AMConfig, SpatialStart
from planners.gat import GATConfig, run_gat
from planners.generators.base import Generator
from planners.problem import PlanningProblem

__all__ = [
    "ABLATION_ARMS",
    "DEFAULT_ITERATIONS",
    "DEFAULT_MOVES_PER_NODE",
    "DEFAULT_SIZES",
    "UNIFORM_DENSITY_PER_M2",
    "VENUE_MAX_WAYPOINTS",
    "ablation_instance",
    "run_instance",
    "run_suite",
    "write_summary",
]

#: Every arm, in table order (see the module docstring).
ABLATION_ARMS = (
    "am_only",
    "am_christofides",
    "gat_random",
    "gat_nn",
    "gat_nn_christofides",
    "am_christofides_wall",
)
#: The issue's sizes: E1's two, and two where a bounded search cannot finish in one call.
DEFAULT_SIZES = (51, 125, 500, 1000)
#: AM calls per run (K_max + 1, the convergence test off).
DEFAULT_ITERATIONS = 10
#: Improving moves per node per AM call: half a move per node leaves a random start far from a
#: local optimum after one call at every size (a 2-opt descent from a random tour applies more
#: than one move per node), so the budget binds.
DEFAULT_MOVES_PER_NODE = (0.5,)
#: Density of the uniform instances beyond the venue's capacity [waypoints / m²] (the venue
#: holds about 500 waypoints on 65 m² of free public area at its packing limit).
UNIFORM_DENSITY_PER_M2 = 1.0
#: Largest patrol drawn in the venue: its sampler slows down well before its packing limit
#: (:func:`gat_sim.patrol.max_patrol_waypoints`: 400 waypoints take about 110 s to place and measure).
VENUE_MAX_WAYPOINTS = 200

_GENERATOR_OF = {
    "am_only": "current",
    "am_christofides": "current",
    "gat_random": "random",
    "gat_nn": "nn",
    "gat_nn_christofides": "nn",
    "am_christofides_wall": "current",
}


def ablation_instance(n_waypoints: int, seed: int) -> tuple[np.ndarray, np.ndarray, str]:
    """The waypoints (N, 2) [m], their distance matrix (N, N) [m] (to 0.1 mm) and the instance
    kind: E1's venue instance up to :data:`VENUE_MAX_WAYPOINTS`, else ``"uniform"``."""
    if n_waypoints <= VENUE_MAX_WAYPOINTS:
        from experiments.e1 import patrol_instance

        xy, dist = patrol_instance(n_waypoints, seed)
        return xy, np.round(dist, 4), "venue"
    side_m = math.sqrt(n_waypoints / UNIFORM_DENSITY_PER_M2)
    xy = np.random.default_rng(seed).uniform(0.0, side_m, size=(n_waypoints, 2))
    dist = np.linalg.norm(xy[:, None, :] - xy[None, :, :], axis=-1)
    return xy, np.round(dist, 4), "uniform"


def _generator(kind: str) -> Generator:
    if kind == "nn":
        from planners.generators.nn import NNGenerator

        return NNGenerator.pretrained()
    from planners.generators.baselines import CurrentGenerator, RandomGenerator

    return RandomGenerator() if kind == "random" else CurrentGenerator()


def _run_arm(
    arm: str,
    problem: PlanningProblem,
    seed: int,
    iterations: int,
    moves_per_node: float,
) -> dict[str, Any]:
    start: SpatialStart = "algorithm2" if "christofides" in arm else "candidate"
    am = AMConfig(max_moves_per_node=moves_per_node, spatial_start=start)
    # grad_min = -inf: the ε/∇ test never stops the loop, so every arm makes K AM calls.
    config = GATConfig(seed=seed, k_max=iterations - 1, grad_min=-math.inf, am=am)
    t0 = time.perf_counter()
    result = run_gat(problem, _generator(_GENERATOR_OF[arm]), config)
    wall = time.perf_counter() - t0
    return {
        "length_m": result.path_length_m,
        "am_calls": len(result.history),
        "wall_s": wall,
        "am_wall_s": float(sum(h.time_s for h in result.history)),
        "L_am": [h.L_am for h in result.history],
        "L_nn": [h.L_nn for h in result.history],
        "moves_per_node": moves_per_node,
    }


def run_instance(
    n_waypoints: int,
    seed: int,
    moves_per_node: float,
    *,
    iterations: int = DEFAULT_ITERATIONS,
    arms: Sequence[str] = ABLATION_ARMS,
) -> list[dict[str, Any]]:
    """Run ``arms`` on one instance at one budget; returns their records in table order."""
    from experiments.e1 import reference_length_m

    xy, dist, kind = ablation_instance(n_waypoints, seed)
    start = (float(xy[0, 0]), float(xy[0, 1]), 0.0)
    problem = PlanningProblem.patrol(xy[1:], start_pose=start, distance_m=dist, closed=True)
    common = {
        "waypoints": n_waypoints,
        "seed": seed,
        "budget": moves_per_node,
        "iterations": iterations,
        "instance": kind,
        "reference_length_m": reference_length_m(dist, seed),
    }
    want = set(arms)
    out: dict[str, dict[str, Any]] = {}
    for arm in ABLATION_ARMS[:-1]:
        wall_base = arm in ("gat_nn", "am_christofides") and "am_christofides_wall" in want
        if arm in want or wall_base:
            out[arm] = _run_arm(arm, problem, seed, iterations, moves_per_node)
    if "am_christofides_wall" in want:
        ratio = out["gat_nn"]["wall_s"] / max(out["am_christofides"]["wall_s"], 1e-9)
        rec = _run_arm("am_christofides_wall", problem, seed, iterations, moves_per_node * ratio)
        rec["wall_ratio"] = ratio
        out["am_christofides_wall"] = rec
    return [{**common, "arm": arm, **out[arm]} for arm in ABLATION_ARMS if arm in want]


def _key(record: Mapping[str, Any]) -> tuple[int, int, float, str]:
    return (int(record["waypoints"]), int(record["seed"]), float(record["budget"]), record["arm"])


def run_suite(
    sizes: Sequence[int],
    seeds: Sequence[int],
    budgets: Sequence[float],
    out_dir: str | Path,
    *,
    iterations: int = DEFAULT_ITERATIONS,
    arms: Sequence[str] | None = None,
) -> Path:
    """Run every (size, seed, budget, arm) not yet in ``out_dir/ablation.jsonl``; returns it.

    Raises:
        InvalidArgumentError: empty sizes, seeds or budgets, a size below 3, a negative seed, a
            budget that is not a finite number > 0, fewer than 1 iteration, an unknown arm.
    """
    if not sizes or not seeds or not budgets:
        raise InvalidArgumentError("the ablation needs a waypoint count, a seed and a budget")
    for n in sizes:
        if isinstance(n, bool) or not isinstance(n, int) or n < 3:
            raise InvalidArgumentError(f"waypoint counts must be integers >= 3, got {n!r}")
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise InvalidArgumentError(f"seeds must be non-negative integers, got {s!r}")
    for b in budgets:
        AMConfig(max_moves_per_node=b)  # refuses a bad budget before any run
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 1:
        raise InvalidArgumentError(f"iterations must be an integer >= 1, got {iterations!r}")
    chosen = ABLATION_ARMS if arms is None else tuple(dict.fromkeys(arms))
    bad = [a for a in chosen if a not in ABLATION_ARMS]
    if bad or not chosen:
        raise InvalidArgumentError(
            f"unknown ablation arms {bad or '(none)'}; valid: {', '.join(ABLATION_ARMS)}"
        )

    def settings(record: Mapping[str, Any]) -> dict[str, Any]:
        # What this invocation would record for the run: its AM calls, of the runs it asks for.
        n, s, b, arm = _key(record)
        asked = n in sizes and s in seeds and b in map(float, budgets) and arm in chosen
        return {"iterations": iterations} if asked else {}

    results = ResultsLog(output_dir(out_dir) / "ablation.jsonl", _key, settings=settings)
    done = results.done()
    for n in sizes:
        for s in seeds:
            for b in budgets:
                left = [a for a in chosen if (n, s, float(b), a) not in done]
                if left:
                    records = run_instance(n, s, float(b), iterations=iterations, arms=left)
                    results.append_many(records)
                    done.update(_key(r) for r in records)
    return results.path


def write_summary(jsonl: str | Path, out_dir: str | Path) -> Path:
    """Write ``ablation.md``: per size and budget, every arm's gap to the reference and wall time."""
    records = list(ResultsLog(jsonl, _key).records())
    if not records:
        raise InvalidArgumentError(f"{jsonl} holds no ablation records")
    by: dict[tuple[int, float], dict[str, list[dict[str, Any]]]] = defaultdict(
        lambda: defaultdict(list)
    )
    for r in records:
        by[(int(r["waypoints"]), float(r["budget"]))][r["arm"]].append(r)
    lines = [
        "| waypoints | instance | moves / node / call | arm | seeds | gap to reference "
        "mean [%] | min to max [%] | path length mean [m] | wall mean [s] |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for n, b in sorted(by):
        for arm in ABLATION_ARMS:
            rs = sorted(by[(n, b)].get(arm, []), key=lambda r: r["seed"])
            if not rs:
                continue
            gaps = [100.0 * (r["length_m"] / r["reference_length_m"] - 1.0) for r in rs]
            budget = f"{b:g}"
            if arm == "am_christofides_wall":
                budget = f"{b:g} × {np.mean([r['wall_ratio'] for r in rs]):.0f}"
            lines.append(
                f"| {n} | {rs[0]['instance']} | {budget} | {arm} | {len(rs)} | "
                f"{np.mean(gaps):.2f} | {min(gaps):.2f} to {max(gaps):.2f} | "
                f"{np.mean([r['length_m'] for r in rs]):.2f} | "
                f"{np.mean([r['wall_s'] for r in rs]):.2f} |"
            )
    iterations = sorted({int(r["am_calls"]) for r in records})
    md = Path(out_dir) / "ablation.md"
    write_atomic(
        md,
        "# Ablation: GAT vs the AM alone under a per-call move budget\n\n"
        + "\n".join(lines)
        + f"\n\nEvery run makes {', '.join(map(str, iterations))} AM calls. The gap is to the "
        "best tour `planners.spatial.solve_tour` finds with a long budget (E1's reference). "
        "`am_christofides_wall` gets the per-call budget times the measured wall-time ratio of "
        "`gat_nn` to `am_christofides` (the moves `gat_nn`'s time would buy); its wall time is "
        "its own. `experiments/ablation.py` describes every arm.\n",
    )
    return md

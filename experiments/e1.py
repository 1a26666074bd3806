"""Experiment E1 of the paper: patrol waypoint orderings, GAT versus the generator alone.

For each waypoint count N and seed s, :func:`patrol_instance` draws N reachable waypoints in the
public area (corridor and lounge) and their geodesic distance matrix; waypoint 0 is where the
robot starts, and a patrol is a closed tour over all N. Two methods order them:

- ``gat``: Algorithm 1 with the offline neural generator (pretrained, fine-tuned online on the
  AM's output);
- ``generator_only``: the paper's "LLM only" baseline: the same generator, fresh from its
  pretrained weights, called as many times as GAT called it, keeping its best (no AM, no
  fine-tuning; see :func:`planners.gat.run_generator_only`).

Each run is one line of ``e1.jsonl`` (written as it finishes, so an interrupted suite resumes where
it stopped); :func:`write_summary` turns the file into ``e1.md`` and ``fig4.png``. The reference
column is the best tour :func:`planners.spatial.solve_tour` finds with a long budget
(:data:`REFERENCE_KICKS_PER_NODE` kicks per node), a near-optimal yardstick (within 0.2 % of the
TSPLIB optima on average, ``benchmarks/bench_tsp.py``).
"""

from __future__ import annotations

import functools
import logging
import math
import time
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np

from experiments.results import ResultsLog, output_dir, write_atomic
from gat_sim.errors import InvalidArgumentError
from gat_sim.tasks import Op
from planners.gat import GATConfig, run_gat, run_generator_only
from planners.generators.nn import NNGenerator
from planners.problem import PlanningProblem
from planners.spatial import LocalSearchConfig, solve_tour

__all__ = [
    "METHODS",
    "PAPER_LENGTHS_M",
    "max_waypoints",
    "patrol_instance",
    "run_instance",
    "run_suite",
    "write_summary",
]

log = logging.getLogger(__name__)

METHODS = ("gat", "generator_only")
#: The paper's path lengths (Sec. III-C 1, Fig. 4) [m]: waypoints -> method -> length.
PAPER_LENGTHS_M: dict[int, dict[str, float]] = {
    51: {"gat": 77.50, "generator_only": 261.978},
    125: {"gat": 95.489, "generator_only": 733.072},
}
REFERENCE_KICKS_PER_NODE = 64


def patrol_instance(n_waypoints: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """N reachable waypoints in the public area and their geodesic distance matrix.

    The waypoints come from the sampler ``gat_sim/Patrol-v0`` uses
    (:func:`gat_sim.patrol.sample_patrol_waypoints` on the default venue).

    Returns:
        ``(waypoints_xy (N, 2) [m], distance_m (N, N) [m])``.
    """
    from gat_sim.navigation import room_grid
    from gat_sim.patrol import patrol_distance_matrix, sample_patrol_waypoints
    from gat_sim.room import default_room

    room = default_room()
    grid = room_grid(room)
    waypoints = sample_patrol_waypoints(room, n_waypoints, seed, grid)
    return waypoints, patrol_distance_matrix(waypoints, grid)


def _problem(waypoints: np.ndarray, dist: np.ndarray) -> PlanningProblem:
    start = (float(waypoints[0, 0]), float(waypoints[0, 1]), 0.0)
    return PlanningProblem.patrol(waypoints[1:], start_pose=start, distance_m=dist, closed=True)


def _order(sequence: Iterable[Any], problem: PlanningProblem) -> list[int]:
    """Node order of a NAVIGATE-only sequence, starting at the start node 0."""
    return [0] + [problem.node_of(s.target) for s in sequence if s.op is Op.NAVIGATE]


def _closed_length(dist: np.ndarray, order: Sequence[int]) -> float:
    idx = np.asarray(order)
    return float(dist[idx, np.roll(idx, -1)].sum())


def run_instance(n_waypoints: int, seed: int, *, k_max: int | None = None) -> list[dict[str, Any]]:
    """Run both methods on one instance; returns their two records (GAT first)."""
    waypoints, exact = patrol_instance(n_waypoints, seed)
    # The record stores the matrix to 0.1 mm; every length is computed on what is stored.
    dist = np.round(exact, 4)
    problem = _problem(waypoints, dist)
    config = GATConfig(seed=seed) if k_max is None else GATConfig(seed=seed, k_max=k_max)
    _, ref_len = solve_tour(
        dist,
        start=0,
        closed=True,
        seed=seed,
        # No wall-clock cap: the kick budget alone ends the search, so the reference is the same
        # on any machine.
        config=LocalSearchConfig(kicks_per_node=REFERENCE_KICKS_PER_NODE, kick_growth_n=None),
    )
    common = {
        "waypoints": n_waypoints,
        "seed": seed,
        "waypoints_xy": np.round(waypoints, 4).tolist(),
        "distance_matrix": dist.tolist(),
        "reference_length_m": ref_len,
    }
    t0 = time.perf_counter()
    gat = run_gat(problem, NNGenerator.pretrained(), config)
    gat_wall = time.perf_counter() - t0
    gat_order = _order(gat.sequence, problem)
    t0 = time.perf_counter()
    base = run_generator_only(problem, NNGenerator.pretrained(), gat.generator_calls, seed=seed)
    base_wall = time.perf_counter() - t0
    base_order = _order(base.sequence, problem)
    return [
        {
            **common,
            "method": "gat",
            "order": gat_order,
            "length_m": _closed_length(dist, gat_order),
            "generator_calls": gat.generator_calls,
            "converged": gat.converged,
            "L_approx": gat.L_approx,
            "L_0": gat.L_0,
            "wall_s": gat_wall,
            "history": [r.to_json() for r in gat.history],
        },
        {
            **common,
            "method": "generator_only",
            "order": base_order,
            "length_m": _closed_length(dist, base_order),
            "generator_calls": gat.generator_calls,
            "L_0": base.L_0,
            "wall_s": base_wall,
            "history": [
                {"call": k + 1, "L_nn": length, "logic_violations": v}
                for k, (length, v) in enumerate(
                    zip(base.lengths_m, base.violations_per_call, strict=True)
                )
            ],
        },
    ]


def _key(record: Mapping[str, Any]) -> tuple[int, int, str]:
    """A record's run: (waypoints, seed, method). The method belongs in it: an instance's two
    records are two runs, and a torn one must be redone even when its sibling is whole."""
    return (int(record["waypoints"]), int(record["seed"]), str(record["method"]))


#: Random sequential addition of disks jams at 54.7 % coverage (Feder, J. Theor. Biol. 87 (1980)
#: 237-254), the limit of :func:`gat_sim.patrol.sample_patrol_waypoints`' rejection sampling.
RSA_JAMMING_COVERAGE = 0.547


@functools.lru_cache(maxsize=1)
def max_waypoints() -> int:
    """The most waypoints the E1 sampler can place in the default venue's public area.

    Disks of diameter :data:`gat_sim.patrol.DEFAULT_MIN_SPACING_M` (two waypoints closer than
    that are refused) on the free public area (grid cells of :attr:`Room.patrol_area` where the
    robot's footprint fits) cover at most :data:`RSA_JAMMING_COVERAGE` of it when placed at
    random: about 500 on the default venue (65 m² free, 0.30 m spacing). Beyond this count the
    sampler spends its 200 proposals per waypoint and fails; below it, a suite's time grows
    faster than N² (here: 125 waypoints about 23 s per instance, 400 about 110 s).
    """
    from gat_sim.navigation import room_grid
    from gat_sim.patrol import DEFAULT_MIN_SPACING_M
    from gat_sim.room import default_room

    room = default_room()
    grid = room_grid(room)
    ix, iy = np.nonzero(grid.free)
    centers = grid.origin_xy + (np.stack([ix, iy], axis=1) + 0.5) * grid.resolution_m
    inside = np.zeros(len(centers), dtype=bool)
    for r in room.patrol_area:
        inside |= (
            (centers[:, 0] >= r.xmin)
            & (centers[:, 0] <= r.xmax)
            & (centers[:, 1] >= r.ymin)
            & (centers[:, 1] <= r.ymax)
        )
    free_m2 = float(inside.sum()) * grid.resolution_m**2
    disk_m2 = math.pi * (DEFAULT_MIN_SPACING_M / 2) ** 2
    return int(RSA_JAMMING_COVERAGE * free_m2 / disk_m2)


def run_suite(
    sizes: Sequence[int],
    seeds: Sequence[int],
    out_dir: str | Path,
    *,
    workers: int = 1,
    k_max: int | None = None,
    progress: bool = True,
) -> Path:
    """Run every (size, seed, method) not yet in ``out_dir/e1.jsonl``; returns the file's path.

    Both methods of an instance are appended together (one write), after the instance finishes.
    A record lost to a kill (a torn last line) is redone: an instance runs again when any of its
    methods lacks a record, and only the missing records are appended (the runs are seeded, so
    the redone record equals the lost one, wall-clock fields aside).

    Raises:
        InvalidArgumentError: empty sizes or seeds, a size below 3 or above
            :func:`max_waypoints`, a bad seed, worker count or K_max (before anything runs).
    """
    if not sizes or not seeds:
        raise InvalidArgumentError("E1 needs at least one waypoint count and one seed")
    for n in sizes:
        if isinstance(n, bool) or not isinstance(n, int) or n < 3:
            raise InvalidArgumentError(f"waypoint counts must be integers >= 3, got {n!r}")
    too_many = [n for n in sizes if n > max_waypoints()]
    if too_many:
        from gat_sim.patrol import DEFAULT_MIN_SPACING_M

        raise InvalidArgumentError(
            f"waypoint count {too_many[0]} exceeds {max_waypoints()}, the most the sampler can "
            f"place {DEFAULT_MIN_SPACING_M:.2f} m apart in the venue's public area (random "
            f"packing jams at {RSA_JAMMING_COVERAGE:.1%} coverage); 400 waypoints take about "
            "2 min per instance"
        )
    if workers < 1:
        raise InvalidArgumentError(f"--workers must be >= 1, got {workers}")
    for s in seeds:
        if not isinstance(s, int) or s < 0:
            raise InvalidArgumentError(f"seeds must be non-negative integers, got {s!r}")
    if k_max is not None:
        GATConfig(k_max=k_max)  # refuse a bad K_max before any run starts
    out = output_dir(out_dir)
    results = ResultsLog(out / "e1.jsonl", _key)
    done = results.done()
    grid = _grid(sizes, seeds)
    todo = sorted({(n, s) for n, s, _ in grid - done}, key=lambda k: (sizes.index(k[0]), k[1]))
    if done:
        log.info(
            "resuming: %d of %d record(s) done, %d instance(s) to run",
            len(done & grid),
            len(grid),
            len(todo),
        )

    def append_missing(records: list[dict[str, Any]]) -> None:
        missing = [r for r in records if _key(r) not in done]
        results.append_many(missing)
        done.update(_key(r) for r in missing)

    bar = _progress(len(todo), progress)
    if workers == 1 or len(todo) <= 1:
        for n, s in todo:
            bar.set_postfix_str(f"N={n} seed={s}", refresh=True)
            append_missing(run_instance(n, s, k_max=k_max))
            bar.update(1)
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(run_instance, n, s, k_max=k_max): (n, s) for n, s in todo}
            for future in as_completed(futures):
                append_missing(future.result())
                bar.update(1)
    bar.close()
    return results.path


def _grid(sizes: Sequence[int], seeds: Sequence[int]) -> set[tuple[int, int, str]]:
    return {(n, s, m) for n in sizes for s in seeds for m in METHODS}


def _progress(total: int, enabled: bool) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, desc="E1 instances", unit="inst", disable=not enabled)


def _stats(values: Sequence[float]) -> tuple[float, float]:
    arr = np.asarray(values, dtype=float)
    return float(arr.mean()), float(arr.std(ddof=1)) if len(arr) > 1 else 0.0


def write_summary(jsonl: str | Path, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``e1.md`` (table) and ``fig4.png`` (convergence) from the records of a suite."""
    out = Path(out_dir)
    unique: dict[tuple[int, int, str], dict[str, Any]] = {}
    for r in ResultsLog(jsonl, _key).records():
        unique.setdefault(_key(r), r)  # a run recorded twice (two suites at once) counts once
    records = list(unique.values())
    if not records:
        raise InvalidArgumentError(f"{jsonl} holds no E1 records")
    by: dict[tuple[int, str], list[dict[str, Any]]] = defaultdict(list)
    for r in records:
        by[(int(r["waypoints"]), str(r["method"]))].append(r)
    sizes = sorted({n for n, _ in by})
    for n in sizes:
        seeds_of = {m: sorted(r["seed"] for r in by.get((n, m), [])) for m in METHODS}
        if len({tuple(v) for v in seeds_of.values()}) > 1:
            raise InvalidArgumentError(
                f"{jsonl}: the methods of {n} waypoints ran on different seeds ({seeds_of}); "
                "rerun the suite with the same arguments to complete it"
            )
    lines = [
        "| waypoints | method | seeds | path length mean ± sd [m] | min-max [m] | "
        "GAT / generator-only | / reference | paper [m] |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for n in sizes:
        gat_mean = _stats([r["length_m"] for r in by.get((n, "gat"), [])] or [math.nan])[0]
        base_mean = _stats(
            [r["length_m"] for r in by.get((n, "generator_only"), [])] or [math.nan]
        )[0]
        for method in METHODS:
            rs = sorted(by.get((n, method), []), key=lambda r: r["seed"])
            if not rs:
                continue
            lengths = [r["length_m"] for r in rs]
            mean, sd = _stats(lengths)
            ref = np.mean([r["length_m"] / r["reference_length_m"] for r in rs])
            ratio = f"{gat_mean / base_mean:.3f}" if method == "gat" else ""
            paper = PAPER_LENGTHS_M.get(n, {}).get(method)
            paper_s = f"{paper:.2f}" if paper is not None else "-"
            if method == "gat" and n in PAPER_LENGTHS_M:
                p = PAPER_LENGTHS_M[n]
                paper_s += f" (ratio {p['gat'] / p['generator_only']:.3f})"
            lines.append(
                f"| {n} | {method} | {len(rs)} | {mean:.2f} ± {sd:.2f} | "
                f"{min(lengths):.2f}-{max(lengths):.2f} | {ratio} | {ref:.3f} | {paper_s} |"
            )
    table = "\n".join(lines)
    md = out / "e1.md"
    write_atomic(
        md,
        "# E1: patrol waypoint orderings (GAT vs generator only)\n\n"
        + table
        + "\n\n`/ reference` is the mean ratio of each run's length to the best tour "
        "`planners.spatial.solve_tour` finds with a long budget on the same instance. "
        "The paper's venue and waypoints are not published; its lengths are shown for scale.\n",
    )
    fig = out / "fig4.png"
    _plot_convergence(by, sizes, fig)
    return md, fig


def _plot_convergence(
    by: Mapping[tuple[int, str], list[dict[str, Any]]], sizes: Sequence[int], path: Path
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(sizes), figsize=(5.5 * len(sizes), 7), squeeze=False)
    for col, n in enumerate(sizes):
        ax, ax_loss = axes[0, col], axes[1, col]
        first = min((x["seed"] for x in by.get((n, "gat"), [])), default=None)
        for r in sorted(by.get((n, "gat"), []), key=lambda r: r["seed"]):
            k = [h["k"] for h in r["history"]]
            # K = 0 is S_0, the random permutation both methods start from (Algorithm 1, line 4).
            ax.plot(
                [0, *k],
                [r["L_0"]] + [h["L_am"] for h in r["history"]],
                color="tab:blue",
                alpha=0.8,
                label="GAT: AM" if r["seed"] == first else None,
            )
            ax.plot(
                k,
                [h["L_nn"] for h in r["history"]],
                color="tab:orange",
                alpha=0.8,
                label="GAT: NN" if r["seed"] == first else None,
            )
            losses = [h["nn_loss"] for h in r["history"]]
            ax_loss.plot(
                k, [np.nan if v is None else v for v in losses], color="tab:orange", alpha=0.8
            )
        for i, r in enumerate(sorted(by.get((n, "generator_only"), []), key=lambda r: r["seed"])):
            calls = [0] + [h["call"] for h in r["history"]]
            best = np.minimum.accumulate([r["L_0"]] + [h["L_nn"] for h in r["history"]])
            ax.plot(
                calls,
                best,
                color="tab:gray",
                linestyle="--",
                alpha=0.8,
                label="generator only (best so far)" if i == 0 else None,
            )
        ax.set_title(f"{n} waypoints")
        ax.set_xlabel("iteration K")
        ax.set_ylabel("path length [m] (log scale)")
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.legend()
        ax_loss.set_xlabel("iteration K")
        ax_loss.set_ylabel("NN imitation loss on S_am")
        ax_loss.grid(alpha=0.3)
    fig.suptitle("E1 convergence (cf. the paper's Fig. 4)")
    fig.tight_layout()
    write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)

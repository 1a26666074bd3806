"""Experiment E1 of the paper: patrol waypoint orderings, GAT versus the generator alone.

For each waypoint count N and seed s, :func:`patrol_instance` draws N reachable waypoints in the
public area (corridor and lounge) and their geodesic distance matrix; waypoint 0 is where the
robot starts, and a patrol is a closed tour over all N. The arms (:data:`ARMS`) order them:

- ``gat_nn``: Algorithm 1 with the offline neural generator (pretrained, fine-tuned online on the
  AM's output);
- ``gat_llm``: Algorithm 1 with a real LLM (SmolLM2-135M-Instruct in process, in-context
  learning), K_max capped (:data:`experiments.e1_llm.LLM_K_MAX`), replayed from committed
  recordings (:mod:`experiments.e1_llm`);
- ``nn_only`` / ``llm_only``: the paper's "LLM only" baseline: the same generator, fresh, called
  as many times as its GAT arm called it, keeping its best (no AM, no learning;
  :func:`planners.gat.run_generator_only`);
- ``am_only``: the AM alone on GAT's random start S_0 (Christofides, local search; no generator);
- ``random``: the best of as many random permutations as ``gat_nn`` made generator calls.

Each run is one line of ``e1.jsonl`` carrying its ``arm`` (and ``model``, the model's name, and
``weights_sha256`` for the LLM arms, and the ``k_max`` its GAT run had), written as the instance
finishes; the resume key is (waypoints, seed, arm), so a suite resumes where it stopped and new
arms can be added to a finished suite, and a run recorded with another K_max is refused
(:data:`K_MAX_ARMS`, :class:`experiments.results.ResultsLog`). :func:`write_summary` turns the file into ``e1.md`` and ``fig4.png``. The reference
column is the best tour :func:`planners.spatial.solve_tour` finds with a long budget
(:data:`REFERENCE_KICKS_PER_NODE` kicks per node), a near-optimal yardstick (within 0.2 % of the
TSPLIB optima on average, ``benchmarks/bench_tsp.py``).
"""

from __future__ import annotations

import logging
import math
import time
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from experiments.parallel import cell_map, check_dask_address
from experiments.results import ResultsLog, output_dir, write_atomic
from gat_sim.errors import InvalidArgumentError
from gat_sim.tasks import Op
from planners.analytical_model import AnalyticalModel
from planners.gat import (
    GATConfig,
    GATResult,
    random_permutation_sequence,
    run_gat,
    run_generator_only,
    sequence_path_length_m,
)
from planners.generators.nn import NNGenerator
from planners.problem import PlanningProblem
from planners.spatial import LocalSearchConfig, solve_tour

__all__ = [
    "ARMS",
    "K_MAX_ARMS",
    "LLM_ARMS",
    "PAPER_LENGTHS_M",
    "default_arms",
    "patrol_instance",
    "run_instance",
    "run_suite",
    "write_summary",
]

log = logging.getLogger(__name__)

#: Every arm, in table order.
ARMS = ("random", "llm_only", "nn_only", "am_only", "gat_nn", "gat_llm")
#: The arms that call the LLM (replayed unless recording).
LLM_ARMS = ("llm_only", "gat_llm")
#: The arms whose result depends on ``--k-max`` (GAT's, and the baselines that take their call
#: count from it); the LLM arms run at :data:`experiments.llm_replays.LLM_K_MAX` whatever it is.
K_MAX_ARMS = ("random", "nn_only", "gat_nn")
#: Records written before arms existed: their ``method`` -> arm.
_LEGACY_METHODS = {"gat": "gat_nn", "generator_only": "nn_only"}
#: The paper's path lengths (Sec. III-C 1, Fig. 4) [m]: waypoints -> arm -> length. The paper ran
#: GAT and the LLM alone (GPT-4); its other arms have no published values.
PAPER_LENGTHS_M: dict[int, dict[str, float]] = {
    51: {"gat_llm": 77.50, "llm_only": 261.978},
    125: {"gat_llm": 95.489, "llm_only": 733.072},
}
REFERENCE_KICKS_PER_NODE = 64


def default_arms(sizes: Sequence[int], seeds: Sequence[int]) -> tuple[str, ...]:
    """Every arm that can run offline on these instances: the LLM arms only where every
    (size, seed) has committed replays."""
    from experiments.e1_llm import recorded_instances

    recorded = recorded_instances()
    if all((n, s) in recorded for n in sizes for s in seeds):
        return ARMS
    return tuple(a for a in ARMS if a not in LLM_ARMS)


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


def _gat_record(result: GATResult, problem: PlanningProblem, dist: np.ndarray) -> dict[str, Any]:
    order = _order(result.sequence, problem)
    return {
        "order": order,
        "length_m": _closed_length(dist, order),
        "generator_calls": result.generator_calls,
        "converged": result.converged,
        "L_approx": result.L_approx,
        "L_0": result.L_0,
        "history": [r.to_json() for r in result.history],
    }


def _baseline_record(
    base: Any, problem: PlanningProblem, dist: np.ndarray, calls: int
) -> dict[str, Any]:
    order = _order(base.sequence, problem)
    return {
        "order": order,
        "length_m": _closed_length(dist, order),
        "generator_calls": calls,
        "L_0": base.L_0,
        "history": [
            {"call": k + 1, "L_nn": length, "logic_violations": v}
            for k, (length, v) in enumerate(
                zip(base.lengths_m, base.violations_per_call, strict=True)
            )
        ],
    }


def reference_length_m(dist: np.ndarray, seed: int) -> float:
    """The best closed tour [m] :func:`planners.spatial.solve_tour` finds on ``dist`` with the
    long reference budget (:data:`REFERENCE_KICKS_PER_NODE` kicks per node). No wall-clock cap:
    the kick budget alone ends the search, so the reference is the same on any machine."""
    _, length = solve_tour(
        dist,
        start=0,
        closed=True,
        seed=seed,
        config=LocalSearchConfig(kicks_per_node=REFERENCE_KICKS_PER_NODE, kick_growth_n=None),
    )
    return float(length)


def run_instance(
    n_waypoints: int,
    seed: int,
    *,
    k_max: int | None = None,
    arms: Sequence[str] = ("gat_nn", "nn_only"),
    record_llm: bool = False,
    llm_replays: Path | None = None,
    llm_threads: int | None = None,
) -> list[dict[str, Any]]:
    """Run ``arms`` on one instance; returns their records in :data:`ARMS` order.

    ``nn_only`` and ``random`` take their call count from a ``gat_nn`` run and ``llm_only`` from a
    ``gat_llm`` run, made (and not recorded) when that arm is not asked for.
    """
    waypoints, exact = patrol_instance(n_waypoints, seed)
    # The record stores the matrix to 0.1 mm; every length is computed on what is stored.
    dist = np.round(exact, 4)
    problem = _problem(waypoints, dist)
    config = GATConfig(seed=seed) if k_max is None else GATConfig(seed=seed, k_max=k_max)
    ref_len = reference_length_m(dist, seed)
    common = {
        "waypoints": n_waypoints,
        "seed": seed,
        "waypoints_xy": np.round(waypoints, 4).tolist(),
        "distance_matrix": dist.tolist(),
        "reference_length_m": ref_len,
    }
    out: dict[str, dict[str, Any]] = {}

    def timed(arm: str, fn: Any) -> Any:
        t0 = time.perf_counter()
        result = fn()
        out[arm] = {"wall_s": time.perf_counter() - t0}
        return result

    want = set(arms)
    if want & set(K_MAX_ARMS):
        gat = timed("gat_nn", lambda: run_gat(problem, NNGenerator.pretrained(), config))
        out["gat_nn"].update(_gat_record(gat, problem, dist))
        calls = gat.generator_calls
        if "nn_only" in want:
            base = timed(
                "nn_only",
                lambda: run_generator_only(problem, NNGenerator.pretrained(), calls, seed=seed),
            )
            out["nn_only"].update(_baseline_record(base, problem, dist, calls))
        if "random" in want:
            rnd = timed("random", lambda: _best_random(problem, calls, seed))
            out["random"].update(
                {"order": rnd, "length_m": _closed_length(dist, rnd), "generator_calls": calls}
            )
    for arm in set(K_MAX_ARMS) & want:
        out[arm]["k_max"] = config.k_max
    if "am_only" in want:
        am = timed("am_only", lambda: _am_only(problem, seed))
        out["am_only"].update({"order": am, "length_m": _closed_length(dist, am)})
    if want & set(LLM_ARMS):
        from experiments.e1_llm import LLM_K_MAX, REPLAY_DIR, LLMArms

        llm = LLMArms(record=record_llm, folder=llm_replays or REPLAY_DIR, threads=llm_threads)
        llm.check(n_waypoints, seed)
        llm_config = GATConfig(seed=seed, k_max=LLM_K_MAX)
        gen = llm.generator(n_waypoints)
        gat_llm = timed("gat_llm", lambda: run_gat(problem, gen, llm_config))
        out["gat_llm"].update(_gat_record(gat_llm, problem, dist))
        out["gat_llm"]["llm_latency_s"] = gen.total_latency_s
        calls = gat_llm.generator_calls
        only = llm.generator(n_waypoints)
        base = timed("llm_only", lambda: run_generator_only(problem, only, calls, seed=seed))
        out["llm_only"].update(_baseline_record(base, problem, dist, calls))
        out["llm_only"]["llm_latency_s"] = only.total_latency_s
        for arm in LLM_ARMS:
            out[arm].update(
                {"model": llm.model, "weights_sha256": llm.weights_sha256, "k_max": LLM_K_MAX}
            )
        llm.done(n_waypoints, seed, {arm: out[arm]["length_m"] for arm in LLM_ARMS})
    return [{**common, "arm": arm, **out[arm]} for arm in ARMS if arm in want]


def _best_random(problem: PlanningProblem, n: int, seed: int) -> list[int]:
    """The shortest of ``n`` random permutations (GAT's S_0 stream, S_0 first)."""
    rng = np.random.default_rng(seed)
    best: list[int] = []
    best_len = math.inf
    for _ in range(n):
        seq = random_permutation_sequence(problem, rng)
        length = sequence_path_length_m(seq, problem)
        if length < best_len:
            best, best_len = _order(seq, problem), length
    return best


def _am_only(problem: PlanningProblem, seed: int) -> list[int]:
    """The AM on GAT's random start S_0, no generator (one evaluation, as at GAT's K = 1)."""
    s0 = random_permutation_sequence(problem, np.random.default_rng(seed))
    result = AnalyticalModel(problem, GATConfig(seed=seed).am).evaluate(s0, seed=0)
    return _order(result.sequence, problem)


def _arm_of(record: Mapping[str, Any]) -> str:
    if "arm" in record:
        return str(record["arm"])
    return _LEGACY_METHODS.get(str(record.get("method")), str(record.get("method")))


def _key(record: Mapping[str, Any]) -> tuple[int, int, str]:
    return (int(record["waypoints"]), int(record["seed"]), _arm_of(record))


def _run_cell(n: int, seed: int, arms: tuple[str, ...], **kwargs: Any) -> list[dict[str, Any]]:
    """One E1 cell: the arms ``arms`` of instance (n, seed) (top-level, so that it pickles)."""
    return run_instance(n, seed, arms=arms, **kwargs)


def run_suite(
    sizes: Sequence[int],
    seeds: Sequence[int],
    out_dir: str | Path,
    *,
    workers: int = 1,
    k_max: int | None = None,
    progress: bool = True,
    arms: Sequence[str] | None = None,
    record_llm: bool = False,
    llm_replays: Path | None = None,
    dask: str | None = None,
    llm_threads: int | None = None,
) -> Path:
    """Run every (size, seed, arm) not yet in ``out_dir/e1.jsonl``; returns the file's path.

    The arms of an instance are appended together (one write), after the instance finishes. A
    record lost to a kill (a torn last line) is redone: an instance runs again for the arms that
    lack a record, and only those are appended (the runs are seeded, so a redone record equals
    the lost one, wall-clock fields aside). The instances run inline, in a local process pool
    (``workers``) or on a Dask cluster (``dask``), through :func:`experiments.parallel.cell_map`;
    this process alone writes the file, so every way gives the same records.

    Raises:
        InvalidArgumentError: empty sizes or seeds, a size below 3 or above
            :func:`gat_sim.patrol.max_patrol_waypoints`, a bad seed, worker count, Dask address,
            arm or K_max, an unrecorded LLM instance, an LLM setting for arms that hold no LLM
            arm (before anything runs).

    Args:
        arms: Arms to run (:data:`ARMS`); None for :func:`default_arms` per instance (the LLM
            arms on the instances with committed replays, the others everywhere).
        record_llm: Record the LLM arms with the local model instead of replaying them.
        llm_replays: The LLM replay folder (default :data:`experiments.e1_llm.REPLAY_DIR`).
        dask: ``local:N`` or a Dask scheduler address (:mod:`experiments.parallel`).
        llm_threads: CPU threads of the local model when recording (None: llama.cpp's choice).
    """
    from gat_sim.patrol import max_patrol_waypoints

    if not sizes or not seeds:
        raise InvalidArgumentError("E1 needs at least one waypoint count and one seed")
    for n in sizes:
        if isinstance(n, bool) or not isinstance(n, int) or n < 3:
            raise InvalidArgumentError(f"waypoint counts must be integers >= 3, got {n!r}")
        limit = max_patrol_waypoints()
        if limit is not None and n > limit:
            raise InvalidArgumentError(
                f"waypoint count {n} exceeds {limit}, the most the sampler can place "
                "in the venue's public area (random packing at 0.30 m spacing)"
            )
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidArgumentError(f"--workers must be an integer >= 1, got {workers!r}")
    if dask is not None:
        check_dask_address(dask)
    for s in seeds:
        if not isinstance(s, int) or s < 0:
            raise InvalidArgumentError(f"seeds must be non-negative integers, got {s!r}")
    if k_max is not None:
        GATConfig(k_max=k_max)  # refuse a bad K_max before any run starts
    chosen = None if arms is None else tuple(dict.fromkeys(arms))
    bad = [a for a in chosen or () if a not in ARMS]
    if bad or chosen == ():
        raise InvalidArgumentError(f"unknown E1 arms {bad or '(none)'}; valid: {', '.join(ARMS)}")

    llm_flags = [
        flag
        for flag, value in (
            ("--record-llm", record_llm or None),
            ("--llm-replays", llm_replays),
            ("--llm-threads", llm_threads),
        )
        if value is not None
    ]
    if llm_flags and chosen is not None and not set(chosen) & set(LLM_ARMS):
        raise InvalidArgumentError(
            f"{', '.join(llm_flags)} {'is' if len(llm_flags) == 1 else 'are'} for the LLM arms "
            f"({', '.join(LLM_ARMS)}), and --arms has none of them"
        )

    def arms_of(n: int, s: int) -> tuple[str, ...]:
        # No --arms: every arm that runs offline on this instance (LLM arms where recorded).
        return default_arms([n], [s]) if chosen is None else chosen

    if chosen is not None and set(chosen) & set(LLM_ARMS):
        from experiments.e1_llm import REPLAY_DIR, LLMArms

        if not record_llm:  # refuse an unrecorded instance before any run starts
            check = LLMArms(folder=llm_replays or REPLAY_DIR)
            for n in sizes:
                for s in seeds:
                    check.check(n, s)
    if record_llm and (workers > 1 or dask is not None):
        raise InvalidArgumentError("--record-llm runs one local model: use --workers 1, no --dask")
    out = output_dir(out_dir)
    effective_k_max = GATConfig().k_max if k_max is None else k_max

    def settings(record: Mapping[str, Any]) -> dict[str, Any]:
        # What this invocation would record for the run: K_max, of the runs it asks for.
        n, s, arm = _key(record)
        asked = n in sizes and s in seeds and arm in arms_of(n, s)
        return {"k_max": effective_k_max} if asked and arm in K_MAX_ARMS else {}

    results = ResultsLog(out / "e1.jsonl", _key, settings=settings)
    done = results.done()
    todo = [
        (n, s, left)
        for n in sizes
        for s in seeds
        if (left := tuple(a for a in arms_of(n, s) if (n, s, a) not in done))
    ]
    if done:
        log.info("resuming: %d run(s) done, %d instance(s) to run", len(done), len(todo))
    kwargs: dict[str, Any] = {
        "k_max": k_max,
        "record_llm": record_llm,
        "llm_replays": llm_replays,
        "llm_threads": llm_threads,
    }
    bar = _progress(len(todo), progress)

    def append_instance(cell: tuple[int, int, tuple[str, ...]], records: list[dict]) -> None:
        results.append_many([r for r in records if _key(r) not in done])
        done.update(_key(r) for r in records)
        bar.update(1)

    cells = [(n, s, left) for n, s, left in todo]
    cell_map(_run_cell, cells, append_instance, workers=workers, dask=dask, **kwargs)
    bar.close()
    return results.path


def _progress(total: int, enabled: bool) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, desc="E1 instances", unit="inst", disable=not enabled)


def _stats(values: Sequence[float]) -> tuple[float, float]:
    arr = np.asarray(values, dtype=float)
    return float(arr.mean()), float(arr.std(ddof=1)) if len(arr) > 1 else 0.0


def _ratio_to(arm: str) -> str | None:
    """The GAT arm an arm is compared with (the paper's LLM only / GAT ratio)."""
    return {
        "llm_only": "gat_llm",
        "nn_only": "gat_nn",
        "random": "gat_nn",
        "am_only": "gat_nn",
    }.get(arm)


def write_summary(jsonl: str | Path, out_dir: str | Path) -> tuple[Path, Path]:
    """Write ``e1.md`` (table of every arm) and ``fig4.png`` (convergence) from a suite's records."""
    out = Path(out_dir)
    records = list(ResultsLog(jsonl, _key).records())
    if not records:
        raise InvalidArgumentError(f"{jsonl} holds no E1 records")
    by: dict[tuple[int, str], list[dict[str, Any]]] = defaultdict(list)
    for r in records:
        by[(int(r["waypoints"]), _arm_of(r))].append(r)
    sizes = sorted({n for n, _ in by})
    lines = [
        "| waypoints | arm | seeds | path length mean ± sd [m] | min-max [m] | / GAT | "
        "/ reference | paper [m] | paper / GAT |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    models: set[str] = set()
    for n in sizes:
        length_of = {
            arm: {int(r["seed"]): float(r["length_m"]) for r in by[(n, arm)]}
            for arm in ARMS
            if by.get((n, arm))
        }
        paper = PAPER_LENGTHS_M.get(n, {})
        for arm in ARMS:
            rs = sorted(by.get((n, arm), []), key=lambda r: r["seed"])
            if not rs:
                continue
            models.update(str(r["model"]) for r in rs if r.get("model"))
            lengths = [r["length_m"] for r in rs]
            mean, sd = _stats(lengths)
            ref = np.mean([r["length_m"] / r["reference_length_m"] for r in rs])
            base = _ratio_to(arm)
            # Over the seeds both arms ran, so an unfinished arm is compared like with like.
            common = sorted(set(length_of[arm]) & set(length_of.get(base or "", {})))
            ratio = (
                f"{sum(length_of[arm][s] for s in common) / sum(length_of[str(base)][s] for s in common):.3f}"
                if common
                else ""
            )
            paper_s = f"{paper[arm]:.2f}" if arm in paper else "-"
            paper_ratio = (
                f"{paper['llm_only'] / paper['gat_llm']:.2f}" if arm == "llm_only" and paper else ""
            )
            lines.append(
                f"| {n} | {arm} | {len(rs)} | {mean:.2f} ± {sd:.2f} | "
                f"{min(lengths):.2f}-{max(lengths):.2f} | {ratio} | {ref:.3f} | {paper_s} | "
                f"{paper_ratio} |"
            )
    table = "\n".join(lines)
    model_note = (
        f" The LLM arms ran {', '.join(sorted(models))} (weights' SHA-256 in every record)."
        if models
        else ""
    )
    md = out / "e1.md"
    write_atomic(
        md,
        "# E1: patrol waypoint orderings, every arm\n\n"
        + table
        + "\n\n`/ GAT` is the arm's mean length over that of GAT with the same generator, on the "
        "seeds both ran "
        "(`llm_only / gat_llm` is the paper's LLM only / GAT ratio; `random` and `am_only` are "
        "compared with `gat_nn`). `/ reference` is the mean ratio of each run's length to the "
        "best tour `planners.spatial.solve_tour` finds with a long budget on the same instance. "
        "The paper ran GPT-4 in both of its arms (`paper` column, Sec. III-C 1); its venue and "
        "waypoints are not published, so its lengths are for scale and its ratios are the "
        "comparable figure." + model_note + "\n",
    )
    fig = out / "fig4.png"
    _plot_convergence(by, sizes, fig)
    return md, fig


#: Fig. 4's style per arm: colour, and whether it is drawn as best-so-far per call.
_GAT_STYLE = {
    "gat_nn": ("tab:blue", "tab:orange", "NN"),
    "gat_llm": ("tab:green", "tab:red", "LLM"),
}
_ONLY_STYLE = {"nn_only": "tab:gray", "llm_only": "tab:purple"}
_FLAT_STYLE = {"random": ("tab:brown", ":"), "am_only": ("black", "-.")}


def _plot_convergence(
    by: Mapping[tuple[int, str], list[dict[str, Any]]], sizes: Sequence[int], path: Path
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, len(sizes), figsize=(6.0 * len(sizes), 8), squeeze=False)
    for col, n in enumerate(sizes):
        ax, ax_loss = axes[0, col], axes[1, col]
        k_end = 1
        for arm, (c_am, c_gen, gen) in _GAT_STYLE.items():
            for i, r in enumerate(sorted(by.get((n, arm), []), key=lambda r: r["seed"])):
                k = [h["k"] for h in r["history"]]
                k_end = max(k_end, *k)
                # K = 0 is S_0, the random permutation every arm starts from (Algorithm 1, line 4).
                ax.plot(
                    [0, *k],
                    [r["L_0"]] + [h["L_am"] for h in r["history"]],
                    color=c_am,
                    alpha=0.8,
                    label=f"{arm}: AM" if i == 0 else None,
                )
                ax.plot(
                    k,
                    [h["L_nn"] for h in r["history"]],
                    color=c_gen,
                    alpha=0.8,
                    label=f"{arm}: {gen}" if i == 0 else None,
                )
                if arm == "gat_nn":
                    losses = [h["nn_loss"] for h in r["history"]]
                    ax_loss.plot(
                        k, [np.nan if v is None else v for v in losses], color=c_gen, alpha=0.8
                    )
        for arm, color in _ONLY_STYLE.items():
            for i, r in enumerate(sorted(by.get((n, arm), []), key=lambda r: r["seed"])):
                calls = [0] + [h["call"] for h in r["history"]]
                best = np.minimum.accumulate([r["L_0"]] + [h["L_nn"] for h in r["history"]])
                ax.plot(
                    calls,
                    best,
                    color=color,
                    linestyle="--",
                    alpha=0.8,
                    label=f"{arm} (best so far)" if i == 0 else None,
                )
        for arm, (color, style) in _FLAT_STYLE.items():
            rs = by.get((n, arm), [])
            if rs:
                ax.hlines(
                    float(np.mean([r["length_m"] for r in rs])),
                    0,
                    k_end,
                    colors=color,
                    linestyles=style,
                    label=f"{arm} (mean over seeds)",
                )
        ax.set_title(f"{n} waypoints")
        ax.set_xlabel("iteration K / generator call")
        ax.set_ylabel("path length [m] (log scale)")
        ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
        ax_loss.set_xlabel("iteration K")
        ax_loss.set_ylabel("gat_nn: NN imitation loss on S_am")
        ax_loss.grid(alpha=0.3)
    fig.suptitle("E1 convergence, every arm (cf. the paper's Fig. 4)")
    fig.tight_layout()
    write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)

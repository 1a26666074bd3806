"""LLM grounding measured against the grammar on the project's instruction set.

For every instruction of ``experiments/data/e2_instructions.json`` on every scene seed, the
grammar (:func:`planners.interaction.ground_instruction`) and the LLM
(:func:`planners.grounding.llm.ground_with_llm`) ground it on the same known objects (the prior
map of ``gat-sim scene --seed S``). A record says whether the two name the same surface set and
the same budget, and whether the LLM's reply was rejected (and the grammar used instead).

The replies are recorded once with the local model and committed in :data:`REPLAY_DIR`
(``experiments/data/llm_replays/grounding``, with ``manifest.json``: model, weights' SHA-256,
seeds), so ``gat-sim grounding`` replays offline, with neither ``llama_cpp`` nor the weights.
Recording (``llm-local`` extra)::

    OMP_WAIT_POLICY=PASSIVE gat-sim grounding --record-llm --llm-threads 1 --out out/ground
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from experiments.llm_replays import REPLAYS_ROOT, open_model, read_manifest, write_manifest
from experiments.results import output_dir, write_atomic, write_json_atomic
from gat_sim.errors import InvalidArgumentError

__all__ = ["DEFAULT_SEEDS", "REPLAY_DIR", "evaluate", "write_summary"]

#: The committed replies.
REPLAY_DIR = REPLAYS_ROOT / "grounding"
#: Scene seeds of the measurement.
DEFAULT_SEEDS = (0,)


def _grounder(folder: Path, record: bool, threads: int | None) -> Any:
    from planners.grounding.llm import LLMGrounder

    identity, local = open_model(
        folder, record=record, threads=threads, record_command="gat-sim grounding --record-llm"
    )
    return LLMGrounder(folder, identity.model, identity.weights_sha256, local)


def _scene_inputs(seed: int) -> tuple[list[Any], dict[str, list[tuple[float, float]]], Any]:
    """The grounding objects, landmarks and room box of scene ``seed``'s prior map
    (:func:`experiments.problems.grounding_inputs`)."""
    from experiments.problems import grounding_inputs
    from gat_sim.knowledge import knowledge_from_prior
    from gat_sim.scene import sample_scene

    view = knowledge_from_prior(sample_scene(seed), "with_prior")
    return grounding_inputs([k.instance for k in view.objects], view.room)


def evaluate(
    seeds: Sequence[int] = DEFAULT_SEEDS,
    *,
    record: bool = False,
    folder: Path = REPLAY_DIR,
    threads: int | None = None,
) -> list[dict[str, Any]]:
    """One record per (seed, instruction): both groundings and how they compare.

    Raises:
        InvalidArgumentError: no seeds, a negative seed, no replays (replay), other weights
            (record).
        LLMCacheMissError: a replay of a request that was never recorded.
    """
    from experiments.instructions import load_instructions
    from planners.grounding.llm import ground_with_llm
    from planners.interaction import ground_instruction

    if not seeds:
        raise InvalidArgumentError("grounding needs at least one scene seed")
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise InvalidArgumentError(f"seeds must be non-negative integers, got {s!r}")
    folder = Path(folder)
    grounder = _grounder(folder, record, threads)
    records: list[dict[str, Any]] = []
    for seed in seeds:
        objects, landmarks, room_xy = _scene_inputs(seed)
        for ins in load_instructions():
            grammar = ground_instruction(ins.text, objects, landmarks=landmarks, room_xy=room_xy)
            entry = grounder.reply(ins.text, objects, landmarks)  # recorded here when recording
            llm, rejection = ground_with_llm(
                ins.text, objects, grounder, landmarks=landmarks, room_xy=room_xy
            )
            llm_set = set(llm.surface_ids) if rejection is None else set()
            records.append(
                {
                    "seed": seed,
                    "id": ins.id,
                    "text": ins.text,
                    "grammar_surfaces": sorted(grammar.surface_ids),
                    "grammar_budget_s": grammar.time_budget_s,
                    "llm_surfaces": sorted(llm_set),
                    "llm_budget_s": llm.time_budget_s if rejection is None else None,
                    "llm_rejected": None if rejection is None else str(rejection),
                    "same_surfaces": rejection is None and llm_set == set(grammar.surface_ids),
                    "same_budget": rejection is None and llm.time_budget_s == grammar.time_budget_s,
                    "reply": entry.content,
                    "latency_s": entry.latency_s,
                    "model": grounder.model,
                    "weights_sha256": grounder.weights_sha256,
                }
            )
    if record:
        manifest = read_manifest(folder) or {
            "model": grounder.model,
            "weights_sha256": grounder.weights_sha256,
            "seeds": [],
        }
        manifest["seeds"] = sorted(set(manifest["seeds"]) | set(seeds))
        write_manifest(folder, manifest)
    return records


def write_summary(records: Sequence[dict[str, Any]], out_dir: str | Path) -> Path:
    """Write ``ground_eval.json`` (the records) and ``ground_eval.md`` (per instruction, and the
    totals); returns the ``.md``."""
    if not records:
        raise InvalidArgumentError("no grounding records to summarise")
    out = output_dir(out_dir)
    write_json_atomic(out / "ground_eval.json", list(records), indent=1)
    lines = [
        "| seed | id | instruction | grammar surfaces | LLM surfaces | same set | same budget "
        "| LLM reply rejected |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in records:
        both = set(r["grammar_surfaces"]) & set(r["llm_surfaces"])
        rejected = r["llm_rejected"] or ""
        lines.append(
            f"| {r['seed']} | {r['id']} | {r['text']} | {len(r['grammar_surfaces'])} | "
            f"{len(r['llm_surfaces'])} ({len(both)} shared) | "
            f"{'yes' if r['same_surfaces'] else 'no'} | {'yes' if r['same_budget'] else 'no'} | "
            f"{rejected[:80]} |"
        )
    n = len(records)
    same = sum(r["same_surfaces"] for r in records)
    budget = sum(r["same_budget"] for r in records)
    rejected_n = sum(r["llm_rejected"] is not None for r in records)
    models = sorted({r["model"] for r in records})
    md = out / "ground_eval.md"
    write_atomic(
        md,
        "# LLM grounding against the grammar (E2 instruction set)\n\n"
        + "\n".join(lines)
        + f"\n\nSame surface set: {same} of {n}; same budget: {budget} of {n}; replies rejected "
        f"(grammar used): {rejected_n} of {n}. Model: {', '.join(models)}, temperature 0, "
        "schema-constrained JSON (`planners/grounding/llm.py`).\n",
    )
    return md

"""Size of the LLM generator's prompts for the paper's E1 patrols (51, 125 waypoints) and a
disinfection scene, so a local model's context (``--n_ctx``) can be chosen.

Prints characters per prompt (system + user, with S_c and two in-context corrections) and a token
estimate at 3.5 characters per token (a rough figure for English-and-number text with BPE
tokenizers; no tokenizer is bundled, so measure with your model's own for exact numbers).

    python benchmarks/bench_llm_prompt.py
"""

from __future__ import annotations

import argparse

import numpy as np

from gat_sim.tasks import Op, Subtask
from planners.generators.llm_prompt import (
    PromptFeedback,
    PromptScene,
    SceneTarget,
    compact_sequence,
    system_prompt,
    user_prompt,
)

CHARS_PER_TOKEN = 3.5  # rough BPE figure, see the module docstring


def _patrol(n: int, rng: np.random.Generator) -> tuple[PromptScene, list[Subtask]]:
    pts = rng.uniform(0.0, 40.0, (n + 1, 2))
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    targets = tuple(SceneTarget(f"wp_{i:03d}", (p[0], p[1])) for i, p in enumerate(pts[1:]))
    order = rng.permutation(n)
    best = [Subtask(Op.NAVIGATE, target=targets[i].id) for i in order]
    return PromptScene((pts[0, 0], pts[0, 1]), targets, d, closed=True), best


def _disinfection(n: int, rng: np.random.Generator) -> tuple[PromptScene, list[Subtask]]:
    pts = rng.uniform(0.0, 12.0, (n + 1, 2))
    d = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    parts = ("seat", "back", "armrest_left", "armrest_right")
    targets = tuple(
        SceneTarget(
            f"chair_{i:02d}",
            (p[0], p[1]),
            tuple((f"chair_{i:02d}/{part}", 10.0 + i) for part in parts),
            known=bool(i % 3),
        )
        for i, p in enumerate(pts[1:])
    )
    best: list[Subtask] = []
    for t in targets:
        best.append(Subtask(Op.NAVIGATE, target=t.id))
        if not t.known:
            best.append(Subtask(Op.PERCEIVE, target=t.id))
        best.append(Subtask(Op.UVC_ON))
        best += [Subtask(Op.DISINFECT, target=s, dwell_s=dw) for s, dw in t.surfaces]
        best.append(Subtask(Op.UVC_OFF))
    return PromptScene((pts[0, 0], pts[0, 1]), targets, d), best


def main(argv: list[str] | None = None) -> int:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args(argv)  # --help
    rng = np.random.default_rng(0)
    cases = [
        ("patrol 51 waypoints", *_patrol(51, rng)),
        ("patrol 125 waypoints", *_patrol(125, rng)),
        ("disinfection 12 objects x 4 surfaces", *_disinfection(12, rng)),
        ("disinfection 30 objects x 4 surfaces", *_disinfection(30, rng)),
    ]
    print(f"{'case':40s} {'system':>8s} {'user':>8s} {'total':>8s} {'~tokens':>8s}")
    for name, scene, best in cases:
        examples = [(compact_sequence(best[::-1]), compact_sequence(best))] * 2
        feedback = PromptFeedback(
            iteration=3, proposal_length_m=250.0, violations={"known_target": 1}
        )
        sys_text = system_prompt(scene)
        user = user_prompt(
            scene, best_sequence=best, best_length_m=200.0, feedback=feedback, examples=examples
        )
        total = len(sys_text) + len(user)
        print(
            f"{name:40s} {len(sys_text):8d} {len(user):8d} {total:8d} {total / CHARS_PER_TOKEN:8.0f}"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

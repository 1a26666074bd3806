"""Committed recordings of a real local model: the folder, its manifest and the model's identity.

Every suite that runs the LLM (E1's LLM arms, E2's ``--generator llm``, the grounding
measurement) records once with the local model (the ``llm-local`` extra, ``docs/llm.md``) into
a folder of :mod:`planners.generators.llm_cache` entries plus ``manifest.json``, and replays from
it offline with neither ``llama_cpp`` nor the weights. The manifest names the model and the
SHA-256 of its weights (both are part of every request's cache key, so a replay must know them
without the weights) and whatever the suite records beside (settings, what was recorded, the
results a replay must reproduce).

:func:`open_model` is the one way a suite gets that identity: from the local model when
recording (refusing to mix two models' weights in one folder), from the manifest when replaying
(refusing a folder that was never recorded, with the command that records it).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from experiments.results import write_atomic
from gat_sim.errors import InvalidArgumentError

__all__ = [
    "LLM_K_MAX",
    "MANIFEST",
    "REPLAYS_ROOT",
    "ModelIdentity",
    "open_model",
    "read_manifest",
    "write_manifest",
]

#: K_max of GAT with a recorded LLM generator, in every suite (so at most 1 + LLM_K_MAX generator
#: calls per GAT run): a call of the local model costs 10-60 s on one core, and GAT with the NN
#: reaches its result within K = 1 on E1's sizes and within 1-8 calls on every E2 trial of
#: ``docs/e2``, so later iterations could change only the LLM's own proposals.
LLM_K_MAX = 3
#: The manifest's file name in a replay folder.
MANIFEST = "manifest.json"
#: Where the committed replay folders live (``e1``, ``e2``, ``grounding``).
REPLAYS_ROOT = Path(__file__).resolve().parent / "data" / "llm_replays"


@dataclass(frozen=True)
class ModelIdentity:
    """The model a recording was made with: its name and the SHA-256 of its weights."""

    model: str
    weights_sha256: str


def read_manifest(folder: str | Path) -> dict[str, Any] | None:
    """The manifest of ``folder``, None when there is none."""
    path = Path(folder) / MANIFEST
    if not path.is_file():
        return None
    data: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    return data


def write_manifest(folder: str | Path, manifest: dict[str, Any]) -> Path:
    """Write ``folder``'s manifest atomically, keys sorted (the folder is made if missing)."""
    Path(folder).mkdir(parents=True, exist_ok=True)
    text = json.dumps(manifest, indent=1, sort_keys=True, allow_nan=False) + "\n"
    return write_atomic(Path(folder) / MANIFEST, text)


def open_model(
    folder: str | Path, *, record: bool, threads: int | None, record_command: str
) -> tuple[ModelIdentity, Any]:
    """The model identity of a replay folder, and the local model when recording.

    Args:
        folder: The replay folder.
        record: Load the local model (:class:`planners.generators.llm_local.LocalLlama`) to
            record with; False replays.
        threads: CPU threads of the local model (None: llama.cpp's choice).
        record_command: The command that records this folder, quoted in the error of a replay
            from a folder without a manifest.

    Returns:
        ``(identity, local)``: ``local`` is the loaded model when recording, else None.

    Raises:
        InvalidArgumentError: replaying a folder without a manifest, or recording into a folder
            recorded with other weights.
        LLMDependencyError: recording without ``llama_cpp`` or the weights.
    """
    folder = Path(folder)
    manifest = read_manifest(folder)
    if record:
        from planners.generators.llm_local import LocalLlama

        local = LocalLlama(threads=threads)
        if manifest is not None and manifest["weights_sha256"] != local.weights_sha256:
            raise InvalidArgumentError(
                f"{folder} was recorded with weights {manifest['weights_sha256']}, the local "
                f"model has {local.weights_sha256}: record into another --llm-replays"
            )
        return ModelIdentity(local.model_name, local.weights_sha256), local
    if manifest is None:
        raise InvalidArgumentError(
            f"no LLM replays in {folder} (no {MANIFEST}); record them with "
            f"`{record_command}` (llm-local extra, docs/llm.md)"
        )
    return ModelIdentity(str(manifest["model"]), str(manifest["weights_sha256"])), None

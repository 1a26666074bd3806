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
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from experiments.results import write_atomic
from gat_sim.errors import InvalidArgumentError

__all__ = [
    "LLM_K_MAX",
    "MANIFEST",
    "MANIFEST_KEYS",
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


#: The keys every manifest has, each a non-empty string: the model's identity (the fields of
#: :class:`ModelIdentity`), part of every request's cache key.
MANIFEST_KEYS = tuple(f.name for f in fields(ModelIdentity))


def read_manifest(folder: str | Path) -> dict[str, Any] | None:
    """The manifest of ``folder``, None when there is none.

    Raises:
        InvalidArgumentError: the manifest cannot be read, is not UTF-8 JSON, is not a JSON
            object, or lacks one of :data:`MANIFEST_KEYS` (or has one that is not a string);
            the message names the file.
    """
    path = Path(folder) / MANIFEST
    if not path.is_file():
        return None
    try:
        data = json.loads(path.read_bytes().decode("utf-8"))
    except OSError as err:
        raise InvalidArgumentError(f"cannot read {path}: {err.strerror or err}") from None
    except UnicodeDecodeError as err:
        raise InvalidArgumentError(f"{path}: not UTF-8 text (byte {err.start})") from None
    except (json.JSONDecodeError, RecursionError) as err:
        raise InvalidArgumentError(f"{path}: not valid JSON: {err}") from None
    needs = ", ".join(repr(k) for k in MANIFEST_KEYS)
    if not isinstance(data, dict):
        raise InvalidArgumentError(
            f"{path}: a manifest is a JSON object with keys {needs}, got {type(data).__name__}"
        )
    for key in MANIFEST_KEYS:
        if key not in data:
            raise InvalidArgumentError(f"{path}: missing key {key!r}; a manifest needs {needs}")
        if not isinstance(data[key], str) or not data[key]:
            raise InvalidArgumentError(
                f"{path}: {key!r} must be a non-empty string, got {data[key]!r}"
            )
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
        InvalidArgumentError: replaying a folder without a manifest, a malformed manifest
            (:func:`read_manifest`), or recording into a folder recorded with other weights.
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
    return ModelIdentity(**{key: manifest[key] for key in MANIFEST_KEYS}), None

"""The LLM generator of E2: a real local model, recorded once, replayed offline.

``gat-sim e2 --generator llm`` gives every method that has a generator an
:class:`planners.generators.llm.LLMGenerator`, from one of three sources (:data:`LLM_SOURCES`):

- ``replay`` (the default): the committed recording in :data:`REPLAY_DIR`
  (``experiments/data/llm_replays/e2``), offline, with neither ``llama_cpp`` nor the weights,
  bit-identical to the recorded run. Only the trials the manifest lists can be replayed; any
  other is refused before the suite starts, with the command that records it.
- ``record``: the local model (:class:`planners.generators.llm_local.LocalLlama`, the
  ``llm-local`` extra) answers and every call is stored; the manifest gains the trial and the
  figures a replay must reproduce (``tests/test_e2_llm.py`` replays them).
- ``env``: :meth:`planners.generators.llm.LLMConfig.from_env`, any endpoint
  (``GAT_SIM_LLM_*``, ``docs/llm.md``), with whatever cache mode the environment names.

Settings (:data:`LLM_SETTINGS`, recorded in the manifest): SmolLM2-135M-Instruct at the
generator's default temperature 0.7, one in-context correction example, and GAT's K_max capped
at :data:`experiments.llm_replays.LLM_K_MAX` (as in E1: a call costs 10-60 s on one core, and GAT with
the NN converged within 1-8 calls on every E2 trial of ``docs/e2``). Recording (once)::

    OMP_WAIT_POLICY=PASSIVE gat-sim e2 --generator llm --llm-source record --llm-threads 1 \\
        --scenarios with_prior --seeds 0 --methods llm_stat llm_dyn embodiment gat --out out/e2-llm
"""

from __future__ import annotations

from collections.abc import Hashable, Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal, cast, get_args

from experiments.llm_replays import (
    LLM_K_MAX,
    REPLAYS_ROOT,
    ModelIdentity,
    open_model,
    read_manifest,
    write_manifest,
)
from gat_sim.errors import InvalidArgumentError

__all__ = [
    "E2LLM",
    "LLM_SETTINGS",
    "LLM_SOURCES",
    "REPLAY_DIR",
    "LLMSource",
    "recorded_trials",
]

#: Where E2's LLM generator comes from (module docstring).
LLMSource = Literal["replay", "record", "env"]
LLM_SOURCES: tuple[str, ...] = get_args(LLMSource)
#: The committed recording.
REPLAY_DIR = REPLAYS_ROOT / "e2"
#: LLMConfig fields of every recorded E2 request besides model, weights, mode and cache.
LLM_SETTINGS: dict[str, Any] = {"backend": "llama_cpp", "temperature": 0.7, "max_examples": 1}
#: The fields of a record a replay must reproduce exactly (kept in the manifest per trial).
REPLAYED_FIELDS = (
    "success",
    "task_time_min",
    "rule_violation_count",
    "violations_by_rule",
    "surfaces_requested",
    "surfaces_disinfected",
    "generator_calls",
    "replans",
    "subtasks",
)
RECORD_COMMAND = "gat-sim e2 --generator llm --llm-source record --llm-threads 1 ..."

# One local model per process (a worker loads its own; it cannot be pickled).
_LOCAL: dict[int | None, Any] = {}


def _trial_name(key: Hashable) -> str:
    method, scenario, instruction_id, seed = cast(tuple[str, str, str, int], key)
    return f"{method}/{scenario}/{instruction_id}/{int(seed)}"


def recorded_trials(folder: str | Path = REPLAY_DIR) -> dict[str, dict[str, Any]]:
    """The recorded trials of ``folder``, ``"method/scenario/instruction/seed"`` → the
    :data:`REPLAYED_FIELDS` of its record."""
    manifest = read_manifest(folder)
    return {} if manifest is None else dict(manifest.get("trials", {}))


@dataclass(frozen=True)
class E2LLM:
    """How a suite's trials make their LLM generator (picklable: it travels to the workers).

    Build it with :meth:`open`, which checks the source once in the client.
    """

    source: LLMSource = "replay"
    folder: Path = REPLAY_DIR
    threads: int | None = None
    identity: ModelIdentity | None = None

    @classmethod
    def open(
        cls, source: str = "replay", folder: str | Path | None = None, threads: int | None = None
    ) -> E2LLM:
        """Check the source: a replay needs the manifest, a recording the local model, the
        environment's endpoint its settings (read from this process's environment, as each
        trial reads its own: on Dask workers of other machines, theirs must say the same).

        Raises:
            InvalidArgumentError: an unknown source, or a replay folder without a manifest.
            LLMConfigError: ``env`` with settings that name no model or no endpoint.
            LLMDependencyError: recording without ``llama_cpp`` or the weights.
        """
        if source not in LLM_SOURCES:
            raise InvalidArgumentError(
                f"unknown LLM source {source!r}; valid: {', '.join(LLM_SOURCES)}"
            )
        where = Path(folder) if folder is not None else REPLAY_DIR
        if source == "env":
            from planners.generators.llm_config import LLMConfig

            LLMConfig.from_env()  # before any trial: a missing setting is one error, not a cell's
            return cls("env", where, threads, None)
        identity, local = open_model(
            where, record=source == "record", threads=threads, record_command=RECORD_COMMAND
        )
        if local is not None:
            _LOCAL[threads] = local
        return cls(source, where, threads, identity)  # type: ignore[arg-type]

    def unrecorded(self, keys: Iterable[Hashable]) -> list[Hashable]:
        """The trials of ``keys`` a replay cannot give: never recorded, by a method that calls
        the generator (a method that plans by rules needs no recording). Empty for a source
        other than the replay."""
        if self.source != "replay":
            return []
        from planners.methods import method_policy
        from planners.policies import PlanningMode

        recorded = recorded_trials(self.folder)
        return [
            k
            for k in keys
            if _trial_name(k) not in recorded
            and method_policy(cast(tuple[str, ...], k)[0]).planning is not PlanningMode.RULES
        ]

    def check(self, keys: Iterable[Hashable]) -> None:
        """Refuse, before any trial runs, to replay trials that were never recorded."""
        missing = [_trial_name(k) for k in self.unrecorded(keys)]
        if missing:
            recorded = recorded_trials(self.folder)
            shown = ", ".join(missing[:5]) + (
                f" and {len(missing) - 5} more" if len(missing) > 5 else ""
            )
            raise InvalidArgumentError(
                f"{len(missing)} E2 trial(s) with the LLM were never recorded in {self.folder}: "
                f"{shown}; recorded: {len(recorded)} (method/scenario/instruction/seed, listed in "
                f"its manifest.json); record them with `{RECORD_COMMAND}` (docs/llm.md), or run "
                "the recorded ones alone with --recorded-only"
            )

    def recorded_only(self, keys: Iterable[Hashable]) -> list[Hashable]:
        """Of ``keys`` (method, scenario, instruction, seed), the trials whose scenario,
        instruction and seed every method of ``keys`` has recorded (or needs no recording for),
        so the methods stay paired on the same trials.

        Raises:
            InvalidArgumentError: the source is not the replay, or no trial is left.
        """
        if self.source != "replay":
            raise InvalidArgumentError(
                f"--recorded-only selects from the replay's manifest; the source is {self.source}"
            )
        keys = list(keys)
        missing = {cast(tuple[Any, ...], k)[1:] for k in self.unrecorded(keys)}
        kept = [k for k in keys if cast(tuple[Any, ...], k)[1:] not in missing]
        if not kept:
            raise InvalidArgumentError(
                f"none of the {len(keys)} E2 trial(s) asked for is recorded for every method in "
                f"{self.folder} ({len(recorded_trials(self.folder))} recorded, listed in its "
                "manifest.json)"
            )
        return kept

    @property
    def model(self) -> str:
        """The model's name, as a trial's record names it."""
        if self.identity is not None:
            return self.identity.model
        from planners.generators.llm_config import LLMConfig

        return LLMConfig.from_env().model

    def generator(self) -> Any:
        """A fresh generator for one trial (no in-context examples)."""
        from planners.generators.llm import CacheMode, LLMConfig, LLMGenerator

        if self.source == "env":
            return LLMGenerator(LLMConfig.from_env())
        assert self.identity is not None  # set by open() for replay and record
        local = None
        if self.source == "record":
            local = _LOCAL.get(self.threads)
            if local is None:
                from planners.generators.llm_local import LocalLlama

                local = _LOCAL[self.threads] = LocalLlama(threads=self.threads)
        config = LLMConfig(
            model=self.identity.model,
            weights_sha256=self.identity.weights_sha256,
            mode=CacheMode.RECORD if self.source == "record" else CacheMode.REPLAY,
            cache_dir=self.folder,
            **LLM_SETTINGS,
        )
        return LLMGenerator(config, transport=local)

    def done(self, key: Hashable, record: Mapping[str, Any]) -> None:
        """After a recorded trial: add it and the figures a replay must reproduce to the
        manifest (in the client, which alone writes it)."""
        if self.source != "record" or self.identity is None:
            return
        manifest = read_manifest(self.folder) or {
            "model": self.identity.model,
            "weights_sha256": self.identity.weights_sha256,
            "settings": {**LLM_SETTINGS, "k_max": LLM_K_MAX},
            "trials": {},
        }
        manifest["trials"][_trial_name(key)] = {f: record.get(f) for f in REPLAYED_FIELDS}
        manifest["trials"] = dict(sorted(manifest["trials"].items()))
        write_manifest(self.folder, manifest)

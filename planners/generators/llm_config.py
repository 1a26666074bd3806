"""Settings and errors of the LLM generator (:mod:`planners.generators.llm`).

:class:`LLMConfig` is read when the generator is constructed, never at import; the environment
variables it reads are listed in :mod:`planners.generators.llm`'s docstring. The errors all derive
from :class:`LLMError` (a :class:`~gat_sim.errors.PlanningError`).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from enum import Enum
from pathlib import Path
from typing import Any, Literal

from gat_sim.errors import InvalidArgumentError, PlanningError

__all__ = [
    "INSTALL_HINT",
    "PLACEHOLDER_KEY",
    "CacheMode",
    "LLMCacheMissError",
    "LLMConfig",
    "LLMConfigError",
    "LLMDependencyError",
    "LLMError",
    "LLMReplyError",
    "LLMReplyTooLargeError",
    "LLMRequestError",
    "LLMUnavailableError",
    "ResponseFormatKind",
]

ResponseFormatKind = Literal["json_schema", "json_object", "text"]
#: Where the calls go: an OpenAI-compatible endpoint, or a GGUF model in process
#: (:mod:`planners.generators.llm_local`).
Backend = Literal["openai", "llama_cpp"]
_BACKENDS: tuple[str, ...] = ("openai", "llama_cpp")
#: Longest reply accepted [characters]. A patrol order of 1,000 waypoints is about 5,000
#: characters, a disinfection sequence of 100 surfaces about 8,000 in JSON: 64 k is eight times
#: the largest honest reply, and keeps a runaway reply (a 10 MB one was seen) out of the re-prompt
#: and the cache.
MAX_REPLY_CHARS = 65_536
#: Characters of a rejected reply quoted back to the model in the re-prompt.
ECHO_REPLY_CHARS = 2_000
_FORMAT_KINDS: tuple[str, ...] = ("json_schema", "json_object", "text")
#: The openai client insists on a key; local servers ignore it.
PLACEHOLDER_KEY = "sk-no-key-required"
#: How to install what the LLM generator needs.
INSTALL_HINT = "pip install 'gat-sim[llm]'"


class CacheMode(str, Enum):
    """How the generator uses its on-disk cache.

    LIVE: always ask the server, never read or write the cache.
    RECORD: serve cached calls, ask the server for the others and record them.
    REPLAY: serve cached calls only (no server, no ``openai``); a miss is an error.
    """

    LIVE = "live"
    RECORD = "record"
    REPLAY = "replay"


# --------------------------------------------------------------------------- errors


class LLMError(PlanningError):
    """The LLM generator could not produce a proposal.

    Attributes:
        raw_replies: Every raw reply text received while trying, oldest first.
    """

    def __init__(self, message: str, *, raw_replies: Sequence[str] = ()) -> None:
        super().__init__(message)
        self.raw_replies = tuple(raw_replies)

    @property
    def raw_reply(self) -> str | None:
        """The last raw reply, or None when none came."""
        return self.raw_replies[-1] if self.raw_replies else None


class LLMDependencyError(LLMError, ImportError):
    """The optional ``llm`` dependencies (openai, pydantic) are not installed."""


class LLMConfigError(LLMError, InvalidArgumentError):
    """An :class:`LLMConfig` field or environment variable has a bad value."""


class LLMUnavailableError(LLMError):
    """Every attempt timed out or failed transiently (connection, HTTP 429, 5xx).

    Attributes:
        attempts: How many requests were sent.
        last_error: The last failure's message.
    """

    def __init__(self, message: str, *, attempts: int, last_error: str) -> None:
        super().__init__(message)
        self.attempts = attempts
        self.last_error = last_error


class LLMRequestError(LLMError):
    """The server refused the request itself (HTTP 4xx other than a response-format refusal)."""


class LLMReplyError(LLMError):
    """The model's replies stayed invalid after every re-prompt.

    Attributes:
        errors: The validation error of each reply, oldest first.
    """

    def __init__(self, message: str, *, raw_replies: Sequence[str], errors: Sequence[str]) -> None:
        super().__init__(message, raw_replies=raw_replies)
        self.errors = tuple(errors)


class LLMReplyTooLargeError(LLMReplyError):
    """A reply was longer than ``LLMConfig.max_reply_chars`` (it was cut before it was stored) and
    the re-prompts did not bring a shorter one.

    Attributes:
        reply_chars: Length of the longest reply received [characters].
        limit_chars: The limit [characters].
    """

    def __init__(
        self,
        message: str,
        *,
        raw_replies: Sequence[str],
        errors: Sequence[str],
        reply_chars: int,
        limit_chars: int,
    ) -> None:
        super().__init__(message, raw_replies=raw_replies, errors=errors)
        self.reply_chars = reply_chars
        self.limit_chars = limit_chars


class LLMCacheMissError(LLMError):
    """Replay mode met a request that the cache does not hold.

    Attributes:
        key: The request key that was missing.
        cache_dir: The cache folder searched.
    """

    def __init__(self, key: str, cache_dir: Path) -> None:
        super().__init__(
            f"replay cache miss: no entry {key}.json in {cache_dir}; the run differs from the "
            "recorded one (prompt, model, weights, temperature or seed), or it was never "
            "recorded: record it with mode=record against a server or a local model (E1: "
            "gat-sim e1 --record-llm, see docs/llm.md)"
        )
        self.key = key
        self.cache_dir = cache_dir


# --------------------------------------------------------------------------- config


def _env_float(env: Mapping[str, str], name: str) -> float | None:
    raw = env.get(name)
    if raw is None or raw == "":
        return None
    try:
        return float(raw)
    except ValueError:
        raise LLMConfigError(f"{name}={raw!r} is not a number") from None


def _env_int(env: Mapping[str, str], name: str) -> int | None:
    raw = env.get(name)
    if raw is None or raw == "":
        return None
    try:
        return int(raw)
    except ValueError:
        raise LLMConfigError(f"{name}={raw!r} is not an integer") from None


@dataclass(frozen=True)
class LLMConfig:
    """Configuration of :class:`LLMGenerator`.

    Attributes:
        model: Model name the server knows (``gpt-4o``, ``smollm2``...). Part of the cache key.
        base_url: Endpoint up to ``/v1`` (``http://127.0.0.1:8080/v1``); None for the openai
            client's default (api.openai.com).
        api_key: API key; None sends a placeholder (local servers ignore it). Never shown in repr.
        timeout_s: Per-request timeout in [s].
        max_retries: Retries after a timeout or transient failure (so 1 + max_retries attempts).
        backoff_initial_s: Sleep before the first retry in [s]; doubles per retry.
        backoff_max_s: Longest sleep between retries in [s].
        temperature: Sampling temperature in [0, 2]. 0.7 is our assumption (the paper gives none):
            diverse candidates for the AM, still mostly well formed.
        max_tokens: Reply length limit in tokens, None for the server's default.
        max_reprompts: Re-prompts with the validation error after an invalid reply.
        cache_dir: Record/replay cache folder (required by ``record`` and ``replay``).
        mode: Cache mode.
        response_formats: Structured-output kinds to try in order until the server accepts one.
        send_seed: Send a per-call seed drawn from the caller's ``rng`` (servers that honour it
            become repeatable; it is part of the cache key either way).
        max_examples: In-context correction examples kept by :meth:`LLMGenerator.learn`.
        matrix_max_nodes: Largest node count (start included) for which the prompt lists the whole
            distance matrix G; above it, coordinates and nearest neighbours.
        neighbours_k: Nearest neighbours listed per place in large scenes.
        backend: ``openai`` (any OpenAI-compatible endpoint) or ``llama_cpp`` (a GGUF model in
            process, :class:`planners.generators.llm_local.LocalLlama`; no base_url or key).
        weights_sha256: SHA-256 of the model's weights, when known (a local model's); part of every
            request's material, so of the cache key and of every recorded entry.
        compact_patrol: Patrols in the compact protocol of :mod:`planners.generators.llm_patrol`
            (waypoint numbers, the reply an order; about 2 tokens per visit instead of 15).
        max_reply_chars: Longest reply accepted [characters] (:data:`MAX_REPLY_CHARS`); a longer
            one is cut to this before it is stored, rejected, and quoted back only in part.
    """

    model: str
    base_url: str | None = None
    api_key: str | None = field(default=None, repr=False)
    timeout_s: float = 60.0
    max_retries: int = 3
    backoff_initial_s: float = 1.0
    backoff_max_s: float = 16.0
    temperature: float = 0.7
    max_tokens: int | None = None
    max_reprompts: int = 2
    cache_dir: Path | None = None
    mode: CacheMode = CacheMode.LIVE
    response_formats: tuple[ResponseFormatKind, ...] = ("json_schema", "json_object")
    send_seed: bool = True
    max_examples: int = 2
    matrix_max_nodes: int = 16
    neighbours_k: int = 4
    backend: Backend = "openai"
    weights_sha256: str | None = None
    compact_patrol: bool = False
    max_reply_chars: int = MAX_REPLY_CHARS

    def __post_init__(self) -> None:
        if not isinstance(self.model, str) or not self.model.strip():
            raise LLMConfigError(
                f"model must be a non-empty name, got {self.model!r}; set GAT_SIM_LLM_MODEL"
            )
        try:
            object.__setattr__(self, "mode", CacheMode(self.mode))
        except ValueError:
            raise LLMConfigError(
                f"mode {self.mode!r}; valid: {', '.join(m.value for m in CacheMode)}"
            ) from None
        if self.cache_dir is not None:
            object.__setattr__(self, "cache_dir", Path(self.cache_dir))
        if self.mode is not CacheMode.LIVE and self.cache_dir is None:
            raise LLMConfigError(
                f"mode {self.mode.value!r} needs cache_dir (or GAT_SIM_LLM_CACHE_DIR)"
            )
        for name in ("timeout_s", "backoff_initial_s", "backoff_max_s"):
            v = getattr(self, name)
            if not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
                raise LLMConfigError(f"{name} must be a finite number >= 0 s, got {v!r}")
        if self.timeout_s <= 0:
            raise LLMConfigError(f"timeout_s must be > 0 s, got {self.timeout_s!r}")
        if not 0.0 <= self.temperature <= 2.0:
            raise LLMConfigError(f"temperature must be in [0, 2], got {self.temperature!r}")
        for name, hi in (("max_retries", 20), ("max_reprompts", 10), ("max_examples", 20)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 0 <= v <= hi:
                raise LLMConfigError(f"{name} must be an integer in [0, {hi}], got {v!r}")
        if self.max_tokens is not None and (
            isinstance(self.max_tokens, bool)
            or not isinstance(self.max_tokens, int)
            or self.max_tokens <= 0
        ):
            raise LLMConfigError(
                f"max_tokens must be a positive integer or None, got {self.max_tokens!r}"
            )
        for name in ("matrix_max_nodes", "neighbours_k"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 0:
                raise LLMConfigError(f"{name} must be an integer >= 0, got {v!r}")
        kinds = tuple(self.response_formats)
        bad = [k for k in kinds if k not in _FORMAT_KINDS]
        if not kinds or bad or len(set(kinds)) != len(kinds):
            raise LLMConfigError(
                f"response_formats {kinds!r} must be distinct kinds from: {', '.join(_FORMAT_KINDS)}"
            )
        object.__setattr__(self, "response_formats", kinds)
        if self.backend not in _BACKENDS:
            raise LLMConfigError(f"backend {self.backend!r}; valid: {', '.join(_BACKENDS)}")
        if self.weights_sha256 is not None and (
            len(self.weights_sha256) != 64
            or any(c not in "0123456789abcdef" for c in self.weights_sha256)
        ):
            raise LLMConfigError(
                f"weights_sha256 must be 64 lowercase hex digits, got {self.weights_sha256!r}"
            )
        if (
            isinstance(self.max_reply_chars, bool)
            or not isinstance(self.max_reply_chars, int)
            or self.max_reply_chars < 16
        ):
            raise LLMConfigError(
                f"max_reply_chars must be an integer >= 16, got {self.max_reply_chars!r}"
            )
        if (
            self.backend == "openai"
            and self.mode is not CacheMode.REPLAY
            and self.base_url is None
            and not self.api_key
        ):
            raise LLMConfigError(
                "no base_url and no api_key: set GAT_SIM_LLM_BASE_URL for a local server, or "
                "GAT_SIM_LLM_API_KEY for the hosted OpenAI endpoint"
            )

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None, **overrides: Any) -> LLMConfig:
        """A config from environment variables, with keyword overrides winning.

        Reads ``GAT_SIM_LLM_{BASE_URL,MODEL,API_KEY}`` (falling back to ``OPENAI_*``) and
        ``GAT_SIM_LLM_{TIMEOUT_S,MAX_RETRIES,TEMPERATURE,CACHE_DIR,MODE,BACKEND,WEIGHTS_SHA256}``
        (the last names a local model's weights, so that a replay from the environment builds
        the keys its recording did). Overrides that are None are ignored, so CLI arguments can
        be passed straight through.

        Args:
            environ: The environment to read (default ``os.environ``, read now).
            **overrides: Field values.
        """
        env = os.environ if environ is None else environ
        unknown = set(overrides) - {f.name for f in fields(cls)}
        if unknown:
            raise LLMConfigError(
                f"unknown LLMConfig fields {sorted(unknown)}; valid: {', '.join(f.name for f in fields(cls))}"
            )

        def pick(name: str) -> str | None:
            return env.get(f"GAT_SIM_LLM_{name}") or env.get(f"OPENAI_{name}") or None

        values: dict[str, Any] = {
            "base_url": pick("BASE_URL"),
            "model": pick("MODEL") or "",
            "api_key": pick("API_KEY"),
            "timeout_s": _env_float(env, "GAT_SIM_LLM_TIMEOUT_S"),
            "max_retries": _env_int(env, "GAT_SIM_LLM_MAX_RETRIES"),
            "temperature": _env_float(env, "GAT_SIM_LLM_TEMPERATURE"),
            "cache_dir": env.get("GAT_SIM_LLM_CACHE_DIR") or None,
            "mode": env.get("GAT_SIM_LLM_MODE") or None,
            "backend": env.get("GAT_SIM_LLM_BACKEND") or None,
            "weights_sha256": env.get("GAT_SIM_LLM_WEIGHTS_SHA256") or None,
        }
        values = {k: v for k, v in values.items() if v is not None}
        values.update({k: v for k, v in overrides.items() if v is not None})
        return cls(**values)


# --------------------------------------------------------------------------- results

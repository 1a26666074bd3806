"""On-disk record/replay cache of chat-completion calls, so an LLM-planned run is reproducible offline.

Layout: one JSON file per call, ``<cache_dir>/<key>.json``, written atomically (a temporary file in
the same folder, then :func:`os.replace`), so parallel sweeps and a killed run never leave a torn
entry; a cache folder can be committed next to the results it produced.

Key: the SHA-256 of the canonical JSON (sorted keys, no whitespace) of the request material:

``{"model", "messages", "response_format", "temperature", "seed", "max_tokens", "occurrence"}``

``occurrence`` counts how many replies the same generator already obtained for exactly the same
request: when a loop sends an identical prompt twice (the LLM-only baseline can), a live server at
temperature > 0 answers differently each time, and the cache keeps both answers instead of
replaying the first one forever. The count lives in the generator, so a replayed run that issues
the same requests in the same order meets the same keys.

Entry (the file's JSON object):

- ``key``, ``format`` (:data:`CACHE_FORMAT_VERSION`), ``request`` (the material above, kept so an
  entry can be read and audited by hand), ``created_utc`` (ISO 8601).
- ``outcome``: ``"reply"`` (the server answered; ``content`` holds the raw message text,
  ``finish_reason`` and ``usage`` what the server said) or ``"refused"`` (the server rejected the
  ``response_format``; ``error`` holds its message). Refusals are recorded so that a replay takes
  the same ``json_schema -> json_object`` fallback path as the recorded run did.
- ``latency_s``: wall-clock time of the call in [s], measured around the HTTP request. Replays
  report it unchanged, so the planning time a run charges to the task clock is the recorded one.

- ``reply_chars`` (optional): the length of the reply as received [characters] when it was longer
  than the generator's limit and ``content`` holds only its first ``max_reply_chars``.

The material carries ``weights_sha256`` as well when the model's weights are known (a local
model), so the weights are in the key and in every entry.

Transient failures (timeouts, connection errors, 5xx, rate limits) are never recorded.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Literal

from gat_sim.errors import InvalidArgumentError

__all__ = ["CACHE_FORMAT_VERSION", "CacheEntry", "LLMCache", "request_key"]

log = logging.getLogger(__name__)

CACHE_FORMAT_VERSION = 1
Outcome = Literal["reply", "refused"]
_OUTCOMES: tuple[str, ...] = ("reply", "refused")


def _canonical(material: Mapping[str, Any]) -> str:
    return json.dumps(material, sort_keys=True, separators=(",", ":"), ensure_ascii=False)


def request_key(material: Mapping[str, Any]) -> str:
    """The cache key of a request: SHA-256 hex digest of its canonical JSON (64 characters)."""
    return hashlib.sha256(_canonical(material).encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class CacheEntry:
    """One recorded call.

    Attributes:
        key: The request key (:func:`request_key` of ``request``).
        request: The key material (model, messages, response_format, temperature, seed,
            max_tokens, occurrence).
        outcome: ``"reply"`` or ``"refused"`` (the server rejected the response format).
        content: The raw text of the reply message ("" for a refusal or an empty reply).
        latency_s: Measured wall-clock time of the call in [s].
        finish_reason: The server's finish reason (``"stop"``, ``"length"``, ...), if any.
        usage: Token counts the server reported, if any.
        error: The server's error message for a refusal.
        created_utc: When the entry was recorded (ISO 8601, UTC).
        reply_chars: Length of the reply as received [characters] when ``content`` was cut to the
            generator's limit, else None.
    """

    key: str
    request: Mapping[str, Any]
    outcome: Outcome
    content: str = ""
    latency_s: float = 0.0
    finish_reason: str | None = None
    usage: Mapping[str, Any] | None = None
    error: str | None = None
    created_utc: str = field(
        default_factory=lambda: datetime.now(timezone.utc).isoformat(timespec="seconds")
    )
    reply_chars: int | None = None

    def to_json(self) -> dict[str, Any]:
        """The JSON object stored on disk."""
        return {
            "format": CACHE_FORMAT_VERSION,
            "key": self.key,
            "request": dict(self.request),
            "outcome": self.outcome,
            "content": self.content,
            "latency_s": float(self.latency_s),
            "finish_reason": self.finish_reason,
            "usage": None if self.usage is None else dict(self.usage),
            "error": self.error,
            "created_utc": self.created_utc,
            **({} if self.reply_chars is None else {"reply_chars": int(self.reply_chars)}),
        }

    @classmethod
    def from_json(cls, data: Mapping[str, Any], *, source: str = "") -> CacheEntry:
        """Parse a stored entry. Raises InvalidArgumentError naming the file and the bad field."""
        where = f"cache entry {source}: " if source else "cache entry: "
        if data.get("format") != CACHE_FORMAT_VERSION:
            raise InvalidArgumentError(
                f"{where}format {data.get('format')!r} is not the supported {CACHE_FORMAT_VERSION}"
            )
        outcome = data.get("outcome")
        if outcome not in _OUTCOMES:
            raise InvalidArgumentError(f"{where}outcome {outcome!r}; valid: {', '.join(_OUTCOMES)}")
        try:
            return cls(
                key=str(data["key"]),
                request=dict(data["request"]),
                outcome=outcome,
                content=str(data.get("content") or ""),
                latency_s=float(data.get("latency_s") or 0.0),
                finish_reason=data.get("finish_reason"),
                usage=data.get("usage"),
                error=data.get("error"),
                created_utc=str(data.get("created_utc") or ""),
                reply_chars=None if data.get("reply_chars") is None else int(data["reply_chars"]),
            )
        except (KeyError, TypeError, ValueError) as err:
            raise InvalidArgumentError(f"{where}malformed ({err!r})") from None


class LLMCache:
    """A folder of recorded chat-completion calls, one JSON file per request key.

    Args:
        cache_dir: The folder; created on the first write.
    """

    def __init__(self, cache_dir: str | os.PathLike[str]) -> None:
        self.cache_dir = Path(cache_dir)
        if self.cache_dir.exists() and not self.cache_dir.is_dir():
            raise InvalidArgumentError(
                f"LLM cache path {self.cache_dir} exists and is not a folder"
            )

    def path_of(self, key: str) -> Path:
        """The file that holds (or would hold) the entry of ``key``."""
        if len(key) != 64 or any(c not in "0123456789abcdef" for c in key):
            raise InvalidArgumentError(f"cache key must be 64 lowercase hex digits, got {key!r}")
        return self.cache_dir / f"{key}.json"

    def get(self, key: str) -> CacheEntry | None:
        """The entry of ``key``, or None when there is none."""
        path = self.path_of(key)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as err:
            raise InvalidArgumentError(f"cache entry {path} is not valid JSON: {err}") from None
        entry = CacheEntry.from_json(data, source=str(path))
        if entry.key != key:
            raise InvalidArgumentError(f"cache entry {path} holds key {entry.key}, not {key}")
        return entry

    def put(self, entry: CacheEntry) -> Path:
        """Write ``entry`` atomically (replacing an older entry of the same key); returns its path."""
        path = self.path_of(entry.key)
        self.cache_dir.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{entry.key[:12]}.", suffix=".tmp", dir=self.cache_dir)
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:
                json.dump(entry.to_json(), f, ensure_ascii=False, indent=1, sort_keys=True)
                f.write("\n")
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        log.debug(
            "recorded LLM call %s (%s, %.3f s)", entry.key[:12], entry.outcome, entry.latency_s
        )
        return path

    def __len__(self) -> int:
        if not self.cache_dir.is_dir():
            return 0
        return sum(1 for _ in self.cache_dir.glob("*.json"))

    def __repr__(self) -> str:
        return f"LLMCache({str(self.cache_dir)!r})"

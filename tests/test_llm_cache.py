"""The record/replay cache of the LLM generator."""

from __future__ import annotations

import hashlib
import json

import pytest

from gat_sim.errors import InvalidArgumentError
from planners.generators.llm_cache import CACHE_FORMAT_VERSION, CacheEntry, LLMCache, request_key

MATERIAL = {
    "model": "m",
    "messages": [{"role": "user", "content": "plan"}],
    "response_format": {"type": "json_object"},
    "temperature": 0.7,
    "seed": 3,
    "max_tokens": None,
    "occurrence": 0,
}


def test_the_key_is_the_sha256_of_the_canonical_request_and_ignores_key_order():
    key = request_key(MATERIAL)
    assert len(key) == 64 and key == request_key(dict(reversed(list(MATERIAL.items()))))
    assert (
        key
        == hashlib.sha256(
            json.dumps(MATERIAL, sort_keys=True, separators=(",", ":")).encode()
        ).hexdigest()
    )
    for field, value in [("temperature", 0.2), ("occurrence", 1), ("seed", 4), ("model", "n")]:
        assert request_key({**MATERIAL, field: value}) != key


def test_an_entry_round_trips_through_the_folder(tmp_path):
    cache = LLMCache(tmp_path / "c")
    key = request_key(MATERIAL)
    assert cache.get(key) is None and len(cache) == 0
    entry = CacheEntry(
        key, MATERIAL, "reply", content='{"sequence": []}', latency_s=5.25, finish_reason="stop"
    )
    path = cache.put(entry)
    assert path == tmp_path / "c" / f"{key}.json"
    stored = json.loads(path.read_text())
    assert stored["format"] == CACHE_FORMAT_VERSION and stored["latency_s"] == 5.25
    assert cache.get(key) == entry and len(cache) == 1
    assert not list((tmp_path / "c").glob("*.tmp"))  # the atomic write leaves nothing behind


def test_a_refusal_is_stored_with_the_servers_message(tmp_path):
    cache = LLMCache(tmp_path)
    key = request_key(MATERIAL)
    cache.put(CacheEntry(key, MATERIAL, "refused", error="HTTP 400: no json_schema"))
    got = cache.get(key)
    assert got is not None and got.outcome == "refused" and got.error == "HTTP 400: no json_schema"


def test_a_tampered_or_foreign_entry_is_refused_with_the_file_named(tmp_path):
    cache = LLMCache(tmp_path)
    key = request_key(MATERIAL)
    path = cache.put(CacheEntry(key, MATERIAL, "reply", content="x"))
    data = json.loads(path.read_text())
    path.write_text(json.dumps({**data, "outcome": "maybe"}))
    with pytest.raises(InvalidArgumentError, match=r"outcome 'maybe'; valid: reply, refused"):
        cache.get(key)
    path.write_text(json.dumps({**data, "format": 99}))
    with pytest.raises(InvalidArgumentError, match=str(path)):
        cache.get(key)
    path.write_text("{")
    with pytest.raises(InvalidArgumentError, match="not valid JSON"):
        cache.get(key)
    other = request_key({**MATERIAL, "seed": 9})
    (tmp_path / f"{other}.json").write_text(json.dumps(data))
    with pytest.raises(InvalidArgumentError, match=f"holds key {key}"):
        cache.get(other)


def test_keys_that_are_not_digests_are_refused():
    with pytest.raises(InvalidArgumentError, match="64 lowercase hex"):
        LLMCache("unused").path_of("../../etc/passwd")


def test_a_cache_path_that_is_a_file_is_refused(tmp_path):
    f = tmp_path / "file"
    f.write_text("")
    with pytest.raises(InvalidArgumentError, match="is not a folder"):
        LLMCache(f)

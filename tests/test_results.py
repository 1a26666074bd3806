import json

import pytest

from experiments.results import ResultsLog


def _key(r):
    return (r["method"], r["seed"])


def test_appended_records_are_read_back_in_order(tmp_path):
    log = ResultsLog(tmp_path / "sub" / "r.jsonl", _key)
    log.append({"method": "gat", "seed": 0, "x": 1.5})
    log.append({"method": "gat", "seed": 1, "x": 2.5})
    assert [r["x"] for r in log.records()] == [1.5, 2.5]
    assert log.done() == {("gat", 0), ("gat", 1)}


def test_a_torn_last_line_is_ignored_and_overwritten(tmp_path):
    path = tmp_path / "r.jsonl"
    log = ResultsLog(path, _key)
    log.append({"method": "gat", "seed": 0})
    with path.open("a") as fh:
        fh.write('{"method": "gat", "se')  # killed mid-write
    assert log.done() == {("gat", 0)}
    log.append({"method": "gat", "seed": 1})
    lines = path.read_text().splitlines()
    assert [json.loads(line)["seed"] for line in lines] == [0, 1]


def test_nan_is_refused_rather_than_written_as_invalid_json(tmp_path):
    log = ResultsLog(tmp_path / "r.jsonl", _key)
    with pytest.raises(ValueError):
        log.append({"method": "gat", "seed": 0, "x": float("nan")})
    assert list(log.records()) == []

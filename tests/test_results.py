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


def test_an_unreadable_middle_line_is_skipped_and_the_records_after_it_are_kept(tmp_path):
    path = tmp_path / "r.jsonl"
    log = ResultsLog(path, _key)
    log.append({"method": "gat", "seed": 0})
    with path.open("a") as fh:
        fh.write("not json\n")
    log.append({"method": "gat", "seed": 1})
    assert log.done() == {("gat", 0), ("gat", 1)}
    log.append({"method": "gat", "seed": 2})
    lines = path.read_text().splitlines()
    assert lines[1] == "not json"  # left in place for a human, never truncated away
    assert [json.loads(line)["seed"] for line in lines if line != "not json"] == [0, 1, 2]


def test_nan_is_refused_rather_than_written_as_invalid_json(tmp_path):
    log = ResultsLog(tmp_path / "r.jsonl", _key)
    with pytest.raises(ValueError):
        log.append({"method": "gat", "seed": 0, "x": float("nan")})
    assert list(log.records()) == []


def test_an_atomic_write_that_fails_leaves_the_old_file_and_no_temporary(tmp_path):
    from experiments.results import write_atomic

    path = tmp_path / "summary.json"
    write_atomic(path, '{"old": 1}\n')

    def crash(tmp):
        tmp.write_text('{"new": ')  # half written, then the writer dies
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        write_atomic(path, crash)
    assert path.read_text() == '{"old": 1}\n'
    assert [p.name for p in tmp_path.iterdir()] == ["summary.json"]
    write_atomic(path, b"new bytes")
    assert path.read_bytes() == b"new bytes"


def test_remove_stale_deletes_only_the_files_that_exist(tmp_path):
    from experiments.results import remove_stale

    (tmp_path / "summary.json").write_text("{}")
    assert remove_stale([tmp_path / "summary.json", tmp_path / "rollout.rrd"]) == [
        tmp_path / "summary.json"
    ]
    assert not (tmp_path / "summary.json").exists()


def test_records_appended_together_are_read_back_with_their_keys(tmp_path):
    log = ResultsLog(tmp_path / "r.jsonl", key=lambda r: (r["n"], r["method"]))
    log.append_many([{"n": 1, "method": "a"}, {"n": 1, "method": "b"}])
    assert log.done() == {(1, "a"), (1, "b")}


def test_an_atomic_write_has_the_mode_a_plain_write_would_have(tmp_path):
    import os

    from experiments.results import write_atomic

    umask = os.umask(0o022)
    try:
        path = write_atomic(tmp_path / "summary.json", "{}")
        assert path.stat().st_mode & 0o777 == 0o644
    finally:
        os.umask(umask)


@pytest.mark.parametrize("line", ["{}", "[1, 2]", '"text"', '{"method": "gat"}'])
def test_a_line_of_json_that_is_no_record_is_skipped_and_kept(tmp_path, line, caplog):
    path = tmp_path / "r.jsonl"
    log = ResultsLog(path, _key)
    log.append({"method": "gat", "seed": 0})
    with path.open("a") as fh:
        fh.write(line + "\n")
    log.append({"method": "gat", "seed": 1})
    assert log.done() == {("gat", 0), ("gat", 1)}
    assert [r["seed"] for r in log.records()] == [0, 1]
    assert "not a record of this log" in caplog.text
    assert path.read_text().splitlines()[1] == line


def _settings_log(path, mode):
    return ResultsLog(path, _key, settings=lambda r: {"mode": mode} if r["seed"] < 5 else {})


def test_a_run_recorded_with_other_settings_is_refused_naming_the_field_and_both_values(tmp_path):
    from gat_sim.errors import InvalidArgumentError

    path = tmp_path / "r.jsonl"
    _settings_log(path, "kinematic").append({"method": "gat", "seed": 0, "mode": "kinematic"})
    assert _settings_log(path, "kinematic").done() == {("gat", 0)}
    with pytest.raises(InvalidArgumentError) as err:
        _settings_log(path, "physics").done()
    assert str(err.value) == (
        f"{path} holds the run ('gat', 0) made with mode='kinematic', and this run asks for "
        "mode='physics': write to another --out, or delete the file to run everything again"
    )


def test_a_record_without_a_setting_or_outside_the_run_is_done_unchecked(tmp_path, caplog):
    path = tmp_path / "r.jsonl"
    ResultsLog(path, _key).append_many(
        [{"method": "gat", "seed": 0}, {"method": "gat", "seed": 7, "mode": "kinematic"}]
    )
    assert _settings_log(path, "physics").done() == {("gat", 0), ("gat", 7)}
    assert "records without mode" in caplog.text

"""Tests of experiments.e2_report: Table I's cells, its paper column, and Fig. 5 read back."""

import json
from importlib import resources

import numpy as np
import pytest

from experiments.e2_report import (
    level_error_rates,
    paper_value,
    render_table1,
    summarize,
    write_report,
)
from experiments.e2_stats import wilson_interval
from gat_sim.errors import InvalidArgumentError


def rec(method, i, seed, success, t=10.0, rvc=0, levels=None, scenario="with_prior"):
    by_level = {"interaction": 0, "logic": 0, "spatial": 0, "temporal": 0, "control": 0}
    by_level.update(levels or {})
    return {
        "method": method,
        "scenario": scenario,
        "instruction_id": f"i{i:02d}",
        "seed": seed,
        "success": success,
        "task_time_min": t,
        "rule_violation_count": rvc,
        "violations_by_level": by_level,
    }


def suite(n=20):
    """GAT succeeds on every trial in 10 min with no violation; rule_based on a quarter, 5 min
    slower, with 3 temporal violations each."""
    out = []
    for k in range(n):
        out.append(rec("gat", k, 0, True, 10.0 + 0.1 * k))
        out.append(
            rec("rule_based", k, 0, k % 4 == 0, 15.0 + 0.1 * k, 3, {"temporal": 3, "logic": k % 2})
        )
    return out


def test_the_paper_column_is_the_papers_table_one():
    doc = json.loads(
        resources.files("experiments").joinpath("data", "paper_table1.json").read_text()
    )
    assert doc["scenarios"] == ["with_prior", "no_prior", "zero_shot"]
    assert paper_value("gat", "with_prior", "SR") == 93.3
    assert paper_value("embodiment", "zero_shot", "ATT") == 63.4
    assert paper_value("rule_based", "no_prior", "RVC") == 40
    assert paper_value("llm_stat", "no_prior", "SR") is None  # '-' in the paper
    with pytest.raises(InvalidArgumentError, match="methods \\['llm_stat'"):
        paper_value("ours", "with_prior", "SR")


def test_a_cell_holds_sr_with_its_wilson_interval_and_the_means():
    s = summarize(suite())
    gat, rb = s[("gat", "with_prior")], s[("rule_based", "with_prior")]
    assert gat["n"] == 20 and gat["SR"] == 100.0
    assert rb["SR"] == 25.0
    assert rb["SR_ci"] == pytest.approx(tuple(100 * v for v in wilson_interval(5, 20)))
    assert rb["ATT"] == pytest.approx(15.0 + 0.1 * np.mean(range(20)))
    assert rb["RVC"] == 3.0 and rb["RVC_ci"] == (3.0, 3.0)
    lo, hi = gat["ATT_ci"]
    assert lo < gat["ATT"] < hi


def test_the_differences_from_gat_are_paired_and_flagged_when_significant():
    s = summarize(suite())
    diff, p = s[("rule_based", "with_prior")]["SR_vs_gat"]
    assert diff == -75.0 and p < 0.001  # 15 discordant pairs, all one way
    diff, p = s[("rule_based", "with_prior")]["ATT_vs_gat"]
    assert diff == pytest.approx(5.0) and p < 0.001
    assert "SR_vs_gat" not in s[("gat", "with_prior")]
    few = summarize(suite(n=2))
    assert few[("rule_based", "with_prior")]["ATT_vs_gat"][1] == 0.5  # 2 pairs: never below
    text = render_table1(s)
    row = next(line for line in text.splitlines() if line.startswith("| rule_based"))
    assert "| 25.0 |" in row and "| 6.7 |" in row and "| 53.0 |" in row and "| 28 |" in row
    assert row.count("*") == 3
    assert "- SR: ours gat > rule_based; paper gat > rule_based" in text


def test_the_ordering_shows_ties():
    recs = [rec("gat", 0, 0, True), rec("llm_stat", 0, 0, True), rec("rule_based", 0, 0, False)]
    assert "- SR: ours llm_stat = gat > rule_based" in render_table1(summarize(recs))


def test_the_error_rate_per_level_is_the_share_of_trials_with_one():
    rates = level_error_rates(suite())
    assert rates[("rule_based", "with_prior")] == {
        "interaction": 0.0,
        "logic": 0.5,
        "spatial": 0.0,
        "temporal": 1.0,
    }
    assert set(rates[("gat", "with_prior")].values()) == {0.0}


def test_the_report_writes_the_table_and_a_figure_with_bars(tmp_path):
    import matplotlib.image

    table, fig = write_report(suite(), tmp_path)
    assert table.read_text().startswith("# Table I")
    img = matplotlib.image.imread(fig)
    assert img.shape[0] > 200 and img.shape[1] > 300
    # Not a blank canvas: the bars are coloured pixels.
    rgb = img[..., :3]
    coloured = (rgb.max(axis=2) - rgb.min(axis=2)) > 0.2
    assert coloured.mean() > 0.005
    with pytest.raises(InvalidArgumentError, match="no E2 records"):
        write_report([], tmp_path)

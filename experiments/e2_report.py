"""Table I and Fig. 5 of E2 from ``e2.jsonl``.

``table1.md``: per scenario and method, the trials, SR with its Wilson 95 % interval, ATT and
RVC with bootstrap 95 % intervals (:mod:`experiments.e2_stats`), the paper's value beside each
(``experiments/data/paper_table1.json``, a copy of the paper's Table I), each baseline's
difference from GAT with its Holm-adjusted paired p-value (``*``: significant at 5 %), and the
methods' ordering by each metric beside the paper's.

- SR: share of trials with ``success``.
- ATT: mean ``task_time_min`` over the trials that executed (a trial that could not start,
  e.g. an instruction that does not ground, has no task time; it still fails in SR).
- RVC: mean ``rule_violation_count`` per trial (safety stops are not violations).

``fig5.png``: per method, the share of trials with at least one violation at each level
(interaction, logic, spatial, temporal), one panel per scenario.
"""

from __future__ import annotations

import json
import zlib
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from experiments.e2_stats import (
    bootstrap_mean_ci,
    holm,
    mcnemar_exact_p,
    paired_permutation_p,
    wilson_interval,
)
from experiments.results import write_atomic
from gat_sim.errors import InvalidArgumentError
from gat_sim.rules import Level
from planners.methods import METHOD_NAMES

__all__ = [
    "FIG5_LEVELS",
    "PAPER_TABLE",
    "SIGNIFICANCE",
    "level_error_rates",
    "paper_value",
    "render_table1",
    "summarize",
    "write_fig5",
    "write_report",
]

#: The shipped copy of the paper's Table I (package data of ``experiments``).
PAPER_TABLE = "paper_table1.json"
#: Levels of Fig. 5 (the paper's four planning levels; control is not in the figure).
FIG5_LEVELS: tuple[Level, ...] = (Level.INTERACTION, Level.LOGIC, Level.SPATIAL, Level.TEMPORAL)
#: Significance level of the comparisons with GAT (after Holm's adjustment) [-].
SIGNIFICANCE = 0.05
#: The method every other is compared with.
REFERENCE_METHOD = "gat"
#: Metrics where more is better (the others: less is better).
_HIGHER_IS_BETTER = {"SR": True, "ATT": False, "RVC": False}


def _paper() -> dict[str, Any]:
    raw = resources.files("experiments").joinpath("data", PAPER_TABLE).read_text("utf-8")
    return dict(json.loads(raw))


def paper_value(method: str, scenario: str, metric: str) -> float | None:
    """The paper's Table I value (SR [%], ATT [min], RVC [count]); None where it has '-'."""
    table = _paper()
    try:
        col = table["scenarios"].index(scenario)
        value = table["methods"][method][metric][col]
    except (ValueError, KeyError):
        raise InvalidArgumentError(
            f"no paper value for {method!r}, {scenario!r}, {metric!r}; methods "
            f"{list(table['methods'])}, scenarios {table['scenarios']}, metrics "
            f"{list(table['metrics'])}"
        ) from None
    return None if value is None else float(value)


def _cell_seed(*parts: str) -> list[int]:
    """Sub-indices of a table cell's bootstrap stream: stable across runs (not ``hash``)."""
    return [zlib.crc32(p.encode("utf-8")) for p in parts]


def summarize(records: Iterable[Mapping[str, Any]]) -> dict[tuple[str, str], dict[str, Any]]:
    """Per (method, scenario): n, SR with its Wilson interval [%], ATT [min] and RVC with
    bootstrap intervals, and the comparison with GAT (differences, Holm-adjusted p-values)."""
    cells: dict[tuple[str, str], dict[tuple[str, int], Mapping[str, Any]]] = defaultdict(dict)
    for r in records:
        cells[(r["method"], r["scenario"])][(r["instruction_id"], int(r["seed"]))] = r
    out: dict[tuple[str, str], dict[str, Any]] = {}
    for (method, scenario), trials in cells.items():
        rs = list(trials.values())
        n = len(rs)
        k = sum(bool(r["success"]) for r in rs)
        lo, hi = wilson_interval(k, n)
        times = [float(r["task_time_min"]) for r in rs if r.get("task_time_min") is not None]
        rvc = [float(r["rule_violation_count"]) for r in rs]
        row: dict[str, Any] = {
            "n": n,
            "SR": 100.0 * k / n,
            "SR_ci": (100.0 * lo, 100.0 * hi),
            "ATT": float(np.mean(times)) if times else None,
            "ATT_ci": bootstrap_mean_ci(times, sub=_cell_seed(method, scenario, "ATT"))
            if times
            else None,
            "RVC": float(np.mean(rvc)),
            "RVC_ci": bootstrap_mean_ci(rvc, sub=_cell_seed(method, scenario, "RVC")),
        }
        out[(method, scenario)] = row
    _compare(cells, out)
    return out


def _compare(
    cells: Mapping[tuple[str, str], Mapping[tuple[str, int], Mapping[str, Any]]],
    out: dict[tuple[str, str], dict[str, Any]],
) -> None:
    """Each baseline against GAT on the trials both ran (paired), Holm within scenario/metric."""
    scenarios = sorted({s for _, s in cells})
    for scenario in scenarios:
        ref = cells.get((REFERENCE_METHOD, scenario))
        if ref is None:
            continue
        others = [m for m, s in cells if s == scenario and m != REFERENCE_METHOD]
        raw: dict[str, list[tuple[str, float, float]]] = defaultdict(list)
        for m in others:
            mine = cells[(m, scenario)]
            keys = sorted(set(mine) & set(ref))
            if not keys:
                continue
            a = [bool(mine[x]["success"]) for x in keys]
            b = [bool(ref[x]["success"]) for x in keys]
            only_a = sum(x and not y for x, y in zip(a, b, strict=True))
            only_b = sum(y and not x for x, y in zip(a, b, strict=True))
            sr_diff = 100.0 * (sum(a) - sum(b)) / len(keys)
            raw["SR"].append((m, sr_diff, mcnemar_exact_p(only_a, only_b)))
            for metric, field in (("ATT", "task_time_min"), ("RVC", "rule_violation_count")):
                both = [
                    x
                    for x in keys
                    if mine[x].get(field) is not None and ref[x].get(field) is not None
                ]
                if not both:
                    continue
                d = [float(mine[x][field]) - float(ref[x][field]) for x in both]
                p = paired_permutation_p(d, sub=_cell_seed(m, scenario, metric, "diff"))
                raw[metric].append((m, float(np.mean(d)), p))
        for metric, rows in raw.items():
            adjusted = holm([p for _, _, p in rows])
            for (m, diff, _), p_adj in zip(rows, adjusted, strict=True):
                out[(m, scenario)][f"{metric}_vs_gat"] = (diff, p_adj)


def _fmt(value: float | None, digits: int) -> str:
    return "-" if value is None else f"{value:.{digits}f}"


def _ordering(values: Mapping[str, float | None], metric: str, digits: int) -> str:
    """Methods best first (``=`` between values equal at the table's precision)."""
    known = {m: round(v, digits) for m, v in values.items() if v is not None}
    if not known:
        return "-"
    sign = -1.0 if _HIGHER_IS_BETTER[metric] else 1.0
    levels = sorted(set(known.values()), key=lambda v: sign * v)
    return " > ".join(" = ".join(m for m in known if known[m] == v) for v in levels)


def render_table1(summary: Mapping[tuple[str, str], Mapping[str, Any]]) -> str:
    """The ``table1.md`` text (module docstring)."""
    scenarios = [s for s in _paper()["scenarios"] if any(sc == s for _, sc in summary)]
    lines = [
        "# Table I (E2): success rate, average task time and rule violations per trial",
        "",
        "SR [%] with its Wilson 95 % interval; ATT [min] (trials that executed) and RVC "
        "[violations per trial] with bootstrap 95 % intervals; *paper* is the paper's Table I "
        "(15 instructions per scenario). *vs GAT*: the paired difference from GAT on the same "
        "trials and its Holm-adjusted p-value (exact McNemar for SR, sign-flip randomization test "
        f"for ATT and RVC); `*` marks p < {SIGNIFICANCE}.",
    ]
    for scenario in scenarios:
        rows = {m: summary[(m, scenario)] for m in METHOD_NAMES if (m, scenario) in summary}
        rows.update(
            {m: v for (m, s), v in sorted(summary.items()) if s == scenario and m not in rows}
        )
        lines += [
            "",
            f"## {scenario}",
            "",
            "| method | n | SR [%] | 95 % CI | paper | ATT [min] | 95 % CI | paper | RVC | 95 % CI "
            "| paper | SR vs GAT | ATT vs GAT | RVC vs GAT |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
        ]
        for m, row in rows.items():
            cells = [m, str(row["n"])]
            for metric, digits in (("SR", 1), ("ATT", 1), ("RVC", 2)):
                ci = row[f"{metric}_ci"]
                paper = _paper_or_none(m, scenario, metric)
                cells += [
                    _fmt(row[metric], digits),
                    "-" if ci is None else f"{ci[0]:.{digits}f}-{ci[1]:.{digits}f}",
                    _fmt(paper, 1 if metric != "RVC" else 0),
                ]
            for metric, digits in (("SR", 1), ("ATT", 1), ("RVC", 2)):
                cmp_ = row.get(f"{metric}_vs_gat")
                if cmp_ is None:
                    cells.append("")
                else:
                    diff, p = cmp_
                    star = "*" if p < SIGNIFICANCE else ""
                    cells.append(f"{diff:+.{digits}f} (p={p:.3g}){star}")
            lines.append("| " + " | ".join(cells) + " |")
        lines += ["", "Ordering (best first), ours and the paper's:", ""]
        for metric, digits in (("SR", 1), ("ATT", 1), ("RVC", 2)):
            ours = _ordering({m: r[metric] for m, r in rows.items()}, metric, digits)
            theirs = _ordering(
                {m: _paper_or_none(m, scenario, metric) for m in rows}, metric, digits
            )
            lines.append(f"- {metric}: ours {ours}; paper {theirs}")
    return "\n".join(lines) + "\n"


def _paper_or_none(method: str, scenario: str, metric: str) -> float | None:
    try:
        return paper_value(method, scenario, metric)
    except InvalidArgumentError:
        return None


def level_error_rates(
    records: Iterable[Mapping[str, Any]],
) -> dict[tuple[str, str], dict[str, float]]:
    """Per (method, scenario): per level of :data:`FIG5_LEVELS`, the share of trials with at
    least one violation at that level [0-1]."""
    hits: dict[tuple[str, str], dict[str, int]] = defaultdict(lambda: defaultdict(int))
    counts: dict[tuple[str, str], int] = defaultdict(int)
    for r in records:
        key = (r["method"], r["scenario"])
        counts[key] += 1
        for lv in FIG5_LEVELS:
            if int(r["violations_by_level"].get(lv.value, 0)) > 0:
                hits[key][lv.value] += 1
    return {
        key: {lv.value: hits[key][lv.value] / n for lv in FIG5_LEVELS} for key, n in counts.items()
    }


def write_fig5(records: Sequence[Mapping[str, Any]], path: Path) -> Path:
    """``fig5.png``: error rate per level per method, one panel per scenario."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rates = level_error_rates(records)
    scenarios = [s for s in _paper()["scenarios"] if any(sc == s for _, sc in rates)]
    methods = [m for m in METHOD_NAMES if any(mm == m for mm, _ in rates)]
    fig, axes = plt.subplots(
        1, len(scenarios), figsize=(4.8 * len(scenarios) + 1.0, 3.6), squeeze=False
    )
    width = 0.8 / max(len(methods), 1)
    x = np.arange(len(FIG5_LEVELS))
    for ax, scenario in zip(axes[0], scenarios, strict=True):
        for i, m in enumerate(methods):
            r = rates.get((m, scenario))
            if r is None:
                continue
            ax.bar(
                x + (i - (len(methods) - 1) / 2) * width,
                [100.0 * r[lv.value] for lv in FIG5_LEVELS],
                width,
                label=m,
            )
        ax.set_xticks(x, [lv.value for lv in FIG5_LEVELS])
        ax.set_ylim(0, 100)
        ax.set_ylabel("trials with an error at the level [%]")
        ax.set_title(f"Fig. 5: error rate per level ({scenario})")
        ax.grid(axis="y", alpha=0.3)
    # Beside the axes, so it never hides a bar.
    axes[0][-1].legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    fig.tight_layout()
    write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png", bbox_inches="tight"))
    plt.close(fig)
    return path


def write_report(records: Sequence[Mapping[str, Any]], out: Path) -> tuple[Path, Path]:
    """Write ``table1.md`` and ``fig5.png`` into ``out``.

    Raises:
        InvalidArgumentError: no records.
    """
    if not records:
        raise InvalidArgumentError("no E2 records to report")
    table = write_atomic(out / "table1.md", render_table1(summarize(records)))
    return table, write_fig5(records, out / "fig5.png")

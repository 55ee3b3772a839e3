"""The tests on unsafe evaluations per run (benchmarks.report.risk): staged against simultaneous, optimiser against optimiser.

Reference: the permutation p-value by brute force over every split of the counts written out per
run here, with U counted pair by pair (ties half).
"""

from __future__ import annotations

import itertools
import math

import pytest

from benchmarks.report.risk import WHOLE, risk_comparisons, risk_leaders_table, risk_verdict_table
from benchmarks.report.runs import load_runs
from tests.benchmarks.test_report_safety import _evaluations, _record, _strip_envelopes


def permutation_p(a, b):
    """Two-sided: the share of splits of a + b whose U is as far from n_a n_b / 2 as the observed one."""
    def u(xs, ys):
        return sum(1.0 if x > y else 0.5 if x == y else 0.0 for x in xs for y in ys)

    pooled, k = list(a) + list(b), len(a)
    obs = abs(u(a, b) - k * len(b) / 2)
    far = total = 0
    for idx in itertools.combinations(range(len(pooled)), k):
        xs = [pooled[i] for i in idx]
        ys = [pooled[i] for i in range(len(pooled)) if i not in idx]
        far += abs(u(xs, ys) - k * len(b) / 2) >= obs - 1e-9
        total += 1
    return far / total


def test_ten_zeros_against_one_is_not_significant():
    from benchmarks.report.stats import rank_sum

    assert rank_sum([0] * 10, [1], method="permutation").p_value == pytest.approx(1 / 11, rel=1e-12)
    assert permutation_p([0] * 10, [1]) == pytest.approx(1 / 11, rel=1e-12)


SQUARE = {"env_id": "UUVSquare", "loops": ("x", "y", "z", "roll", "pitch", "yaw")}


def _staged(optimizer, seed, unsafe, n=6, plan="paper-staged", **kw):
    return _record(plan, optimizer, seed, _evaluations([2.0 + i for i in range(n)], set(unsafe)), budget=n, **kw)


def _square(optimizer, seed, unsafe, n=12, plan="paper-simultaneous"):
    return _record(plan, optimizer, seed, _evaluations([2.0 + i for i in range(n)], set(unsafe)), budget=n, **SQUARE)


#: staged runs fly 0-1 unsafe evaluations, square runs 3-6 of which the first 6 evaluations hold 0-1.
STAGED_UNSAFE = [(), (2,), (), (), (4,)]
SQUARE_UNSAFE = [(7, 8, 9), (1, 7, 8, 10), (6, 7, 8, 9, 10, 11), (0, 9, 10), (6, 8, 11)]


def _grid(optimizer="random"):
    recs = [_staged(optimizer, s, u) for s, u in enumerate(STAGED_UNSAFE)]
    recs += [_square(optimizer, s, u) for s, u in enumerate(SQUARE_UNSAFE)]
    return recs


def test_staging_against_the_square_is_scipys_rank_sum_of_the_runs_unsafe_counts():
    comps = risk_comparisons(load_runs(_grid()))
    by_basis = {c.basis_label: c for c in comps}
    assert set(by_basis) == {WHOLE, "equal counts (first 6 evaluations)"}
    staged = [len(u) for u in STAGED_UNSAFE]
    whole = [len(u) for u in SQUARE_UNSAFE]
    first6 = [sum(i < 6 for i in u) for u in SQUARE_UNSAFE]
    for basis, other in ((WHOLE, whole), ("equal counts (first 6 evaluations)", first6)):
        t = by_basis[basis].test
        assert t.p_value == pytest.approx(permutation_p(staged, other), rel=1e-12)
        assert (t.median_a, t.median_b) == (0.0, float(sorted(other)[2]))
    # the whole campaign: every staged run below every square run; within the first 6, alike
    assert by_basis[WHOLE].side == "staged" and by_basis[WHOLE].test.a_better == 1.0
    assert by_basis["equal counts (first 6 evaluations)"].side == "alike"


def test_the_side_follows_the_direction_when_the_square_flies_fewer():
    recs = [_staged("tpe", s, (0, 1, 2, 3)) for s in range(5)] + [_square("tpe", s, ()) for s in range(5)]
    (whole, _) = risk_comparisons(load_runs(recs))
    assert whole.side == "other" and whole.test.a_better == 0.0


def test_a_plan_with_a_specification_is_compared_only_to_a_square_plan_with_one():
    recs = _grid()
    recs += [_record("paper-staged-spec", "random", s,
                     _evaluations([2.0] * 6, set(), set(range(6)), "overshoot<=10"), spec=("overshoot <= 10",))
             for s in range(3)]
    pairs = {(c.staged_plan, c.other_plan) for c in risk_comparisons(load_runs(recs))}
    assert pairs == {("paper-staged", "paper-simultaneous")}


def test_runs_not_judged_are_left_out():
    recs = _grid()
    recs[0] = _strip_envelopes(recs[0])
    (whole, _) = risk_comparisons(load_runs(recs))
    assert (whole.test.n_a, whole.test.n_b) == (4, 5)


def test_the_verdict_lists_each_optimiser_on_its_side():
    recs = _grid("random") + [_staged("tpe", s, (0, 1, 2, 3)) for s in range(5)] + [_square("tpe", s, ()) for s in range(5)]
    t = risk_verdict_table(risk_comparisons(load_runs(recs)))
    row = next(r for r in t.records() if r["basis"] == WHOLE)
    assert row["staged"].startswith("random (p ") and row["other"].startswith("tpe (p ")
    assert row["alike"] is None


def test_leaders_rank_by_median_unsafe_count_and_test_each_against_the_fewest():
    recs = [_staged("bo", s, ()) for s in range(4)] + [_staged("tpe", s, (0, 1)) for s in range(4)]
    recs += [_staged("random", s, (0, 1, 2, 3, 4)) for s in range(4)]
    t = risk_leaders_table(load_runs(recs))
    rows = t.records()
    assert [(r["rank"], r["optimizer"], r["median"]) for r in rows] == [(1, "bo", 0.0), (2, "tpe", 2.0),
                                                                         (3, "random", 5.0)]
    assert rows[0]["p_value"] is None
    for r, counts in zip(rows[1:], ([2] * 4, [5] * 4)):
        assert r["p_value"] == pytest.approx(permutation_p([0] * 4, counts), rel=1e-12)
        assert r["leader_fewer"].value == 1.0
    assert all(math.isfinite(r["mean"]) for r in rows)


def test_the_report_shows_the_risk_verdict_and_writes_its_tables(tmp_path, no_design):
    import csv

    from benchmarks.report import build_report
    from benchmarks.store import RecordStore

    store = RecordStore(tmp_path)
    for rec in _grid("random"):
        store.write(rec)
    build_report(tmp_path, figures=False, html=False, fly=False)
    md = (tmp_path / "summary.md").read_text().split("## Safety and the specification", 1)[1].split("\n## ", 1)[0]
    assert "Does staging lower the risk?" in md and "Which optimiser flies fewest unsafe evaluations?" in md
    with open(tmp_path / "unsafe_staged_vs_simultaneous.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    staged = [len(u) for u in STAGED_UNSAFE]
    whole = [len(u) for u in SQUARE_UNSAFE]
    row = next(r for r in rows if r["basis"] == WHOLE)
    assert float(row["p-value"]) == pytest.approx(permutation_p(staged, whole), rel=1e-12)
    with open(tmp_path / "unsafe_verdict.csv", newline="") as f:
        verdict = {r["basis"]: r for r in csv.DictReader(f)}
    assert verdict[WHOLE]["staged fewer unsafe"].startswith("random")

"""The landscape of the simultaneous plan: how rare completing gains are, and what the rest says.

Run ``python -m benchmarks.square_landscape [--n 6000] [--seed 5] [--out FILE.json]``. It flies
``--n`` gain sets drawn uniformly from the paper's 18-D box on the tuning square (100 s cap, the
``paper-simultaneous`` stage's task) in batched kernel calls and prints:

* the fraction that completes the square, and the fraction below the paper's 6e21, with Wilson
  95 % intervals, and the implied chance that random search finds one completing gain set in
  1,000 evaluations;
* the distribution of ln eTxIAE of the episodes that do not complete (about 100 + ln of the
  final error: the cost of an unfinished episode measures how close the vehicle sits to its
  *current* waypoint at the cap, not how far along the path it got);
* per gain, the Spearman correlation of the gain with ln eTxIAE among the unfinished episodes,
  beside the range of that gain (unit-box coordinates) among the completing ones. A gain whose
  correlation points away from the completing range is a gain on which the unfinished plateau
  leads a model-based optimiser away from the completing region;
* how many waypoints the episodes pass (the cost does not reward them: among the unfinished,
  the Spearman correlation of waypoints passed with ln eTxIAE);
* a recombination probe (``--children`` per block; 0 skips it): the draws are cut into blocks
  of 200, and two-point crossovers of each block's 10 best (a contiguous, cyclic run of the
  18 gains from one parent, the rest from another, as in Nevergrad's TwoPointsDE) are flown;
  the fraction that completes, with its Wilson interval, says how much of a completing gain set
  the best unfinished ones already hold in pieces.

This is the measurement behind the README's account of why every optimiser finds the
simultaneous plan hard; it involves no optimiser.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

from benchmarks.provenance import provenance
from benchmarks.stats import wilson_interval
from tuners.paper import PATH_THRESHOLD
from tuners.plans import get_plan
from uuv_envs import SEARCH_BOX, simulate_batch
from uuv_envs.gains import GAIN_LABELS


def two_point_crossovers(pool: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` children of random pairs of ``pool`` rows: a cyclic segment of random start and
    length (1 to d - 1) from the second parent, the rest from the first."""
    k, d = pool.shape
    a = rng.integers(0, k, size=n)
    b = (a + rng.integers(1, k, size=n)) % k
    start = rng.integers(0, d, size=n)
    length = rng.integers(1, d, size=n)
    pos = (np.arange(d)[None, :] - start[:, None]) % d
    return np.where(pos < length[:, None], pool[b], pool[a])


def run(n: int = 6000, seed: int = 5, chunk: int = 500, children: int = 300) -> dict:
    """Sample, fly and summarise (see the module docstring)."""
    import gymnasium as gym

    import uuv_envs  # noqa: F401 - registers the environments

    stage = get_plan("paper-simultaneous").stages[0]
    task = gym.make(stage.env_id, **stage.env_kwargs).unwrapped.task  # the stage's own task
    lo, hi = SEARCH_BOX[:, 0], SEARCH_BOX[:, 1]
    u = np.random.default_rng(seed).random((n, 18))
    lc, done, wp = np.empty(n), np.empty(n, bool), np.empty(n, int)
    for s in range(0, n, chunk):
        b = simulate_batch(lo + (hi - lo) * u[s : s + chunk], task)
        lc[s : s + chunk] = b.log_cost
        done[s : s + chunk] = b.completed
        wp[s : s + chunk] = b.waypoints_reached
    k = int(done.sum())
    hit = int((lc < math.log(PATH_THRESHOLD)).sum())
    p = k / n
    rest = ~done
    rows = []
    for i, label in enumerate(GAIN_LABELS):
        rho = float(spearmanr(u[rest, i], lc[rest]).statistic)
        rng_c = (float(u[done, i].min()), float(u[done, i].max())) if k else (math.nan, math.nan)
        rows.append({"gain": label, "spearman_unfinished": rho, "completing_unit_range": rng_c})
    probe = None
    if children:
        rng = np.random.default_rng(seed + 1)
        kids_done, n_kids = 0, 0
        per_block = []
        for s in range(0, n - 199, 200):
            block = np.arange(s, s + 200)
            pool = u[block[np.argsort(lc[block], kind="stable")[:10]]]
            kids = two_point_crossovers(pool, children, rng)
            c = int(np.asarray(simulate_batch(lo + (hi - lo) * kids, task).completed).sum())
            per_block.append(c)
            kids_done += c
            n_kids += children
        probe = {
            "blocks": len(per_block),
            "children_per_block": children,
            "completed": kids_done,
            "completed_fraction": kids_done / n_kids,
            "completed_interval": wilson_interval(kids_done, n_kids),
            "blocks_with_a_completer": int(sum(c > 0 for c in per_block)),
            "completed_per_block": per_block,
        }
    return {
        "n": n,
        "seed": seed,
        "cap_s": task.max_duration_s,
        "completed": k,
        "completed_interval": wilson_interval(k, n),
        "below_6e21": hit,
        "below_6e21_interval": wilson_interval(hit, n),
        "p_random_finds_one_in_1000": 1.0 - (1.0 - p) ** 1000,
        "unfinished_log_cost_quantiles": dict(
            zip(("0", "0.01", "0.1", "0.5", "0.9", "1"), np.quantile(lc[rest], [0, 0.01, 0.1, 0.5, 0.9, 1]).round(3).tolist())
        ),
        "completing_log_costs": np.sort(lc[done]).round(2).tolist(),
        "gains": rows,
        "waypoints_passed_counts": np.bincount(wp, minlength=9).tolist(),
        "spearman_waypoints_ln_cost_unfinished": float(spearmanr(wp[rest], lc[rest]).statistic),
        "recombination_probe": probe,
        "provenance": provenance(),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks.square_landscape", description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=6000, help="gain sets (default 6000)")
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--children", type=int, default=300, help="crossover children per block of 200 (0 skips the probe)")
    ap.add_argument("--out", type=Path, default=None, help="also write the figures to this JSON file")
    a = ap.parse_args(argv)
    if a.n < 1:
        ap.error(f"--n must be at least 1, got {a.n}")
    if a.children < 0:
        ap.error(f"--children must be at least 0, got {a.children}")
    r = run(a.n, a.seed, children=a.children)
    lo_c, hi_c = r["completed_interval"]
    print(f"{r['n']} uniform gain sets in the paper's box, square with a {r['cap_s']:g} s cap (seed {r['seed']})")
    print(f"completed: {r['completed']} ({r['completed'] / r['n']:.4%}, Wilson 95 % [{lo_c:.4%}, {hi_c:.4%}])")
    lo_h, hi_h = r["below_6e21_interval"]
    print(f"below 6e21: {r['below_6e21']} (Wilson 95 % [{lo_h:.4%}, {hi_h:.4%}])")
    print(f"chance that 1000 random evaluations find one completing gain set: {r['p_random_finds_one_in_1000']:.2f}")
    print(f"ln eTxIAE of the unfinished, quantiles: {r['unfinished_log_cost_quantiles']}")
    print(f"ln eTxIAE of the completing: {r['completing_log_costs']}")
    print("gain       Spearman(gain, ln cost | unfinished)   completing range (unit box)")
    for row in r["gains"]:
        a_, b_ = row["completing_unit_range"]
        print(f"{row['gain']:10s} {row['spearman_unfinished']:+.2f}                                  [{a_:.2f}, {b_:.2f}]")
    print(f"waypoints passed (0..8): {r['waypoints_passed_counts']}")
    print(f"Spearman(waypoints passed, ln cost | unfinished): {r['spearman_waypoints_ln_cost_unfinished']:+.3f}")
    pr = r["recombination_probe"]
    if pr:
        lo_p, hi_p = pr["completed_interval"]
        print(
            f"two-point crossovers of the 10 best of each block of 200: {pr['completed']} of "
            f"{pr['blocks'] * pr['children_per_block']} complete ({pr['completed_fraction']:.3%}, Wilson 95 % "
            f"[{lo_p:.3%}, {hi_p:.3%}]); blocks with a completer: {pr['blocks_with_a_completer']} of {pr['blocks']}"
        )
    if a.out:
        a.out.write_text(json.dumps(r, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

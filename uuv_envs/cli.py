"""``uuv-envs``: evaluate a gain set on every environment and print a table of costs.

By default the paper's manual gains (docs/model.md section 5.2) are evaluated on each registered environment
in its paper context (the loops an environment does not tune come from its ``base_gains``
default) and one PNG figure per environment is written.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from pathlib import Path

import gymnasium as gym
import numpy as np

import uuv_envs  # noqa: F401  (registers the environments)
from uuv_envs.envs import ENV_IDS
from uuv_envs.fileio import atomic_write_json
from uuv_envs.gains import GAIN_LABELS, MANUAL_GAINS

__all__ = ["main", "evaluate_all"]


def evaluate_all(gains: np.ndarray, *, square_cap_s: float = 300.0, out: Path | None = None) -> list[dict]:
    """Run ``gains`` once on every environment; return one row per environment.

    Each row holds ``env``, ``cost``, ``log_cost``, ``completed``, ``completion_time_s``,
    ``crashed`` and ``wall_ms``; with ``out`` a PNG of each episode is saved there. In the JSON
    file non-finite numbers (an unfinished square's completion time) are the strings "inf".
    """
    from uuv_envs.plotting import save_trail

    rows = []
    for env_id in ENV_IDS:
        kwargs = {"record_trail": out is not None}
        if env_id == "UUVSquare":
            kwargs["max_duration_s"] = square_cap_s
        env = gym.make(env_id, record_timing=True, **kwargs)
        base = env.unwrapped
        env.reset(seed=0)
        action = gains[base.slots]
        _, _, _, _, info = env.step(action)
        rows.append(
            {
                "env": env_id,
                "cost": info["cost"],
                "log_cost": info["log_cost"],
                "completed": bool(info["completed"]),
                "completion_time_s": info["completion_time"],
                "crashed": bool(info["crashed"]),
                "wall_ms": 1e3 * float(info["wall_time"]),
            }
        )
        if out is not None:
            save_trail(out / f"{env_id}.png", info["trail"], base.task, title=f"{env_id}, manual gains")
        env.close()
    return rows


def _table(rows: list[dict]) -> str:
    head = f"{'environment':<14} {'cost':>12} {'ln cost':>9} {'completed':>9} {'completion [s]':>15} {'wall [ms]':>10}"
    lines = [head, "-" * len(head)]
    for r in rows:
        ct = "-" if not math.isfinite(r["completion_time_s"]) else f"{r['completion_time_s']:.2f}"
        lines.append(
            f"{r['env']:<14} {r['cost']:>12.5g} {r['log_cost']:>9.3f} {str(r['completed']):>9} {ct:>15} {r['wall_ms']:>10.2f}"
        )
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="uuv-envs", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--gains",
        type=str,
        default=None,
        help="18 comma-separated gains (x, y, z, roll, pitch, yaw; kp, ki, kd each); default: the manual gains",
    )
    parser.add_argument("--square-cap", type=float, default=300.0, help="cap of the square episode, s (default 300)")
    parser.add_argument("--out", type=Path, default=Path("runs/manual"), help="folder for the PNG figures and JSON")
    args = parser.parse_args(argv)
    if args.gains is None:
        gains = np.array(MANUAL_GAINS)
    else:
        try:
            gains = np.array([float(v) for v in args.gains.split(",")])
        except ValueError:
            parser.error(f"--gains must be 18 comma-separated numbers. Got {args.gains!r} instead.")
        if gains.shape != (18,) or not np.all(np.isfinite(gains)):
            parser.error(f"--gains must be 18 finite numbers ({', '.join(GAIN_LABELS)}). Got {args.gains!r} instead.")
    if not math.isfinite(args.square_cap) or args.square_cap <= 0:
        parser.error(f"--square-cap must be a positive number of seconds. Got {args.square_cap!r} instead.")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        parser.error(f"--out {str(args.out)!r} is not a writable folder: {exc.strerror}.")
    rows = evaluate_all(gains, square_cap_s=args.square_cap, out=args.out)
    print(_table(rows))
    finite = [{k: (v if not isinstance(v, float) or math.isfinite(v) else str(v)) for k, v in r.items()} for r in rows]
    atomic_write_json(args.out / "evaluation.json", {"gains": gains.tolist(), "rows": finite}, indent=2)
    print(f"\nfigures and evaluation.json written to {args.out}/")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

"""``uuv-bench``: compare optimisers x plans x seeds, resumably, and write the report.

``uuv-bench --optimizers gp-bo,tpe,cmaes,random,rl --plans paper-staged,paper-simultaneous
--seeds 10 --workers 2 --out results/`` runs the grid (finished runs are skipped on a rerun),
then writes ``results/summary.md``, CSV files and figures. ``uuv-bench report results/``
regenerates the report from the records alone. ``--quick`` runs small budgets and 2 seeds.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

__all__ = ["main"]

DEFAULT_OPTIMIZERS = "gp-bo,tpe,cmaes,random,rl"
DEFAULT_PLANS = "paper-staged,paper-simultaneous"


def _parse_run(argv: Sequence[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(prog="uuv-bench", description=__doc__.splitlines()[0])
    p.add_argument("--optimizers", default=DEFAULT_OPTIMIZERS, help=f"comma-separated (default {DEFAULT_OPTIMIZERS}); "
                   "'module:attribute' names a user factory")
    p.add_argument("--plans", default=DEFAULT_PLANS, help=f"comma-separated (default {DEFAULT_PLANS}); or .toml paths")
    p.add_argument("--seeds", type=int, default=None, help="seeds 0..n-1 (default 10; 2 with --quick)")
    p.add_argument("--workers", type=int, default=2, help="local worker processes (default 2)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address tcp://HOST:PORT (needs the 'dask' extra)")
    p.add_argument("--out", type=Path, default=Path("results"), help="output folder (default results/)")
    p.add_argument("--quick", action="store_true", help="small budgets (x0.05) and 2 seeds: a few minutes")
    p.add_argument("--budget-scale", type=float, default=None, help="multiply every stage budget (default 1)")
    p.add_argument("--options", default=None, help="JSON object: optimizer name -> its options")
    p.add_argument("--no-retry-failed", action="store_true", help="do not rerun runs recorded as failed")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    return p.parse_args(argv), p


def _check(args: argparse.Namespace, parser: argparse.ArgumentParser):
    """Validate everything before any run starts; returns (specs, store, client)."""
    import math

    from benchmarks.execute import connect_scheduler
    from benchmarks.grid import QUICK_SCALE, make_grid
    from benchmarks.store import RecordStore
    from tuners.optimizer import check_optimizer_name
    from tuners.plans import get_plan

    seeds = args.seeds if args.seeds is not None else (2 if args.quick else 10)
    if seeds < 1:
        parser.error(f"--seeds must be an int >= 1. Got {seeds} instead.")
    if args.workers < 1:
        parser.error(f"--workers must be an int >= 1. Got {args.workers} instead.")
    scale = args.budget_scale if args.budget_scale is not None else (QUICK_SCALE if args.quick else 1.0)
    if not (math.isfinite(scale) and scale > 0):
        parser.error(f"--budget-scale must be a number > 0. Got {scale} instead.")
    optimizers = [o.strip() for o in args.optimizers.split(",") if o.strip()]
    plans = [p.strip() for p in args.plans.split(",") if p.strip()]
    if not optimizers or not plans:
        parser.error("--optimizers and --plans must each name at least one entry.")
    for o in optimizers:
        if ":" in o:  # a user factory: it must import
            import importlib

            mod, _, attr = o.partition(":")
            try:
                getattr(importlib.import_module(mod), attr)
            except (ImportError, AttributeError) as exc:
                parser.error(f"--optimizers entry {o!r} cannot be imported: {exc}.")
            continue
        try:
            check_optimizer_name(o)
        except ValueError as exc:
            parser.error(str(exc))
    if "rl" in optimizers:
        try:
            import stable_baselines3  # noqa: F401
        except ImportError:
            parser.error("--optimizers includes 'rl', which needs the 'rl' extra (stable-baselines3 and torch).")
    for p in plans:
        try:
            get_plan(p)
        except ValueError as exc:
            parser.error(str(exc))
    options = {}
    if args.options:
        try:
            options = json.loads(args.options)
        except json.JSONDecodeError as exc:
            parser.error(f"--options must be a JSON object of optimizer -> options. Got {args.options!r} ({exc.msg}).")
        if not isinstance(options, dict) or not all(isinstance(v, dict) for v in options.values()):
            parser.error(f"--options must be a JSON object of optimizer -> options. Got {args.options!r} instead.")
        from uuv_envs.validation import did_you_mean

        for name, opts in options.items():
            if name not in optimizers:
                parser.error(
                    f"--options names {name!r}, which is not among --optimizers ({', '.join(optimizers)})."
                    + did_you_mean(name, optimizers)
                )
            try:  # catch bad option names or values now, not in every run
                from benchmarks.grid import _resolve_optimizer
                from tuners.optimizer import check_options

                check_options(_resolve_optimizer(name), opts)
            except (TypeError, ValueError) as exc:
                parser.error(f"--options for {name!r} are not accepted: {exc}")
    store = RecordStore(args.out)
    try:
        store.ensure_writable()
    except OSError as exc:
        parser.error(f"--out {str(args.out)!r} is not a writable folder: {exc.strerror or exc}.")
    client = None
    if args.scheduler:
        try:
            client = connect_scheduler(args.scheduler)
        except ValueError as exc:
            parser.error(str(exc))
    specs = make_grid(optimizers, plans, seeds, budget_scale=scale, options=options)
    return specs, store, client


def _run(argv: Sequence[str]) -> int:
    from benchmarks.execute import pending, run_grid
    from benchmarks.report import build_report

    args, parser = _parse_run(argv)
    specs, store, client = _check(args, parser)
    todo = pending(specs, store, retry_failed=not args.no_retry_failed)
    print(f"uuv-bench: {len(specs)} runs in the grid, {len(specs) - len(todo)} already finished, {len(todo)} to run "
          f"({'Dask ' + args.scheduler if client else f'{args.workers} local workers'}); records in {store.folder}/")
    t0 = time.perf_counter()
    bar = None
    if not args.no_progress and todo:
        from tqdm.auto import tqdm

        bar = tqdm(total=len(todo), unit="run", desc="uuv-bench")

    def on_record(rec):
        if bar is not None:
            s = rec["spec"]
            bar.set_postfix_str(f"{s['plan']}/{s['optimizer']}/seed{s['seed']}: {rec['status']}", refresh=False)
            bar.update(1)

    try:
        new = run_grid(todo, store, workers=args.workers, client=client, on_record=on_record)
    finally:
        if bar is not None:
            bar.close()
        if client is not None:
            client.close()
    failed = [r for r in new if r["status"] != "ok"]
    path = build_report(args.out)
    print(f"{len(new)} runs in {time.perf_counter() - t0:.1f} s ({len(failed)} failed); report: {path}")
    for r in failed:
        print(f"  failed: {r['key']}: {r.get('error')}")
    return 0


def _report(argv: Sequence[str]) -> int:
    from benchmarks.report import build_report

    p = argparse.ArgumentParser(prog="uuv-bench report", description="Regenerate the report from the run records.")
    p.add_argument("folder", type=Path, help="a benchmark output folder (holding records/)")
    args = p.parse_args(argv)
    if not (args.folder / "records").is_dir():
        p.error(f"{str(args.folder)!r} holds no records/ folder; run uuv-bench --out {args.folder} first.")
    if not os.access(args.folder, os.W_OK):
        p.error(f"{str(args.folder)!r} is not writable.")
    print(build_report(args.folder))
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] == "report":
        return _report(argv[1:])
    return _run(argv)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

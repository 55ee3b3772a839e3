"""``uuv-tune``: run a tuning plan with one optimiser, write a JSON record and figures.

Example: ``uuv-tune --plan paper-staged --optimizer gp-bo --seed 0 --out runs/``

The run folder is ``<out>/<plan>_<optimizer>_seed<seed>_<hash>``, the hash over the options,
the budget scale and the closing cap, so that other options never overwrite a run. Each stage
is written to ``stages/<stage>.json`` in it as soon as it finishes; Ctrl-C (SIGINT) or SIGTERM
ends the run with exit code 130 and a message, and the same command run again resumes from the
finished stages. Nothing is left behind by a run stopped before its first stage finished.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
from collections.abc import Sequence
from pathlib import Path

from tuners.checkpoint import StageStore, run_folder_name
from tuners.optimizer import check_optimizer_name, check_options, optimizer_names
from tuners.plans import check_plan, get_plan, plan_names

__all__ = ["main", "INTERRUPTED"]

#: Exit code of an interrupted run (SIGINT or SIGTERM), as a shell reports Ctrl-C.
INTERRUPTED = 130


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised in the main thread like a Ctrl-C."""


def _on_sigterm(signum, frame):  # pragma: no cover - exercised through a subprocess
    raise _Terminated


def _make_folder(path: Path) -> list[Path]:
    """Create ``path`` and its missing parents; returns the folders created, deepest first."""
    created = []
    p = path
    while not p.exists():
        created.append(p)
        if p.parent == p:
            break
        p = p.parent
    path.mkdir(parents=True, exist_ok=True)
    return created


def _remove_if_empty(folders: list[Path]) -> None:
    """Remove the folders this run created, deepest first, as long as they are empty."""
    for f in folders:
        if not f.exists():
            continue
        try:
            f.rmdir()
        except OSError:  # not empty (or not ours to remove): keep it and its parents
            break


def _options(text: str | None) -> dict:
    if not text:
        return {}
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(
            f"--options must be a JSON object, e.g. '{{\"transform\": \"log\"}}'. Got {text!r} ({exc.msg})."
        ) from None
    if not isinstance(value, dict):
        raise ValueError(f"--options must be a JSON object. Got {text!r} instead.")
    return value


def _summary(result) -> str:
    head = (
        f"{'stage':<8} {'evals':>6} {'best cost':>12} {'threshold':>10} {'reached':>8} "
        f"{'sim [s]':>8} {'opt [s]':>8} {'stop':>10}"
    )
    lines = [head, "-" * len(head)]
    for s in result.stages:
        thr = "-" if s.cost_threshold is None else f"{s.cost_threshold:.4g}"
        lines.append(
            f"{s.stage:<8} {s.n_evaluations:>6} {s.best_cost:>12.5g} {thr:>10} {str(s.threshold_reached):>8} "
            f"{s.sim_time_s:>8.2f} {s.opt_time_s:>8.2f} {s.stop_reason:>10}"
        )
    lines.append(
        f"{'total':<8} {result.n_evaluations:>6} {'':>12} {'':>10} {'':>8} {result.sim_time_s:>8.2f} "
        f"{result.opt_time_s:>8.2f}   wall {result.wall_time_s:.1f} s"
    )
    if result.closing:
        lines.append("")
        lines.append(f"closing square evaluation (cap {result.closing[0].cap_s:g} s):")
        for c in result.closing:
            t = f"{c.completion_time_s:.2f} s" if c.completed else "not completed"
            lines.append(f"  {c.label:<7} eTxIAE {c.cost:.4g}  (ln {c.log_cost:.2f}), completion {t}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``uuv-tune``; returns 0, or :data:`INTERRUPTED` after SIGINT/SIGTERM (argparse exits with 2).

    ``uuv-tune analyze ...`` and ``uuv-tune propose ...`` run the coupling analysis and the plan
    proposal (:mod:`tuners.analyze_cli`, extra ``analysis``).
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] in ("analyze", "propose"):
        from tuners import analyze_cli

        return (analyze_cli.analyze_main if argv[0] == "analyze" else analyze_cli.propose_main)(argv[1:])
    parser = argparse.ArgumentParser(
        prog="uuv-tune",
        description=__doc__.splitlines()[0],
        epilog="subcommands: 'uuv-tune analyze --help' (loop coupling), 'uuv-tune propose --help' (a plan from it)",
    )
    parser.add_argument("--plan", default="paper-staged", help=f"{', '.join(plan_names())} or a .toml plan file")
    parser.add_argument("--optimizer", default="gp-bo", help=", ".join(optimizer_names()))
    parser.add_argument("--seed", type=int, default=0, help="run seed (default 0)")
    parser.add_argument("--out", type=Path, default=Path("runs"), help="output folder (default runs/)")
    parser.add_argument("--workers", type=int, default=1, help="processes for independent stages (default 1)")
    parser.add_argument("--budget-scale", type=float, default=1.0, help="multiply every stage budget (quick runs)")
    parser.add_argument("--options", default=None, help="backend options as JSON, e.g. '{\"transform\": \"log\"}'")
    parser.add_argument("--closing-cap", type=float, default=300.0, help="cap of the closing square run, s")
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")
    args = parser.parse_args(argv)
    try:
        plan = get_plan(args.plan)
        optimizer = check_optimizer_name(args.optimizer)
        options = _options(args.options)
        if args.seed < 0:
            raise ValueError(f"--seed must be >= 0. Got {args.seed} instead.")
        if args.workers < 1:
            raise ValueError(f"--workers must be >= 1. Got {args.workers} instead.")
        if not (math.isfinite(args.closing_cap) and args.closing_cap > 0):
            raise ValueError(f"--closing-cap must be > 0 s. Got {args.closing_cap} instead.")
        if args.budget_scale != 1.0:
            plan = plan.with_budget_scale(args.budget_scale)
        check_options(optimizer, options)
        check_plan(plan)
    except (TypeError, ValueError, ImportError) as exc:
        parser.error(str(exc))
    name = run_folder_name(
        plan.name, optimizer, args.seed, options=options, budget_scale=args.budget_scale, closing_cap_s=args.closing_cap
    )
    run_dir = args.out / name
    store = StageStore(run_dir)
    fresh: list[str] = []
    resumed: list[str] = []

    def on_stage(result, was_resumed: bool) -> None:
        (resumed if was_resumed else fresh).append(result.stage)

    previous_int = signal.getsignal(signal.SIGINT)
    try:  # from here on SIGTERM ends the run like Ctrl-C
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    except ValueError:  # not the main thread: SIGTERM keeps its handler
        previous = None
    created: list[Path] = []
    try:
        try:
            created = _make_folder(run_dir)
            probe = run_dir / ".write-test"
            probe.write_text("")
            probe.unlink()
        except OSError as exc:
            _remove_if_empty(created)
            parser.error(f"--out {str(args.out)!r} is not a writable folder: {exc.strerror}.")
        earlier = [s.name for s in plan.stages if s.name in store.finished()]
        if earlier:
            print(f"uuv-tune: resuming in {run_dir}/ (stored stages: {', '.join(earlier)})", flush=True)

        from tuners.runner import run_plan

        result = run_plan(
            plan,
            optimizer,
            seed=args.seed,
            workers=args.workers,
            options=options,
            progress=not args.no_progress,
            closing_cap_s=args.closing_cap,
            checkpoint=run_dir,
            on_stage=on_stage,
        )
    except KeyboardInterrupt as exc:
        if previous is not None:  # a second Ctrl-C must not break the clean-up
            signal.signal(signal.SIGINT, signal.SIG_IGN)
            signal.signal(signal.SIGTERM, signal.SIG_IGN)
        what = "SIGTERM" if isinstance(exc, _Terminated) else "SIGINT"
        kept = [s.name for s in plan.stages if s.name in store.finished()]
        print(file=sys.stderr)
        if kept:
            print(
                f"uuv-tune: interrupted ({what}). {len(kept)} of {len(plan.stages)} stages are saved in "
                f"{store.folder}/ ({', '.join(kept)}); run the same command again to resume from them.",
                file=sys.stderr,
            )
        else:
            _remove_if_empty([run_dir / "stages", *created])
            print(f"uuv-tune: interrupted ({what}) before any stage finished; nothing was saved.", file=sys.stderr)
        return INTERRUPTED
    except BaseException:
        if not store.finished():
            _remove_if_empty([run_dir / "stages", *created])
        raise
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
            signal.signal(signal.SIGINT, previous_int)

    from tuners.figures import save_run_figures

    path = result.save(run_dir / "result.json")
    figures = save_run_figures(result, run_dir)
    print()
    print(_summary(result))
    if resumed:
        print(f"\nresumed: {', '.join(resumed)} loaded from {store.folder}/, not rerun")
    print(f"\nwrote {path} and {', '.join(p.name for p in figures)} in {run_dir}/")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

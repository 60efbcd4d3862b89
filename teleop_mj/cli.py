"""Command line: ``teleop-mj run | plot | bench | analyze``.

Exit status: 0 success, 1 a run that diverged (the trace so far is written), 2 bad input
(one line on stderr naming the field; nothing is written).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path
from typing import Any

from teleop_mj.config import Scenario, ScenarioError, dump_scenario, load_scenario

EXIT_DIVERGED = 1
EXIT_BAD_INPUT = 2


def gain_warnings(sc: Scenario) -> list[str]:
    """Observer gains against eqs. 39-40 and k_g against eq. 21 (warnings, not errors)."""
    from teleop_mj.analysis.daly import kg_check, observer_gain_check

    msgs = []
    for name in ("master", "slave"):
        obs = getattr(sc, name).observer
        if obs.f_plus is not None:
            for m in observer_gain_check(obs.alpha, obs.lam, obs.f_plus, obs.p):
                msgs.append(f"{name}.observer: {m}")
    for m in kg_check(sc.slave.k_g, sc.slave.observer.alpha, sc.master.observer.alpha, sc.n, 1e-9):
        msgs.append(f"slave.k_g: {m}")
    return msgs


def _summary(metrics: dict[str, Any], wall: float, result: Any) -> str:
    pu = result.meta.get("position_unit", "m")
    fu = result.meta.get("force_unit", "N")
    lines = [
        f"ran {result.ticks_done}/{result.ticks_planned} ticks "
        f"({metrics['sim_time_s']:.3f} s sim) in {wall:.2f} s wall"
    ]
    for ax, v in metrics["tracking"].items():
        rel = "n/a" if v["rel"] is None else f"{100 * v['rel']:.2f} %"
        lines.append(f"  tracking {ax}: rms(x_s - x_m^d1) = {v['rms_m']:.4g} {pu} ({rel} of range)")
    for ax, v in metrics["f_human"].items():
        rel = "n/a" if v["rel"] is None else f"{100 * v['rel']:.2f} %"
        lines.append(
            f"  f_human {ax}: rms err = {v['rms_N']:.4g} {fu} ({rel} of max {v['max_N']:.3g} {fu})"
        )
    for ax, v in metrics["f_env"].items():
        if ax in ("settled_samples", "free_motion_estimate_rms_N", "settled_true_rms_N"):
            continue
        if v is None:
            lines.append(f"  f_env {ax}: no settled contact force")
        else:
            lines.append(
                f"  f_env {ax}: rms err = {v['rms_N']:.4g} {fu} ({100 * v['rel']:.2f} % of max "
                f"{v['max_N']:.3g} {fu})"
            )
    c = metrics["contact"]
    lines.append(f"  contact: {c['time_s']:.3f} s, {c['transitions']} transitions")
    return "\n".join(lines)


def cmd_run(args: argparse.Namespace) -> int:
    import numpy as np

    from teleop_mj.schemes import scheme_of

    if scheme_of(args.scenario, args.set) == "lichiardopol":
        from teleop_mj.schemes.lichiardopol import run_scenario

        return run_scenario(
            args.scenario,
            args.set,
            args.out,
            args.quiet,
            chunk_ticks=args.chunk,
            rerun=args.rerun,
            spawn=args.spawn,
            connect=args.connect,
        )

    from teleop_mj import loop
    from teleop_mj.metrics import compute_metrics
    from teleop_mj.viz.progress import Progress

    sc = load_scenario(args.scenario, args.set)
    for w in gain_warnings(sc):
        print(f"warning: {w}", file=sys.stderr)
    setup = loop.build(sc)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "scenario.yaml").write_text(dump_scenario(sc))

    sink = None
    if args.rerun or args.spawn or args.connect is not None:
        from teleop_mj.viz.rerun_log import RerunSink, lower_thread_priority, open_stream

        stream = open_stream(f"teleop_mj/{sc.name}", args.rerun, args.spawn, args.connect)
        sink = RerunSink(stream, setup.meta)
        sink.start()
    progress = Progress(sc.duration, quiet=args.quiet)
    # column views into the preallocated trace (in_contact as its 0/1 float column)
    views: dict[str, np.ndarray] = {
        name: setup.trace[:, sl][:, 0] if name in ("t", "in_contact") else setup.trace[:, sl]
        for name, sl in setup.cols.items()
    }

    # Recording runs on one low-priority worker thread (chunks in order) while the compiled
    # loop (which releases the GIL) computes the next chunk; rows [k0, k1) are final once
    # their chunk has returned. The loop never waits for the recording until the end.
    pool = (
        ThreadPoolExecutor(max_workers=1, initializer=lower_thread_priority)
        if sink is not None
        else None
    )
    pending: list[Future[None]] = []

    def send_rows(k0: int, k1: int) -> None:
        assert sink is not None
        sink.send(views, k0, k1)

    def on_chunk(s: loop.Setup, k0: int, k1: int) -> None:
        if k1 > k0:
            progress.update(float(s.trace[k1 - 1, 0]))
        if pool is not None and k1 > k0:
            pending.append(pool.submit(send_rows, k0, k1))
            while pending and pending[0].done():
                pending.pop(0).result()  # a failed send stops the run here

    t0 = time.perf_counter()
    with progress:
        result = loop.run(setup, chunk_ticks=args.chunk, on_chunk=on_chunk)
        for f in pending:
            f.result()
    if pool is not None:
        pool.shutdown()
    if sink is not None:
        sink.finish()
    wall = time.perf_counter() - t0
    loop.save_trace(out / "trace.npz", result.trace, result.meta)
    metrics = compute_metrics(result.trace, result.meta)
    metrics.update(
        wall_time_s=wall,
        us_per_tick=1e6 * wall / max(1, result.ticks_done),
        diverged=result.diverged,
        message=result.message,
        gain_warnings=gain_warnings(sc),
    )
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2))
    if not args.quiet:
        print(_summary(metrics, wall, result))
        print(f"wrote {out / 'trace.npz'}, {out / 'metrics.json'}, {out / 'scenario.yaml'}")
    if result.diverged:
        print(f"error: {result.message}; trace up to there written to {out}", file=sys.stderr)
        return EXIT_DIVERGED
    return 0


def cmd_plot(args: argparse.Namespace) -> int:
    from teleop_mj.viz.plots import plot_run

    run_dir = Path(args.run_dir)
    if not (run_dir / "trace.npz").is_file():
        raise ScenarioError(f"{run_dir}: no trace.npz (run `teleop-mj run ... --out {run_dir}`)")
    for p in plot_run(run_dir):
        print(p)
    return 0


def cmd_bench(args: argparse.Namespace) -> int:
    from teleop_mj.bench import bench, format_table

    res = bench(args.scenario, steps=args.steps, repeats=args.repeats, overrides=args.set)
    if args.json:
        print(json.dumps(res))
    else:
        print(format_table([res]))
    return 0


def cmd_analyze(args: argparse.Namespace) -> int:
    from teleop_mj.schemes import scheme_of

    if scheme_of(args.scenario, args.set) == "lichiardopol":
        from teleop_mj.schemes.lichiardopol import analysis_report, load_lichiardopol

        if args.engine:
            raise ScenarioError("--engine: no engine margin search for scheme lichiardopol")
        rep = analysis_report(load_lichiardopol(args.scenario, args.set))
    else:
        from teleop_mj.analysis.report import analyze_scenario

        rep = analyze_scenario(load_scenario(args.scenario, args.set), engine=args.engine)
    if args.json:
        print(json.dumps(rep))
    else:
        for k, v in rep.items():
            print(f"{k}: {v}")
    return 0


def make_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="teleop-mj", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", help="run a scenario headless, write trace + metrics")
    r.add_argument("scenario")
    r.add_argument("--out", required=True, help="output directory")
    r.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario value (dotted key), repeatable",
    )
    r.add_argument("--rerun", metavar="FILE.rrd", help="save a Rerun recording")
    r.add_argument("--spawn", action="store_true", help="open a Rerun viewer live")
    r.add_argument(
        "--connect",
        nargs="?",
        const="",
        default=None,
        metavar="URL",
        help="stream to a running Rerun viewer (default URL if none given)",
    )
    r.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    r.add_argument("--chunk", type=int, default=20000, help="ticks per compiled chunk")
    r.set_defaults(func=cmd_run)

    p = sub.add_parser("plot", help="paper-style PNG figures of a finished run")
    p.add_argument("run_dir")
    p.set_defaults(func=cmd_plot)

    b = sub.add_parser("bench", help="time the loop against a bare mj_step")
    b.add_argument("scenario", nargs="?", default=None)
    b.add_argument("--steps", type=int, default=100000)
    b.add_argument("--repeats", type=int, default=5)
    b.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    b.add_argument("--json", action="store_true")
    b.set_defaults(func=cmd_bench)

    a = sub.add_parser("analyze", help="stability analysis of a scenario")
    a.add_argument("scenario")
    a.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a.add_argument("--engine", action="store_true", help="also find the margin in the engine")
    a.add_argument("--json", action="store_true")
    a.set_defaults(func=cmd_analyze)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = make_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except ScenarioError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT


if __name__ == "__main__":
    sys.exit(main())

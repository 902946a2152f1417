"""`assemblyrl bench`: the paper's tables from real runs (`BenchRequest`)."""

from __future__ import annotations

import argparse

from assemblyrl.cli.common import Option, add_shared, names, report


def add(sub) -> None:
    from assemblyrl.experiments.bench import BACKENDS

    bench = sub.add_parser(
        "bench", help="the paper's tables from real runs, here or on a Ray cluster"
    )
    bench.add_argument(
        "--quick", action="store_true", help="the small grid (minutes), not the full one (hours)"
    )
    add_shared(
        bench,
        out=Option(
            "the bench folder (default runs/bench, or runs/bench-quick); a rerun goes on there"
        ),
    )
    bench.add_argument("--backend", default="local", help=f"one of: {names(BACKENDS)}")
    bench.add_argument("--ray-address", help="a running Ray cluster (default: a local Ray)")
    bench.add_argument(
        "--workers", type=int, help="jobs at once (default: every CPU here or in the cluster)"
    )
    bench.add_argument(
        "--budget",
        type=float,
        metavar="MINUTES",
        help="start no job that would not end within MINUTES (by the mean time of the finished "
        "jobs of its kind); jobs in flight always finish; the rest wait for the next run",
    )
    bench.add_argument(
        "--report-only",
        action="store_true",
        help="run nothing: the report from every record in --out, those by other code too",
    )
    bench.set_defaults(handler=command)


def command(args: argparse.Namespace) -> int:
    from assemblyrl.experiments.bench import BenchRequest, BenchSummary, bench

    request = BenchRequest(
        quick=args.quick,
        out=args.out,
        backend=args.backend,
        ray_address=args.ray_address,
        workers=args.workers,
        budget_min=args.budget,
        report_only=args.report_only,
    )
    finished: list[BenchSummary] = []

    def work() -> dict:
        finished.append(bench(request))
        return finished[0].to_json()

    report(args, work, lambda result: BenchSummary(**result).text())
    return 1 if finished[0].failed else 0  # failed jobs are listed in RESULTS.md

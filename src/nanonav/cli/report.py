"""``nanonav report OUT [--html]``: re-render tables, figures and report.md from a folder's raw
rows; ``--html`` also writes report.html (sortable tables, interactive 3D path figures).

The folder is locked while it renders (:class:`~nanonav.world.files.FolderLock`, as ``nanonav
bench`` locks it): a report asked for while a benchmark is writing the folder is refused with
the holder named, instead of rendering half the rows beside the benchmark's own report.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from nanonav.cli import UsageError


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("report", help="re-render a benchmark report from its raw rows")
    p.add_argument("out", help="results folder written by `nanonav bench`")
    p.add_argument("--no-figures", action="store_true", help="tables only")
    p.add_argument("--html", action="store_true",
                   help="also write OUT/report.html: the same report as one page that opens "
                   "offline, tables sortable, 3D path figures interactive")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from nanonav.bench.report import render
    from nanonav.world.files import FolderLock

    if not Path(args.out).is_dir():  # the lock would create it
        raise UsageError(f"out: no results folder {args.out!r} (run `nanonav bench --out "
                         f"{args.out}` first)")
    with FolderLock(args.out, "out"):
        print(f"report: {render(args.out, figures=not args.no_figures)}")
        if args.html:
            from nanonav.bench.report_html import render_html

            path = render_html(args.out, figures=not args.no_figures)
            print(f"report: {path} ({path.stat().st_size / 1e6:.1f} MB)")
    return 0

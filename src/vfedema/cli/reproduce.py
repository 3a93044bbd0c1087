"""``vfedema reproduce``: the paper's analyses and the report of its numbers against ours."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from ._common import add_execution, add_no_progress, add_out, execution, name_list_type

NAME = "reproduce"
HELP = "the paper's analyses (Table II, Figs. 3-9) and a report of the paper's numbers against ours"


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_out(p, "output directory; a re-run resumes", default=Path("runs/reproduce"))
    p.add_argument(
        "--only",
        action="append",
        type=name_list_type,
        metavar="CASE,...",
        help="run only these cases (table2-paper, table2-reference, paper-vd-fast, reference-vd-fast, paper-ser-fast, "
        "reference-ser-fast, paper-vd-slow, reference-vd-slow, paper-ser-slow, reference-ser-slow); "
        "without --only, all of them (an empty list is refused)",
    )
    p.add_argument(
        "--no-error-bars",
        action="store_true",
        help="skip the reruns that give the error bars: the tissue cases with the adaptive integrator "
        "(<case>~tissue-step), and the finer-mesh reruns (together more than half the reproduction's time)",
    )
    p.add_argument(
        "--no-mesh-band",
        action="store_true",
        help="skip the reruns of Table II and the fast tissue cases on the next finer mesh (16,644 tets) that give "
        "the mesh's share of their error bars",
    )
    p.add_argument(
        "--protocol",
        choices=("warm", "paper"),
        default="warm",
        help="the voicing protocol of the reference-* tissue cases: warm starts averaging whole settled periods "
        "(the default: several times faster, within the paper-* cases' tolerances of the paper's protocol), or "
        "'paper': every run from rest, the latter half averaged, as their presets and the research code have it",
    )
    add_execution(p)
    add_no_progress(p, "no line on stderr as each case starts and ends")


def _log(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def run(args) -> int:
    from ..api import reproduce

    only = tuple(name for names in (args.only or ()) for name in names)
    md, page = reproduce(
        args.out,
        only=only,
        log=None if args.no_progress else _log,
        error_bars=not args.no_error_bars,
        mesh_band=not args.no_mesh_band,
        protocol=args.protocol,
        **execution(args),
    )
    report(md, page)
    return 0


def report(md: Path, page: Path) -> None:
    print(f"wrote {md} and {page}")

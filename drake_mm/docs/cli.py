"""The command line of ``python -m drake_mm.docs``: list the artifacts, make some or
all of them, or rewrite the tables from the stamped JSON.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from drake_mm.docs.making import make_artifact, numbers_path, write_tables
from drake_mm.docs.registry import listing, minutes, select
from drake_mm.docs.stamps import CHECKOUT, DocsError

def main(argv=None) -> int:
    """``python -m drake_mm.docs``; the exit status (0, 1 a command failed, 2 bad
    arguments)."""
    parser = argparse.ArgumentParser(
        prog="python -m drake_mm.docs",
        description="Rerun what each table and figure of README.md and docs/ comes from "
                    "and rewrite them, stamped with the commit and the date.")
    parser.add_argument("--list", action="store_true",
                        help="list the artifacts and their estimated times")
    parser.add_argument("--only", default=None, metavar="A,B",
                        help="only these artifacts (default: all; see --list)")
    parser.add_argument("--out", default="out/docs", metavar="ROOT",
                        help="where the commands write (ROOT/ARTIFACT; default out/docs)")
    parser.add_argument("--docs-root", default=None, metavar="DIR",
                        help="the tree whose README.md and docs/ are rewritten "
                             "(default: the checkout of the package)")
    parser.add_argument("--reuse", action="store_true",
                        help="take the outputs already in ROOT/ARTIFACT, run nothing")
    parser.add_argument("--tables", action="store_true",
                        help="only rewrite the tables from docs/numbers/*.json")
    parser.add_argument("--duration", type=float, default=None,
                        help="a shorter run for a trial (only with --docs-root: the "
                             "numbers are not the docs')")
    args = parser.parse_args(argv)
    try:
        artifacts = select(args.only)
    except ValueError as err:
        print(f"drake_mm.docs: {err}", file=sys.stderr)
        return 2
    if args.list:
        print(listing(artifacts))
        return 0
    docs_root = Path(args.docs_root).resolve() if args.docs_root else CHECKOUT
    if not (docs_root / "README.md").is_file() or not (docs_root / "docs").is_dir():
        print(f"drake_mm.docs: {docs_root} has no README.md and docs/ (run it from a "
              "checkout, or give --docs-root)", file=sys.stderr)
        return 2
    if args.duration is not None and (args.docs_root is None or not args.duration > 0):
        print("drake_mm.docs: --duration needs --docs-root (a trial copy) and a value > 0",
              file=sys.stderr)
        return 2
    if args.tables:
        for a in artifacts:
            if a.tables:
                for page in write_tables(a, docs_root):
                    print(f"{a.name}: {page}")
        return 0
    out_root = Path(args.out).resolve()
    print(f"{len(artifacts)} artifact(s), about {minutes(sum(a.estimate_s for a in artifacts))}"
          f" on an idle 2-core machine -> {out_root}; docs in {docs_root}", flush=True)
    status = 0
    for i, a in enumerate(artifacts, 1):
        print(f"[{i}/{len(artifacts)}] {a.name}: {a.what}", flush=True)
        start = time.perf_counter()
        try:
            record = make_artifact(a, out_root, docs_root, duration=args.duration,
                                   reuse=args.reuse,
                                   log=lambda line: print(line, flush=True))
        except (DocsError, OSError, ValueError, KeyError) as err:
            print(f"drake_mm.docs: {err} (its docs left as they were)", file=sys.stderr,
                  flush=True)
            status = 1
            continue
        print(f"  wrote {', '.join(record['files'])} and {numbers_path(Path(), a)} in "
              f"{time.perf_counter() - start:.1f} s", flush=True)
    return status

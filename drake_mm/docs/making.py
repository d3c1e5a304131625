"""Making an artifact: its commands run in a fresh output folder, its figures copied
and stamped, its numbers written to ``docs/numbers/NAME.json`` and its tables from them.
"""

from __future__ import annotations

import json
import shlex
import shutil
import subprocess
import sys
import time
from pathlib import Path

from drake_mm.docs.blocks import block_body, replace_block
from drake_mm.docs.registry import DURATION, OUT, PYTHON, Artifact
from drake_mm.docs.stamps import (CHECKOUT, NUMBERS_DIR, DocsError, make_stamp, stamp_png,
                                  stamp_svg)

def expand(template, out: Path, duration: float | None) -> list[str]:
    """A command template as argv: the placeholders filled,
    :data:`~drake_mm.docs.registry.DURATION` dropped or made ``--duration S``."""
    argv = []
    for token in template:
        if token == DURATION:
            if duration is not None:
                argv += ["--duration", repr(float(duration))]
            continue
        argv.append(token.replace(PYTHON, sys.executable).replace(OUT, str(out)))
    return argv


def _shown(argv) -> str:
    """A command as the stamp records it: the interpreter as ``python``."""
    return shlex.join(["python" if a == sys.executable else a for a in argv])


def numbers_path(docs_root: Path, artifact: Artifact) -> Path:
    """``docs/numbers/NAME.json`` under ``docs_root``."""
    return docs_root / NUMBERS_DIR / f"{artifact.name}.json"


def write_tables(artifact: Artifact, docs_root: Path) -> list[Path]:
    """Rewrite the artifact's blocks from its stamped JSON; the pages written."""
    record = json.loads(numbers_path(docs_root, artifact).read_text())
    written = []
    for table in artifact.tables:
        page = docs_root / table.page
        text = page.read_text()
        new = replace_block(text, table.marker, block_body(
            record["stamp"], artifact.name, table.render(record["data"])))
        if new != text:
            page.write_text(new)
        written.append(page)
    return written


#: The file that marks an output folder as made by this module (so it may be emptied).
SCRATCH_MARK = ".drake_mm_docs"


def _fresh_folder(out: Path) -> None:
    """An empty ``out``: a sweep would resume from old results and a stale file could
    be copied, so each artifact starts from nothing.  Only a folder this module made
    (holding :data:`SCRATCH_MARK`) or an empty one is emptied."""
    if out.exists():
        if any(out.iterdir()) and not (out / SCRATCH_MARK).is_file():
            raise DocsError(f"{out} holds files not made by python -m drake_mm.docs: give "
                            "another --out, or remove it")
        shutil.rmtree(out)
    out.mkdir(parents=True)
    (out / SCRATCH_MARK).write_text("made by python -m drake_mm.docs; emptied at each run\n")


def make_artifact(artifact: Artifact, out_root: Path, docs_root: Path, *,
                  duration: float | None = None, reuse: bool = False,
                  checkout: Path = CHECKOUT, log=print) -> dict:
    """Run an artifact's commands and write its files, JSON and tables.

    Parameters
    ----------
    artifact : Artifact
        What to make.
    out_root : Path
        Its commands write into ``out_root / artifact.name``.
    docs_root : Path
        The tree whose ``README.md`` and ``docs/`` are rewritten.
    duration : float, optional
        ``--duration S`` for the commands that take it (a trial, not for the docs).
    reuse : bool
        Take the outputs already in ``out_root / artifact.name``; run nothing.
    checkout : Path
        Where the commands run and whose commit is stamped.
    log : callable
        Progress lines.

    Returns
    -------
    dict
        The stamped record written to ``docs/numbers/NAME.json``.

    Raises
    ------
    DocsError
        A command failed or an output is missing; nothing of the artifact is written.
    """
    out = out_root / artifact.name
    argvs = [expand(c, out, duration) for c in artifact.commands]
    if not reuse:
        _fresh_folder(out)
    for argv in ([] if reuse else argvs):
        log(f"  $ {_shown(argv)}")
        start = time.perf_counter()
        stdout = (out / f"{artifact.name}.txt").open("w") if artifact.name == "identify" \
            else None
        try:
            res = subprocess.run(argv, cwd=checkout, stdout=stdout, check=False,
                                 stdin=subprocess.DEVNULL)
        except OSError as err:
            raise DocsError(f"{artifact.name}: cannot run {argv[0]}: {err}") from err
        finally:
            if stdout is not None:
                stdout.close()
        log(f"    exit {res.returncode} in {time.perf_counter() - start:.1f} s")
        if res.returncode not in artifact.exit_statuses:
            raise DocsError(f"{artifact.name}: `{_shown(argv)}` exited with status "
                            f"{res.returncode}")
    missing = [src for src, _ in artifact.copies if not (out / src).is_file()]
    if missing:
        raise DocsError(f"{artifact.name}: the commands did not write {missing} in {out}")
    data = artifact.numbers(out) if artifact.numbers is not None else None
    stamp = make_stamp([_shown(a) for a in argvs], checkout=checkout, reused=reuse)
    record = {"artifact": artifact.name, "what": artifact.what, "stamp": stamp,
              "files": [dst for _, dst in artifact.copies]
              + [t.page for t in artifact.tables], "data": data}
    for src, dst in artifact.copies:
        target = docs_root / dst
        target.parent.mkdir(parents=True, exist_ok=True)
        tmp = target.with_name(target.name + ".tmp")
        shutil.copyfile(out / src, tmp)
        if dst.endswith(".png"):
            stamp_png(tmp, stamp)
        elif dst.endswith(".svg"):
            stamp_svg(tmp, stamp)
        tmp.replace(target)
    path = numbers_path(docs_root, artifact)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=1, ensure_ascii=False, allow_nan=False)
                    + "\n")
    write_tables(artifact, docs_root)
    return record

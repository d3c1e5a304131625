"""Outputs a reader never sees half of: atomic files, staged folders, folder locks.

Files.  :func:`atomic_write` (and :func:`write_text`, :func:`write_bytes`,
:func:`save_npz`) writes ``PATH.tmp`` and renames it to ``PATH``: a file that exists
is whole; on any failure the temporary file is removed and ``PATH`` is left as it was.
An ``OSError`` becomes :class:`~drake_mm.common.errors.OutputError` naming the file.

Folders.  :class:`StagedFolder` builds a folder's new contents in a hidden sibling,
``.NAME.staging-PID``, and :meth:`StagedFolder.commit` puts them in place of the old
folder in one rename (Linux ``renameat2(RENAME_EXCHANGE)``; where the file system has
no exchange, two renames, which :func:`clean_stale` completes after a crash between
them).  Until the commit the old folder is untouched; a process killed before it
leaves the old folder as it was and a stale staging folder, which the next writer of
the folder removes (:func:`clean_stale`, under the folder's lock).  Files of the old
folder that the new contents do not own (a note the user put there) are carried over
as hard links.  The paths under a staging folder are shown (error messages) as the
destination's (:func:`shown_path`).

JSON.  :func:`write_json` / :func:`json_text` write standard JSON (RFC 8259, what
JavaScript's ``JSON.parse`` and strict parsers read): a NaN is written ``null``, an
infinity the string ``"inf"`` or ``"-inf"`` (``float()`` reads it back); see
:func:`standard_json` and :mod:`drake_mm.analysis.log_schema`.

Locks.  :func:`folder_lock` takes an exclusive ``fcntl.flock`` on ``.NAME.lock``
beside the folder (the lock file is left in place: removing it would race with the
next locker); the holder's PID, host, start time and command line are written in it.
A second process is refused at once with :class:`FolderBusy` naming the holder, or
waits (``wait=True``).  The lock is re-entrant within a process (a batch locks its
run folders up front, then each run locks its own again) and goes with the process:
a killed holder never leaves a folder locked.
"""

from __future__ import annotations

import contextlib
import ctypes
import datetime
import errno
import fcntl
import glob
import json
import math
import os
import shutil
import socket
import sys
import threading
from pathlib import Path

import numpy as np

from drake_mm.common.errors import OutputError

__all__ = [
    "FolderBusy",
    "NewFolder",
    "OutputError",
    "StagedFolder",
    "atomic_write",
    "clean_stale",
    "clean_stale_in",
    "folder_lock",
    "json_text",
    "standard_json",
    "lock_path",
    "os_reason",
    "remove_partial_writes",
    "save_npz",
    "shown_path",
    "staging_path",
    "write_bytes",
    "write_json",
    "write_text",
]

#: Temporary files being written right now (a hard exit removes them).
WRITING: set = set()


def os_reason(err: OSError) -> str:
    """The system's text of an OSError ("No space left on device")."""
    return err.strerror or str(err)


# ----------------------------------------------------------------------------
# files
# ----------------------------------------------------------------------------
def atomic_write(path, write) -> None:
    """``write(tmp)`` (tmp a Path beside ``path``), then rename tmp to ``path``.

    Parameters
    ----------
    path : the file to write.
    write : called with the temporary file's Path; writes the whole file there.

    Raises
    ------
    OutputError
        An ``OSError`` while writing or renaming, naming ``path``; the temporary file is
        removed and ``path`` is left as it was (any other exception is re-raised, with
        the same clean-up).
    """
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    WRITING.add(str(tmp))
    try:
        write(tmp)
        os.replace(tmp, path)
    except BaseException as err:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(err, OSError):
            raise OutputError(f"cannot write {shown_path(path)}: {os_reason(err)}") from err
        raise
    finally:
        WRITING.discard(str(tmp))


def write_text(path, text: str) -> None:
    """Write ``text`` to ``path`` atomically (:func:`atomic_write`)."""
    atomic_write(path, lambda tmp: tmp.write_text(text))


def write_bytes(path, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (:func:`atomic_write`)."""
    atomic_write(path, lambda tmp: tmp.write_bytes(data))


def save_npz(path, arrays: dict) -> None:
    """``np.savez`` to ``path`` atomically (never a half-written ``.npz``)."""
    def write(tmp):
        with open(tmp, "wb") as f:
            np.savez(f, **arrays)
    atomic_write(path, write)


def remove_partial_writes(folder) -> None:
    """Remove the ``*.tmp`` files directly in ``folder``: writes of :func:`atomic_write`
    cut short by a kill (call it holding the folder's lock)."""
    for tmp in Path(folder).glob("*.tmp"):
        tmp.unlink(missing_ok=True)


def standard_json(value):
    """``value`` with what standard JSON cannot hold replaced: a NaN by None (``null``),
    an infinity by the string ``"inf"`` or ``"-inf"``; numpy scalars and arrays as
    Python numbers and lists, tuples as lists (dicts and lists copied, recursively)."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    elif isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float):
        if math.isnan(value):
            return None
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        return value
    if isinstance(value, dict):
        return {k: standard_json(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [standard_json(v) for v in value]
    return value


def json_text(value, indent: int | None = 2) -> str:
    """``value`` as standard JSON text (:func:`standard_json`), with a final newline."""
    return json.dumps(standard_json(value), indent=indent, allow_nan=False) + "\n"


def write_json(path, value, indent: int | None = 2) -> None:
    """Write ``value`` to ``path`` as standard JSON (:func:`json_text`), atomically."""
    write_text(path, json_text(value, indent))


# ----------------------------------------------------------------------------
# staged folders
# ----------------------------------------------------------------------------
def staging_path(dest, pid: int | None = None) -> Path:
    """``.NAME.staging-PID`` beside ``dest``: where a process builds dest's contents."""
    dest = Path(dest)
    return dest.parent / f".{dest.name}.staging-{os.getpid() if pid is None else pid}"


def _replaced_path(dest, pid: int | None = None) -> Path:
    """``.NAME.replaced-PID``: the old folder between the two renames of a commit on a
    file system without an exchange."""
    dest = Path(dest)
    return dest.parent / f".{dest.name}.replaced-{os.getpid() if pid is None else pid}"


#: Staging folder -> its destination, for the messages (see :func:`shown_path`).
_SHOWN: dict = {}


def shown_path(path) -> Path:
    """``path`` as the user should read it: a path inside a staging folder of this
    process is shown inside the folder it will become."""
    path = Path(path)
    for staging, dest in list(_SHOWN.items()):
        if path == staging or staging in path.parents:
            return dest / path.relative_to(staging)
    return path


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap ``a`` and ``b`` in one step (Linux ``renameat2(RENAME_EXCHANGE)``); False
    where the system or the file system has no such call."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):  # an old C library
        return False
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b),
                 _RENAME_EXCHANGE) == 0:
        return True
    code = ctypes.get_errno()
    if code in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(code, os.strerror(code), str(b))


def _link_or_copy(src, dst) -> None:
    """A hard link of ``src`` at ``dst`` (no data copied), or a copy where links fail."""
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


class StagedFolder:
    """A folder's new contents, built beside it and put in place in one rename.

    Parameters
    ----------
    dest : the folder (need not exist).
    owned : ``owned(name) -> bool``: the entries of the old folder that the new
        contents replace (the run's outputs); the others are carried over by
        :meth:`commit`.  Default: every entry is owned (nothing carried over).

    Attributes
    ----------
    dest : the destination folder.
    path : the staging folder (``.NAME.staging-PID`` beside ``dest``), created by the
        constructor (an older one of this PID is removed first).
    """

    def __init__(self, dest, owned=None):
        self.dest = Path(dest)
        self.path = staging_path(self.dest)
        self._owned = owned or (lambda name: True)
        self._done = False
        try:
            self.dest.parent.mkdir(parents=True, exist_ok=True)
            if self.path.exists():
                shutil.rmtree(self.path)
            self.path.mkdir()
        except OSError as err:
            raise OutputError(f"cannot write in {self.dest.parent}: {os_reason(err)}") \
                from err
        _SHOWN[self.path] = self.dest

    def _carry_over(self) -> None:
        """Hard links in the staging folder to the old folder's entries it does not own."""
        if not self.dest.is_dir():
            return
        for entry in self.dest.iterdir():
            target = self.path / entry.name
            if self._owned(entry.name) or target.exists() or target.is_symlink():
                continue
            if entry.is_symlink() or not entry.is_dir():
                if entry.is_symlink():
                    os.symlink(os.readlink(entry), target)
                else:
                    _link_or_copy(entry, target)
            else:
                shutil.copytree(entry, target, symlinks=True, copy_function=_link_or_copy)

    def commit(self) -> None:
        """Put the staged contents in place of ``dest`` in one rename; remove the old.

        Leftover ``*.tmp`` files of the staging folder are removed first (a write that
        failed), and the old folder's entries it does not own are carried over.

        Raises
        ------
        OutputError
            The folder cannot be put in place; ``dest`` is left as it was (and the
            staging folder too: :func:`clean_stale` removes it next time).
        """
        if self._done:
            return
        try:
            remove_partial_writes(self.path)
            self._carry_over()
            if not self.dest.exists() and not self.dest.is_symlink():
                os.rename(self.path, self.dest)
            elif self.dest.is_dir() and not self.dest.is_symlink() and \
                    _exchange(self.path, self.dest):
                shutil.rmtree(self.path, ignore_errors=True)  # now the old contents
            else:  # no exchange here: two renames (clean_stale completes a crash between)
                replaced = _replaced_path(self.dest)
                os.rename(self.dest, replaced)
                os.rename(self.path, self.dest)
                if replaced.is_dir() and not replaced.is_symlink():
                    shutil.rmtree(replaced, ignore_errors=True)
                else:
                    replaced.unlink(missing_ok=True)
        except OSError as err:
            raise OutputError(f"cannot put the new {self.dest} in place: "
                              f"{os_reason(err)} (the old one is left as it was)") from err
        self._done = True
        _SHOWN.pop(self.path, None)

    def abandon(self) -> None:
        """Remove the staging folder; ``dest`` stays as it was."""
        if not self._done:
            shutil.rmtree(self.path, ignore_errors=True)
            self._done = True
        _SHOWN.pop(self.path, None)


def clean_stale(dest, *, log=None) -> list[Path]:
    """Remove what processes that died while writing ``dest`` left beside it.

    Call it holding ``dest``'s lock (:func:`folder_lock`): then no live process is
    writing there.  Stale staging folders are removed; a commit cut between its two
    renames (``dest`` missing, ``.NAME.replaced-PID`` there) is completed: the staged
    folder of that PID, whole by then, is put in place (else the old one is put back).

    Parameters
    ----------
    dest : the folder.
    log : called with one line per thing done (default: print on stderr).

    Returns
    -------
    The paths removed or moved.
    """
    dest = Path(dest)
    say = log or (lambda text: print(text, file=sys.stderr, flush=True))
    if not dest.parent.is_dir():
        return []
    done = []
    name = glob.escape(dest.name)  # a name with [ or * in it matches only itself
    for replaced in sorted(dest.parent.glob(f".{name}.replaced-*")):
        pid = replaced.name.rsplit("-", 1)[-1]
        staged = dest.parent / f".{dest.name}.staging-{pid}"
        if not dest.exists():
            source = staged if staged.is_dir() else replaced
            os.rename(source, dest)
            say(f"drake-mm: {dest}: completed the replacement cut short by process {pid} "
                f"(put {'its new' if source is staged else 'the previous'} run in place)")
            done.append(source)
        if replaced.exists():
            shutil.rmtree(replaced, ignore_errors=True)
            done.append(replaced)
    for staged in sorted(dest.parent.glob(f".{name}.staging-*")):
        pid = staged.name.rsplit("-", 1)[-1]
        if staged in _SHOWN:
            continue  # this process's own, being written
        shutil.rmtree(staged, ignore_errors=True)
        say(f"drake-mm: removed {staged}: the unfinished output of an earlier run of "
            f"{dest} (process {pid}) that did not end; {dest} is left as it was")
        done.append(staged)
    return done


def clean_stale_in(folder, names, *, log=None) -> list[Path]:
    """:func:`clean_stale` for the folders ``folder/NAME`` (NAME in ``names``, whose
    locks the caller holds) that have something stale beside them, in one listing of
    ``folder`` (a sweep's thousands of run folders).  The other names' are left: a
    live process may be writing them."""
    folder, names = Path(folder), set(names)
    if not folder.is_dir():
        return []
    dests = set()
    for entry in folder.iterdir():
        name = entry.name
        for mark in (".staging-", ".replaced-"):
            if name.startswith(".") and mark in name and entry.is_dir():
                dests.add(name[1:name.rindex(mark)])
    dests &= names
    done = []
    for dest in sorted(dests):
        done += clean_stale(folder / dest, log=log)
    return done


class NewFolder:
    """An output folder a command may create, removed again when the command fails
    before writing any result (bad input, a scheduler that never answers).

    Parameters
    ----------
    path : the folder, noted before anything creates it.

    Attributes
    ----------
    created : the folders of ``path`` (it, then its parents) that did not exist when
        noted, deepest first; empty for a folder that existed (it is never removed).
    """

    def __init__(self, path):
        self.created = []
        folder = Path(path).absolute()
        while not folder.exists() and not folder.is_symlink() and folder != folder.parent:
            self.created.append(folder)
            folder = folder.parent

    def remove(self, own=()) -> bool:
        """Remove the folders this process created, if they hold nothing else than the
        entries named in ``own`` in the folder itself (a file, or an empty folder: a
        sweep's ``sweep.json`` and ``runs/``) and ``*.tmp`` files; a parent only when
        empty.  Anything else (a run's result, a file put there meanwhile) leaves the
        folder and its parents in place.

        Returns
        -------
        Whether every folder created was removed.
        """
        for depth, folder in enumerate(self.created):
            try:
                entries = list(folder.iterdir())
                for entry in entries:
                    empty_dir = entry.is_dir() and not entry.is_symlink() and \
                        not any(entry.iterdir())
                    mine = depth == 0 and (entry.name.endswith(".tmp") or (
                        entry.name in own and (empty_dir or entry.is_file())))
                    if not mine:
                        return False
                for entry in entries:
                    if entry.is_dir() and not entry.is_symlink():
                        entry.rmdir()
                    else:
                        entry.unlink()
                folder.rmdir()
            except OSError:
                return False
        return True


# ----------------------------------------------------------------------------
# folder locks
# ----------------------------------------------------------------------------
class FolderBusy(OutputError):
    """Another process holds the lock of an output folder.

    Attributes
    ----------
    folder : the folder.
    holder : what the holder wrote in the lock file (``pid``, ``host``, ``since``,
        ``command``), or {} when it could not be read.
    """

    def __init__(self, folder, holder: dict):
        self.folder = Path(folder)
        self.holder = holder
        super().__init__(f"{self.folder} is in use by {describe_holder(holder)}: "
                         "wait for it to end, or pass --wait to start after it")


def describe_holder(holder: dict) -> str:
    """``process 1234 on node7 since 2026-12-20T11:00:00+00:00`` (what is known)."""
    if not holder.get("pid"):
        return "another process"
    text = f"process {holder['pid']}"
    if holder.get("host") and holder["host"] != socket.gethostname():
        text += f" on {holder['host']}"
    if holder.get("since"):
        text += f" (since {holder['since']})"
    return text


def lock_path(folder) -> Path:
    """``.NAME.lock`` beside ``folder``."""
    folder = Path(folder)
    return folder.parent / f".{folder.name}.lock"


def read_holder(folder) -> dict:
    """What the lock file of ``folder`` says of its holder ({} if nothing readable)."""
    try:
        data = json.loads(lock_path(folder).read_text() or "{}")
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


class _Held:
    def __init__(self, fd: int):
        self.fd, self.count = fd, 1


#: Lock file (resolved) -> the lock this process holds on it.
_HELD: dict = {}
_HELD_GUARD = threading.Lock()


def _holder_text() -> str:
    return json.dumps({
        "pid": os.getpid(), "host": socket.gethostname(),
        "since": datetime.datetime.now(datetime.timezone.utc).astimezone()
        .isoformat(timespec="seconds"),
        "command": list(sys.argv)}) + "\n"


def _busy_holder(folder) -> dict:
    """The holder's record; a holder that has just taken the lock may not have written
    it yet: read again for a short while."""
    import time

    deadline = time.monotonic() + 1.0
    holder = read_holder(folder)
    while not holder.get("pid") and time.monotonic() < deadline:
        time.sleep(0.02)
        holder = read_holder(folder)
    return holder


@contextlib.contextmanager
def folder_lock(folder, *, wait: bool = False, on_wait=None):
    """Hold the lock of ``folder`` inside (``fcntl.flock`` on ``.NAME.lock``).

    Parameters
    ----------
    folder : the output folder (need not exist; its parent is created).
    wait : block until the holder releases the lock, instead of refusing.
    on_wait : called once with the holder's record (a dict) before blocking.

    Raises
    ------
    FolderBusy
        Another process holds the lock (and ``wait`` is False).
    OutputError
        The lock file cannot be created.
    """
    path = lock_path(folder)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        key = str(path.resolve())
    except OSError as err:
        raise OutputError(f"cannot create the lock {path}: {os_reason(err)}") from err
    with _HELD_GUARD:
        held = _HELD.get(key)
        if held is not None:
            held.count += 1
    if held is None:
        try:
            fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o644)
        except OSError as err:
            raise OutputError(f"cannot create the lock {path}: {os_reason(err)}") from err
        try:
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _busy_holder(folder)
                if not wait:
                    raise FolderBusy(folder, holder) from None
                if on_wait is not None:
                    on_wait(holder)
                fcntl.flock(fd, fcntl.LOCK_EX)  # a stop signal's handler may raise here
            os.ftruncate(fd, 0)
            os.pwrite(fd, _holder_text().encode(), 0)
        except BaseException:
            os.close(fd)
            raise
        held = _Held(fd)
        with _HELD_GUARD:
            _HELD[key] = held
    try:
        yield
    finally:
        with _HELD_GUARD:
            held.count -= 1
            last = held.count == 0
            if last:
                del _HELD[key]
        if last:
            # Emptied before it is released: a reader never sees a gone holder's PID
            # as the holder.
            with contextlib.suppress(OSError):
                os.ftruncate(held.fd, 0)
            os.close(held.fd)

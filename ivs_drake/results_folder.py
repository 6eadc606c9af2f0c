"""A command's results folder (``--out DIR``): one writer at a time, and for ``run`` and
``preview`` results that are replaced whole or not at all.

The lock (:func:`lock_folder`, every command that writes ``--out``): ``PARENT/.DIR.lock``,
an ``fcntl.flock`` held from before the folder is looked at until the command exits; the
holder writes its pid and command line into the file. A second writer is refused
(:class:`FolderBusy`) naming the holder. The kernel drops the lock with its process, however
it ends (SIGKILL included); the file itself stays (removing it would let a third process
lock a file the second no longer sees).

The replace (:class:`StagedFolder`, ``run`` and ``preview``), all in DIR's parent, so that
every rename is atomic (one file system):

1. under the lock, the leftovers of a writer that was killed are cleared
   (:func:`_recover`): ``.DIR.partial-*`` removed; ``.DIR.old-*`` renamed back to DIR when
   DIR is missing (a kill between steps 4 and 5), else removed (a kill after step 5);
2. DIR is checked (:func:`check_replaceable`): missing, empty or an earlier result of the
   same command (its marker file: ``metrics.json``, ``preview.json``) is replaced; anything
   else only with ``--overwrite``; a read-only DIR never; the disk must have room for what
   the command writes (:func:`check_room`);
3. the command writes everything into ``.DIR.partial-<pid>``, a fresh folder;
4. when all is written, with SIGINT, SIGTERM and SIGHUP held back: DIR is renamed
   ``.DIR.old-<pid>`` (when it exists),
5. ``.DIR.partial-<pid>`` is renamed DIR,
6. ``.DIR.old-<pid>`` is removed.

A crash or a kill before step 4 leaves DIR as it was (and the hidden partial folder, which
the next command into DIR clears); between 4 and 5, DIR missing and the earlier results
whole in ``.DIR.old-<pid>`` (the next command into DIR puts them back); after 5, the new
results in DIR. A rename that fails (an OSError) puts DIR back before the error is raised.
An exception, SIGINT, SIGTERM or SIGHUP before step 4 removes the partial folder
(:meth:`StagedFolder.discard`): DIR keeps the earlier results exactly.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
import re
import shlex
import shutil
import signal
import sys
from pathlib import Path


class FolderBusy(ValueError):
    """Another process holds the folder's lock; the message names it."""


class FolderRefused(ValueError):
    """The folder holds files this command must not replace; the message says what."""


def lock_path(out: Path) -> Path:
    """The lock file of the results folder ``out``: ``PARENT/.NAME.lock``."""
    return out.parent / f".{out.name}.lock"


@contextlib.contextmanager
def lock_folder(out, command: str | None = None):
    """Hold the exclusive lock of the results folder ``out`` (its parent created when
    missing) for the life of the block; FolderBusy naming the holder's pid and command when
    another process holds it, ValueError when the lock file cannot be made. ``command``: what
    the lock file records (default: this process's command line)."""
    out = Path(out)
    path = lock_path(out)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as error:  # FileExistsError: a file where a folder should be
        reason = "a file is in the way" if isinstance(error, (FileExistsError,
                                                              NotADirectoryError)) \
            else error.strerror
        raise ValueError(f"{out}: cannot create its folder {out.parent} ({reason})") from None
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    except OSError as error:
        raise ValueError(f"{out}: cannot create its lock file {path} "
                         f"({error.strerror})") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as error:
            if error.errno not in (errno.EWOULDBLOCK, errno.EACCES):
                raise ValueError(f"{out}: cannot lock {path} ({error.strerror})") from None
            holder = os.pread(fd, 4096, 0).decode(errors="replace").strip() or \
                "a process that has not written its name yet"
            raise FolderBusy(f"{out}: in use by another ivs-drake ({holder}; lock "
                             f"{path}): wait for it to end, or choose another --out") from None
        try:  # who holds it, for the message of the next one (a full disk: unnamed)
            os.ftruncate(fd, 0)
            os.pwrite(fd, f"pid {os.getpid()}: {command or _command_line()}\n".encode(), 0)
        except OSError:
            pass
        yield path
    finally:
        os.close(fd)  # drops the lock


def _command_line() -> str:
    return "ivs-drake " + shlex.join(sys.argv[1:])


def check_replaceable(out: Path, marker: str, *, overwrite: bool) -> None:
    """FolderRefused unless ``out`` may be replaced whole by a command whose results folder
    holds ``marker``: ``out`` missing, an empty folder, a folder holding ``marker``, or
    anything but a file with ``overwrite``."""
    if not out.exists() and not out.is_symlink():
        return
    if not out.exists():
        raise FolderRefused(f"{out}: a symbolic link to nothing (or a loop of them)")
    if not out.is_dir():
        raise FolderRefused(f"{out}: exists and is not a folder")
    if not os.access(out, os.W_OK):  # read-only, or immutable (chattr +i: root too)
        raise FolderRefused(f"{out}: a read-only folder: it cannot be replaced (make it "
                            "writable, or choose another --out)")
    if (out / marker).exists() and not (out / marker).is_file():
        raise FolderRefused(f"{out}: its {marker} is not a file, so it is not this command's "
                            "results folder: choose another --out, or --overwrite to replace "
                            "it whole (its files are deleted)")
    if overwrite or (out / marker).is_file() or not any(out.iterdir()):
        return
    raise FolderRefused(f"{out}: holds files but no {marker}, so it is not this command's "
                        "results folder: choose another --out, or --overwrite to replace "
                        "it whole (its files are deleted)")


def check_room(out: Path, need_bytes: int, what: str) -> None:
    """FolderRefused unless the disk of ``out``'s parent has ``need_bytes`` free (what
    ``what``, e.g. "a run", writes at most)."""
    free = shutil.disk_usage(out.parent).free
    if free < need_bytes:
        raise FolderRefused(f"{out}: {free / 1e6:.2f} MB free on its disk; {what} writes up "
                            f"to about {need_bytes / 1e6:.0f} MB")


class StagedFolder:
    """The partial folder a command writes into (``path``) and its replace of ``out``
    (:meth:`commit`) or removal (:meth:`discard`); see the module's steps. Use under
    :func:`lock_folder`."""

    def __init__(self, out, marker: str, *, overwrite: bool = False, need_bytes: int = 0,
                 what: str = "the command"):
        """Steps 1-3: clear a killed writer's leftovers, check ``out``
        (:func:`check_replaceable`, and :func:`check_room` for ``need_bytes``:
        FolderRefused) and create the partial folder."""
        self.out = Path(os.path.realpath(out))
        if self.out == self.out.parent:
            raise FolderRefused(f"{out}: a file system's root cannot be a results folder")
        pid = os.getpid()
        self.path = self._sibling(f"partial-{pid}")
        self._old = self._sibling(f"old-{pid}")
        self.committed = False
        self.restored = _recover(self.out)
        check_replaceable(self.out, marker, overwrite=overwrite)
        check_room(self.out, need_bytes, what)
        self.path.mkdir()

    def _sibling(self, kind: str) -> Path:
        return self.out.parent / f".{self.out.name}.{kind}"

    def commit(self) -> None:
        """Replace ``out`` whole by the partial folder (steps 4-6), SIGINT, SIGTERM and
        SIGHUP held back until it is done."""
        held = {signal.SIGINT, signal.SIGTERM, signal.SIGHUP}
        previous = signal.pthread_sigmask(signal.SIG_BLOCK, held)
        try:
            moved = self.out.exists() or self.out.is_symlink()
            if moved:
                os.replace(self.out, self._old)
            try:
                os.replace(self.path, self.out)
            except OSError:  # the earlier results back in place, the OSError raised
                if moved:
                    os.replace(self._old, self.out)
                raise
            self.committed = True
        finally:
            signal.pthread_sigmask(signal.SIG_SETMASK, previous)
        _remove(self._old)

    def discard(self) -> None:
        """Remove the partial folder: ``out`` stays as it was."""
        _remove(self.path)


def _recover(out: Path) -> bool:
    """Clear what a killed writer of ``out`` left (step 1 of the module's steps); True when
    an earlier ``out`` was put back."""
    left = {"old": [], "partial": []}
    pattern = re.compile(rf"\.{re.escape(out.name)}\.(old|partial)-[0-9]+")
    for path in out.parent.iterdir():
        match = pattern.fullmatch(path.name)
        if match:
            left[match.group(1)].append(path)
    restored = False
    for path in sorted(left["old"], key=lambda p: p.stat().st_mtime, reverse=True):
        if not out.exists() and not out.is_symlink() and path.is_dir():
            os.replace(path, out)
            restored = True
        else:
            _remove(path)
    for path in left["partial"]:
        _remove(path)
    return restored


def _remove(path: Path) -> None:
    if path.is_symlink() or path.is_file():
        path.unlink(missing_ok=True)
    elif path.exists():
        shutil.rmtree(path, ignore_errors=True)

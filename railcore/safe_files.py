"""Writing output files that can never be written through a symbolic link (every output of the project goes
through this module).

A run folder may hold files placed there by someone else, e.g. a symbolic link ``track.log -> ~/.bashrc``: opening
such a path for writing with plain ``open(path, "w")`` (or letting numpy, meshio, matplotlib or pyarrow open it)
would overwrite the link's target. Two ways of writing are used, both immune to a link planted at any moment:

* :func:`replacing` (and :func:`open_replacing`, :func:`write_new_text`, :func:`save_figure` built on it) for
  every output written in one go, by our code or by a library that opens the path itself: the file is written
  into a private folder created next to the output by :func:`tempfile.mkdtemp` (mode 0700: no other user can
  place anything in it), then :func:`os.replace` puts the finished file under its final name. A rename replaces
  whatever entry has that name (a link included) and never follows it. A write that fails half-way leaves the
  old file (or nothing) under the name, never a partial one, and the private folder is removed in every case.
* :func:`open_new` for the logs written incrementally while a run goes on (the MCAP logs, ``track.log``), which
  must be readable, and exist, while they grow: an existing regular file is removed and the new one is created
  with ``O_CREAT | O_EXCL | O_NOFOLLOW``, so a link planted between the removal and the creation makes the
  creation fail (an :class:`UnsafeOutputError`) instead of being followed.

:func:`check_output_tree` refuses a folder that contains any symbolic link, before anything is written into it.
Not covered: a *folder* on the output path replaced by a link while the run goes on (that needs write access to
the folder above it; the run's folders are checked link-free when it starts).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

from railcore.strict import ConfigError

__all__ = ["UnsafeOutputError", "replacing", "open_replacing", "write_new_text", "save_figure", "open_new",
           "check_output_tree", "PRIVATE_PREFIX"]

#: name prefix of the private folders of :func:`replacing` (hidden; they exist only while a file is written)
PRIVATE_PREFIX = ".railcosim-write-"


class UnsafeOutputError(ConfigError):
    """An output path is a symbolic link or not a regular file: nothing is written there."""


def _check_replaceable(path: Path) -> None:
    """UnsafeOutputError if ``path`` exists and is neither a regular file nor a symbolic link (which a rename
    replaces without following)."""
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return
    if not (stat.S_ISREG(st.st_mode) or stat.S_ISLNK(st.st_mode)):
        raise UnsafeOutputError(f"{path}: exists and is not a regular file; refusing to replace it")


@contextlib.contextmanager
def replacing(path: str | Path) -> Iterator[Path]:
    """Context manager for writing the output ``path`` in one go: yields a path of the same file name inside a
    new private folder (mode 0700) in ``path``'s own folder; the caller (or a library: ``np.savetxt``,
    ``meshio.write``, ``fig.savefig``...) writes the file there, and on a normal exit it is moved onto ``path`` by
    :func:`os.replace` (an existing file or symbolic link of that name is replaced, a link never followed). On
    an exception nothing is moved: ``path`` keeps its old state (or stays absent). The private folder is removed
    in both cases. ``path``'s folder must exist.

    UnsafeOutputError: ``path`` is a folder (or another non-regular file), the writer did not create a regular
    file at the yielded path, or the entry at ``path`` cannot be replaced (e.g. another user's file in a sticky
    folder)."""
    path = Path(path)
    _check_replaceable(path)
    private = Path(tempfile.mkdtemp(prefix=PRIVATE_PREFIX, dir=path.parent))
    try:
        tmp = private / path.name
        yield tmp
        try:
            st = os.lstat(tmp)
        except FileNotFoundError:
            raise UnsafeOutputError(f"{path}: the writer created no file under its name; nothing written") from None
        if not stat.S_ISREG(st.st_mode):
            raise UnsafeOutputError(f"{path}: the writer did not create a regular file; nothing written")
        try:
            os.replace(tmp, path)
        except (IsADirectoryError, NotADirectoryError, PermissionError) as exc:
            raise UnsafeOutputError(f"{path}: cannot be replaced ({exc.strerror}); nothing written") from None
    finally:
        shutil.rmtree(private, ignore_errors=True)


@contextlib.contextmanager
def open_replacing(path: str | Path, mode: str = "wb", **kw):
    """:func:`replacing` with the file opened: yields a file object (``mode`` "wb" or "w"; ``kw`` go to
    :func:`open`, e.g. ``encoding``, ``newline``) that becomes ``path`` when the block ends without an error."""
    if mode not in ("wb", "w"):
        raise ValueError(f"open_replacing: mode must be 'wb' or 'w', got {mode!r}")
    if mode == "w":
        kw.setdefault("encoding", "utf-8")
    with replacing(path) as tmp, open(tmp, mode.replace("w", "x"), **kw) as fh:
        yield fh


def write_new_text(path: str | Path, text: str) -> Path:
    """``text`` (UTF-8) into ``path`` by :func:`replacing`. Returns ``path``."""
    with open_replacing(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return Path(path)


def save_figure(fig, path: str | Path, **kw) -> Path:
    """``fig.savefig`` into ``path`` by :func:`replacing` (the format from the suffix; ``kw`` go to savefig)."""
    path = Path(path)
    with replacing(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lstrip(".") or "png", **kw)
    return path


def _flags() -> int:
    return os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | getattr(os, "O_CLOEXEC", 0)


def open_new(path: str | Path, mode: str = "wb", **kw):
    """Open ``path`` for writing as a new file that grows while it is written (a log; ``mode`` "wb" or "w";
    ``kw`` go to :func:`os.fdopen`), replacing a regular file of that name, never following a symbolic link:
    a link at ``path`` is an UnsafeOutputError, and the file is created with ``O_CREAT | O_EXCL | O_NOFOLLOW``,
    so that a link planted after the check makes the creation fail. Outputs written in one go use
    :func:`replacing` instead."""
    if mode not in ("wb", "w"):
        raise ValueError(f"open_new: mode must be 'wb' or 'w', got {mode!r}")
    path = Path(path)
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        pass
    else:
        if stat.S_ISLNK(st.st_mode):
            raise UnsafeOutputError(f"{path}: is a symbolic link; refusing to write through it (remove it, or "
                                    "choose another output folder)")
        if not stat.S_ISREG(st.st_mode):
            raise UnsafeOutputError(f"{path}: exists and is not a regular file; refusing to replace it")
        os.unlink(path)
    try:
        fd = os.open(path, _flags(), 0o644)
    except FileExistsError:
        raise UnsafeOutputError(f"{path}: appeared while it was being created (another process writes into "
                                "this folder?); nothing written") from None
    except OSError:
        if os.path.islink(path):
            raise UnsafeOutputError(f"{path}: is a symbolic link; refusing to write through it") from None
        raise
    return os.fdopen(fd, mode, **kw)


def check_output_tree(folder: str | Path) -> None:
    """UnsafeOutputError if ``folder`` (when it exists) is not a directory or contains a symbolic link anywhere."""
    folder = Path(folder)
    if not folder.exists() and not folder.is_symlink():
        return
    if not folder.is_dir():
        raise UnsafeOutputError(f"--out {folder}: exists and is not a folder; choose another output folder")
    for root, dirs, files in os.walk(folder, followlinks=False):
        for name in dirs + files:
            p = Path(root, name)
            if p.is_symlink():
                raise UnsafeOutputError(f"{p}: a symbolic link inside the output folder; outputs are never written "
                                        "through links. Remove it or choose another output folder")

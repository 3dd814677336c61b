"""Creating output files without following symbolic links (all packages write their outputs through this).

A run folder may hold files placed there by someone else, e.g. a symbolic link ``track.log -> ~/.bashrc``: opening
such a path for writing with plain ``open(path, "w")`` would overwrite the link's target. :func:`open_new` never
does: a symbolic link at the path (or a non-regular file) is an :class:`UnsafeOutputError`; an existing regular file
is removed first (re-running into the same folder replaces it) and the new file is created with
``O_CREAT | O_EXCL | O_NOFOLLOW``, so a link placed between the check and the creation makes the creation fail
instead of being followed. :func:`check_output_tree` refuses a folder that contains any symbolic link, before
anything is written into it.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from railcore.strict import ConfigError

__all__ = ["UnsafeOutputError", "open_new", "write_new_text", "check_output_tree", "save_figure", "fresh_path"]


class UnsafeOutputError(ConfigError):
    """An output path is a symbolic link or not a regular file: nothing is written there."""


def _flags() -> int:
    return os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_NOFOLLOW", 0) | getattr(os, "O_CLOEXEC", 0)


def open_new(path: str | Path, mode: str = "wb", **kw):
    """Open ``path`` for writing as a new file (``mode`` "wb" or "w"; ``kw`` go to :func:`os.fdopen`), replacing a
    regular file of that name, never following a symbolic link (see the module docstring)."""
    if mode not in ("wb", "w"):
        raise ValueError(f"open_new: mode must be 'wb' or 'w', got {mode!r}")
    path = fresh_path(path)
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


def write_new_text(path: str | Path, text: str) -> Path:
    """:func:`open_new` + write ``text`` (UTF-8)."""
    with open_new(path, "w", encoding="utf-8") as fh:
        fh.write(text)
    return Path(path)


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


def save_figure(fig, path: str | Path, **kw) -> Path:
    """``fig.savefig`` into a new file at ``path`` (:func:`open_new`; the format from the suffix)."""
    path = Path(path)
    with open_new(path, "wb") as fh:
        fig.savefig(fh, format=path.suffix.lstrip(".") or "png", **kw)
    return path


def fresh_path(path: str | Path) -> Path:
    """``path`` made safe to be written by a library that opens it itself (numpy.savetxt, meshio): a symbolic
    link there is an UnsafeOutputError, an existing regular file is removed. (Unlike :func:`open_new` this leaves
    the instant between the removal and the library's open unprotected; the run folder is checked for links
    beforehand by :func:`check_output_tree`.)"""
    path = Path(path)
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return path
    if stat.S_ISLNK(st.st_mode):
        raise UnsafeOutputError(f"{path}: is a symbolic link; refusing to write through it (remove it, or choose "
                                "another output folder)")
    if not stat.S_ISREG(st.st_mode):
        raise UnsafeOutputError(f"{path}: exists and is not a regular file; refusing to replace it")
    os.unlink(path)
    return path

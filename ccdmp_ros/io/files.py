# Copyright 2026 ccdmp_ros maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""
Writing the files a user asked for: atomically, with the user's umask, never into folders made up.

:func:`atomic_write` writes a temporary file beside the target and renames it over the target
(a reader never sees half a file, a failed write leaves the old file), and gives the result the
mode any new file of the user has: ``0o666 & ~umask`` (``tempfile.mkstemp`` alone makes 0600).
A name made up for a new file (``new_name``) is taken with ``os.link``, which never replaces a
file another writer gave that name at the same moment.
:func:`check_parent_folder` refuses a target whose folder does not exist: a typo in ``-o`` must
not create folders silently.

Guards of the places a program writes to:

* :func:`folder_problem` / :func:`ensure_folder`: a folder to write into that is a file, cannot be
  created or is read-only is refused with the reason (``ccdmp_learner``'s ``model_dir``);
* :func:`check_inside`: a path that leaves its folder (absolute elsewhere, ``..``, or a symlink that
  climbs out; compared after resolving every symlink) is refused;
* :func:`check_not_an_input`: an output that is one of the command's inputs (the same file by
  ``os.path.samefile``, through symlinks or hard links, or a file inside an input bag folder) is
  refused, so a command never replaces its own input.
"""
from __future__ import annotations

import os
import tempfile
from typing import Callable, IO

from ccdmp_ros.core.errors import CCDMPError

__all__ = ["current_umask", "new_file_mode", "new_folder_mode", "apply_user_modes", "check_parent_folder",
           "atomic_write", "folder_problem", "ensure_folder", "check_inside", "check_not_an_input"]


def current_umask() -> int:
    """
    Return the process's umask without changing it.

    Read from ``/proc/self/status`` where the kernel reports it; elsewhere set and restored at
    once (``os.umask`` has no read-only form).
    """
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except (OSError, ValueError, IndexError):
        pass
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


def new_file_mode() -> int:
    """Return the mode of a new regular file of this process: ``0o666 & ~umask``."""
    return 0o666 & ~current_umask()


def new_folder_mode() -> int:
    """Return the mode of a new folder of this process: ``0o777 & ~umask``."""
    return 0o777 & ~current_umask()


def apply_user_modes(folder: str | os.PathLike) -> None:
    """
    Give a folder this process just wrote, and the files in it, the modes of the user's new files.

    For writers that choose modes of their own: ``rosbags`` makes a bag's folder 0755 and sqlite3
    its ``.db3`` 0644 whatever the umask, so a group-writable umask (002) was not honoured.
    Symlinks and subfolders are left alone.
    """
    os.chmod(folder, new_folder_mode())
    mode = new_file_mode()
    with os.scandir(folder) as entries:
        for entry in entries:
            if entry.is_file(follow_symlinks=False):
                os.chmod(entry.path, mode)


def check_parent_folder(path: str | os.PathLike, what: str = "") -> str:
    """
    Return the folder ``path`` goes into (absolute), refused unless it exists.

    Raises
    ------
    CCDMPError
        ``"<what or path>: folder <folder> does not exist"`` (or ``is not a folder``).

    """
    folder = os.path.dirname(os.path.abspath(os.fspath(path)))
    name = what or os.fspath(path)
    if not os.path.exists(folder):
        raise CCDMPError(f"{name}: folder {folder} does not exist (create it first)")
    if not os.path.isdir(folder):
        raise CCDMPError(f"{name}: {folder} is not a folder")
    return folder


def _link_new(tmp: str, path: str) -> str:
    """
    Give the finished ``tmp`` the name ``path``, or ``<stem>-2<suffix>``, ``-3``, ... if taken; return it.

    ``os.link`` fails on an existing name (atomically: two writers never take the same one), where
    ``os.replace`` would silently put one file over the other. Where links are not supported the
    name is claimed with ``O_EXCL`` first and then replaced.
    """
    stem, suffix = os.path.splitext(path)
    candidate, n = path, 1
    while True:
        try:
            try:
                os.link(tmp, candidate)
            except FileExistsError:
                raise
            except OSError:  # no hard links on this file system: claim the name, then fill it
                os.close(os.open(candidate, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600))
                os.replace(tmp, candidate)
            else:
                os.unlink(tmp)
            return candidate
        except FileExistsError:  # taken, by the link or by the claim: the next name
            n += 1
            candidate = f"{stem}-{n}{suffix}"


def atomic_write(path: str | os.PathLike, write: Callable[[IO], None], what: str = "file",
                 newline: str | None = None, sync: bool = False, new_name: bool = False) -> str | os.PathLike:
    """
    Write ``path`` atomically with the user's file mode.

    Parameters
    ----------
    path : str or os.PathLike
        The target; its folder must exist (:func:`check_parent_folder`).
    write : callable
        ``write(f)`` writes the content into the open text file ``f``.
    what : str
        Named in the error (``"<path>: cannot write the <what> (<reason>)"``).
    newline : str, optional
        Passed to ``open`` (``""`` for CSV files).
    sync : bool
        ``fsync`` the file before the rename.
    new_name : bool
        ``path`` is a name made up for a new file: never put the file over an existing one; if the
        name was taken meanwhile (another process writing at the same moment), ``-2``, ``-3``, ...
        is added before the suffix.

    Returns
    -------
    str or os.PathLike
        The path written (``path``, unless ``new_name`` had to change it).

    Raises
    ------
    CCDMPError
        If the folder is missing or the file cannot be written; the temporary file is removed and
        an existing target is left as it was.

    """
    folder = check_parent_folder(path)
    suffix = os.path.splitext(os.fspath(path))[1] + ".tmp"
    try:
        fd, tmp = tempfile.mkstemp(prefix=".ccdmp-", suffix=suffix, dir=folder)
    except OSError as exc:
        raise CCDMPError(f"{path}: cannot write the {what} ({exc.strerror})") from exc
    try:
        with os.fdopen(fd, "w", newline=newline, encoding="utf-8") as f:
            os.fchmod(f.fileno(), new_file_mode())
            write(f)
            if sync:
                f.flush()
                os.fsync(f.fileno())
        if new_name:
            path = _link_new(tmp, os.fspath(path))
        else:
            os.replace(tmp, path)
    except BaseException as exc:  # noqa: B902 - the temporary file goes whatever happened, then re-raised
        try:
            os.unlink(tmp)
        except OSError:
            pass
        if isinstance(exc, OSError):
            raise CCDMPError(f"{path}: cannot write the {what} ({exc.strerror})") from exc
        raise
    return path


def folder_problem(folder: str | os.PathLike) -> str | None:
    """
    Return why files cannot be written into ``folder`` (created if missing), or None.

    The reasons: it is not a folder; it does not exist and cannot be created (the nearest existing
    folder above it is a file or not writable); it is read-only (``os.access``: a mode without write
    permission, or a read-only file system). Nothing is created.
    """
    path = os.path.abspath(os.fspath(folder))
    if os.path.lexists(path) and not os.path.isdir(path):
        return f"{path} is not a folder" + (" (a dangling symlink)" if not os.path.exists(path) else "")
    if os.path.isdir(path):
        if not os.access(path, os.W_OK | os.X_OK):
            return f"{path} is read-only"
        return None
    above = os.path.dirname(path)
    while not os.path.lexists(above):
        above = os.path.dirname(above)
    if not os.path.isdir(above):
        return f"{path} cannot be created: {above} is not a folder"
    if not os.access(above, os.W_OK | os.X_OK):
        return f"{path} cannot be created: {above} is read-only"
    return None


def ensure_folder(folder: str | os.PathLike, what: str) -> str:
    """
    Create ``folder`` (and the folders above it) if missing; return its resolved path.

    Raises
    ------
    CCDMPError
        ``"<what> <reason>"`` (:func:`folder_problem`), or the reason the system gave.

    """
    problem = folder_problem(folder)
    if problem is not None:
        raise CCDMPError(f"{what}: {problem}")
    try:
        os.makedirs(folder, exist_ok=True)
    except OSError as exc:
        raise CCDMPError(f"{what}: {os.path.abspath(os.fspath(folder))} cannot be created "
                         f"({exc.strerror or exc})") from exc
    return os.path.realpath(folder)


def _is_within(path: str, folder: str) -> bool:
    """Whether the resolved ``path`` is ``folder`` or below it (both resolved)."""
    try:
        return os.path.commonpath([path, folder]) == folder
    except ValueError:  # different drives (not on POSIX)
        return False


def check_inside(folder: str | os.PathLike, path: str | os.PathLike, what: str) -> str:
    """
    Return ``path`` resolved, refused unless it lies strictly inside ``folder``.

    Both are compared after resolving every symlink (``os.path.realpath``), so ``..`` and a symlink
    that points out of ``folder`` are refused like an absolute path elsewhere. A relative ``path``
    is relative to the working directory, as anywhere else.

    Raises
    ------
    CCDMPError
        ``"<what> <path> is outside <folder> (...)"``.

    """
    root = os.path.realpath(folder)
    resolved = os.path.realpath(path)
    shown = os.fspath(path)
    if resolved == root:
        raise CCDMPError(f"{what} {shown!r} is the folder {root} itself, not a file in it")
    if not _is_within(resolved, root):
        via = "" if resolved == os.path.abspath(shown) else f" (resolved: {resolved})"
        raise CCDMPError(f"{what} {shown!r}{via} is outside {root}: only files under it are written")
    return resolved


def _same_file(a: str, b: str) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return False


def check_not_an_input(output: str | os.PathLike, inputs, what: str = "output") -> None:
    """
    Refuse an ``output`` that is one of the ``inputs``: writing it would destroy that input.

    Parameters
    ----------
    output : str or os.PathLike
        The file to be written.
    inputs : iterable of (str, str or None)
        ``(label, path)`` of each input file or bag folder (None: not given, skipped).
    what : str
        How the output is named in the message (``output``, ``-o``).

    Raises
    ------
    CCDMPError
        If ``output`` is the same file as an input (``os.path.samefile``: through symlinks and hard
        links), resolves to the same path, or lies inside an input folder (a bag).

    """
    out = os.fspath(output)
    resolved = os.path.realpath(out)
    for label, path in inputs:
        if path is None:
            continue
        path = os.fspath(path)
        src = os.path.realpath(path)
        if resolved == src or _same_file(out, path):
            raise CCDMPError(f"{what} {out} is the {label} input {path}: writing it would destroy the input; "
                             "give another output file")
        if os.path.isdir(src) and _is_within(resolved, src):
            raise CCDMPError(f"{what} {out} is inside the {label} input {path}: writing it would change that bag; "
                             "give a file outside it")

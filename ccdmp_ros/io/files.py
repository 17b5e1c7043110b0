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
:func:`check_parent_folder` refuses a target whose folder does not exist: a typo in ``-o`` must
not create folders silently.
"""
from __future__ import annotations

import os
import tempfile
from typing import Callable, IO

from ccdmp_ros.core.errors import CCDMPError

__all__ = ["current_umask", "new_file_mode", "check_parent_folder", "atomic_write"]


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


def atomic_write(path: str | os.PathLike, write: Callable[[IO], None], what: str = "file",
                 newline: str | None = None, sync: bool = False) -> str | os.PathLike:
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
        with os.fdopen(fd, "w", newline=newline) as f:
            os.fchmod(f.fileno(), new_file_mode())
            write(f)
            if sync:
                f.flush()
                os.fsync(f.fileno())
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

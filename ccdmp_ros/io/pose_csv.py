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
Pose CSV files: a header ``t,x,y,z,qx,qy,qz,qw`` (more columns may follow), one row per sample.

``t`` in seconds, strictly increasing; positions in metres in the world frame; quaternions in ROS
order, refused and normalised as everywhere else (:mod:`ccdmp_ros.core.poses`). Every refusal is a
:class:`CCDMPError` naming the file, the row (1-based, the header is row 1) and the problem.

Encoding: UTF-8, with or without a byte order mark (spreadsheets write one). Anything else is
refused, naming the byte offset and the line of the first byte that is not UTF-8 (a Latin-1
``é`` in a comment column, a binary file), or the byte order mark of UTF-16 or UTF-32: save the
file as UTF-8. Files are written in UTF-8 without a byte order mark, and never with a non-finite
number.
"""
from __future__ import annotations

from collections.abc import Iterator
import csv
import io
import math
import os
import warnings

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.poses import first_pose_problem, normalize_poses
from ccdmp_ros.io.files import atomic_write

__all__ = ["POSE_COLUMNS", "LEADER_COLUMNS", "read_pose_csv", "write_pose_csv"]

POSE_COLUMNS = ("t", "x", "y", "z", "qx", "qy", "qz", "qw")
LEADER_COLUMNS = tuple("leader_" + c for c in POSE_COLUMNS[1:])


#: Byte order marks of encodings other than UTF-8, longest first (UTF-32 LE starts with UTF-16 LE's).
_OTHER_BOMS = ((b"\xff\xfe\x00\x00", "UTF-32"), (b"\x00\x00\xfe\xff", "UTF-32"),
               (b"\xff\xfe", "UTF-16"), (b"\xfe\xff", "UTF-16"))


def read_pose_csv(path: str | os.PathLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Read a pose CSV (UTF-8, a byte order mark allowed); return ``t`` (n,) and ``poses`` (n, 7), unit quaternions."""
    try:
        f = open(path, newline="", encoding="utf-8-sig")
    except OSError as exc:
        raise CCDMPError(f"{path}: cannot read ({exc.strerror})") from exc
    with f:
        try:
            text = f.read()
        except UnicodeDecodeError as exc:
            raise CCDMPError(f"{path}: {_encoding_problem(path)}") from exc
        except OSError as exc:  # a folder, or a read error half way
            raise CCDMPError(f"{path}: cannot read ({exc.strerror})") from exc
    reader = csv.reader(io.StringIO(text))
    try:
        columns, width = _pose_columns(path, reader)
        fast = _read_rows_fast(text, columns)
        rows, numbers = fast if fast is not None else _read_rows(path, reader, columns, width)
    except csv.Error as exc:
        raise CCDMPError(f"{path}: row {reader.line_num}: {exc}") from exc
    return _checked_samples(path, rows, numbers)


def _read_rows_fast(text: str, columns: list[int]):
    """
    Return the pose columns of a plain file in one pass of numpy's C reader, or None (then row by row).

    None unless every line after the header is a row of numbers (no blank lines, no quoted
    newlines): the row-by-row reader then says which row is wrong. 1e6 rows: about a second.
    """
    lines = text.count("\n") + (0 if text.endswith("\n") else 1) - 1
    if lines < 1:
        return None
    try:
        with warnings.catch_warnings():
            # "input contained no data" (blank lines only): the row-by-row reader says what is wrong
            warnings.simplefilter("ignore", UserWarning)
            a = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1, usecols=columns, comments=None,
                           quotechar='"', ndmin=2, dtype=float)
    except ValueError:
        return None
    if a.shape[0] != lines:
        return None
    return a, range(2, lines + 2)


def _encoding_problem(path) -> str:
    """
    Say where ``path`` stops being UTF-8 (only called once decoding failed).

    The text reader decodes in chunks and reports offsets within a chunk, so the bytes are decoded
    again here as a whole to find the first bad byte's offset in the file and its line.
    """
    import codecs

    with open(path, "rb") as f:
        data = f.read()
    for bom, name in _OTHER_BOMS:
        if data.startswith(bom):
            return f"the file is {name} (it starts with a {name} byte order mark); save it as UTF-8"
    skip = len(codecs.BOM_UTF8) if data.startswith(codecs.BOM_UTF8) else 0
    try:
        data[skip:].decode("utf-8")
    except UnicodeDecodeError as exc:
        bad = skip + exc.start
        line = data.count(b"\n", 0, bad) + 1
        return f"line {line}: byte {bad} (0x{data[bad]:02x}) is not UTF-8; save the file as UTF-8"
    return "not UTF-8; save the file as UTF-8"  # pragma: no cover - the reader failed on it


def _pose_columns(path, reader: Iterator[list[str]]) -> tuple[list[int], int]:
    """Return the indices of the :data:`POSE_COLUMNS` in the header (row 1), and the header's width."""
    try:
        header = [h.strip() for h in next(reader)]
    except StopIteration as exc:
        raise CCDMPError(f"{path}: empty file, expected a header {','.join(POSE_COLUMNS)}") from exc
    missing = [c for c in POSE_COLUMNS if c not in header]
    if missing:
        raise CCDMPError(f"{path}: row 1: missing column(s) {', '.join(missing)}")
    return [header.index(c) for c in POSE_COLUMNS], len(header)


def _read_rows(path, reader: Iterator[list[str]], columns: list[int],
               width: int) -> tuple[list[list[float]], list[int]]:
    """Return the numbers of the pose columns of every non-blank row, and the rows' numbers in the file."""
    rows, numbers = [], []
    for r, row in enumerate(reader, start=2):
        if not row or all(not c.strip() for c in row):
            continue
        try:
            rows.append([float(row[i]) for i in columns])
        except IndexError as exc:
            raise CCDMPError(f"{path}: row {r}: expected at least {width} columns, got {len(row)}") from exc
        except ValueError as exc:
            raise CCDMPError(f"{path}: row {r}: not a number") from exc
        numbers.append(r)
    return rows, numbers


def _checked_samples(path, rows: list[list[float]],
                     numbers: list[int]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """
    ``t`` and the normalised poses of the rows, or the first row's problem.

    ``t`` not a finite number or not after the row before, or a pose that is not usable.
    """
    a = np.array(rows, dtype=float).reshape(-1, 8)
    t, poses = a[:, 0], a[:, 1:]
    bad_t = ~np.isfinite(t)
    bad_t[1:] |= ~(t[1:] > t[:-1])
    found = first_pose_problem(poses)
    first_t = int(np.argmax(bad_t)) if bad_t.any() else math.inf
    if found is not None and found[0] < first_t:
        raise CCDMPError(f"{path}: row {numbers[found[0]]}: pose {found[1]}")
    if first_t < math.inf:
        k = int(first_t)
        tk = float(t[k])
        if not math.isfinite(tk):
            raise CCDMPError(f"{path}: row {numbers[k]}: t is {tk!r}, not a finite number")
        raise CCDMPError(f"{path}: row {numbers[k]}: t = {tk!r} is not after the previous row's {float(t[k - 1])!r}")
    if len(rows) < 2:
        raise CCDMPError(f"{path}: needs at least 2 samples, got {len(rows)}")
    return t, normalize_poses(poses, str(path))


def write_pose_csv(path: str | os.PathLike, t: ArrayLike, poses: ArrayLike,
                   leader: ArrayLike | None = None) -> str | os.PathLike:
    """
    Write ``t,x,y,z,qx,qy,qz,qw`` (and ``leader_*`` columns with ``leader``) atomically.

    The file gets the user's mode (``0o666 & ~umask``); a folder that does not exist is refused, and
    so are values that are not finite (nothing is written).
    """
    t = np.asarray(t, dtype=float)
    data = np.column_stack([t, poses] + ([leader] if leader is not None else []))
    header = list(POSE_COLUMNS) + (list(LEADER_COLUMNS) if leader is not None else [])
    finite = np.isfinite(data)
    if not finite.all():
        r, c = np.argwhere(~finite)[0]
        raise CCDMPError(f"{path}: not written: row {int(r) + 2} ({header[c]} at t = {float(t[r])!r}) would be "
                         f"{float(data[r, c])!r}; the rollout left the range of finite numbers")

    def write(f) -> None:
        w = csv.writer(f)
        w.writerow(header)
        w.writerows(data.tolist())

    return atomic_write(path, write, what="pose CSV", newline="")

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
Pose tables exported by motion capture: their own columns, rate and units, cleaned of what trackers write.

Format
------
A CSV table as :mod:`ccdmp_ros.io.pose_csv` reads it (UTF-8, a byte order mark allowed, one header
line, one row per frame, rows of numbers; other columns ignored), whose eight pose columns the
caller names (:attr:`ImportOptions.columns`): the file's own header names for ``t, x, y, z, qx, qy,
qz, qw`` in that order, ``-`` for one the file lacks. An OptiTrack export of the KTH handover data
set (header ``x,y,z,q0,q1,q2,q3``, ``q3`` the scalar part) is
``ImportOptions(columns="-,x,y,z,q0,q1,q2,q3", rate_hz=120)`` (``--columns -,x,y,z,q0,q1,q2,q3
--rate 120``).

* **Time.** A time column in seconds, or none and ``rate_hz``: the k-th data row (0-based) is at
  ``k / rate_hz`` s. Both at once is refused: they are two clocks that can disagree, and which one is
  right would be a guess; ``-`` for the time column uses the rate, no ``rate_hz`` the column.
* **Units.** ``m`` or ``mm`` (positions divided by 1000); quaternions have none.
* **Orientation.** All four quaternion columns, or none (all four ``-``): a *position-only* stream
  (body-tracking keypoints, single markers), returned with the identity quaternion and
  ``position_only`` true in the report: the orientation is a placeholder, not a measurement.
  Some but not all four is refused.

Defaults (``ImportOptions()``) read exactly as :func:`ccdmp_ros.io.pose_csv.read_pose_csv` does
today, refusals and all.

Cleaning (``clean=True``)
-------------------------
What a tracker writes that is not the motion, in this order:

* **Dropouts** (occlusion): a row with NaN or an empty cell in a pose column, a position of exactly
  ``0, 0, 0`` or, in a pose stream, a quaternion of exactly ``0, 0, 0, 0`` (what OptiTrack, Vicon and
  the ROS drivers write for an untracked body) is a missing sample. ``Inf``, positions beyond
  :data:`ccdmp_ros.core.poses.MAX_POSITION_M` and near-zero quaternions are refused as everywhere.
* **Repeated frames**: a row identical to the row before in every pose column (the quaternion up
  to its sign; dropout rows between them are passed over) is a stale sample, a tracker re-sending
  its last frame, not a new measurement: it is a missing sample at its own time. In the KTH export
  76 of the 800 frame-to-frame steps repeat, each alone, and the step after a repeat is 1.9-2.0
  times the step before it: the frame was late, not the body still. (A noiseless stream, a
  simulator's, that pauses repeats too: such a stream is not a recording to clean.)
* **Tracking jumps**: a sample off the last good one by more than ``max_speed_m_s`` (default
  :data:`DEFAULT_MAX_SPEED_M_S`, 10 m/s: faster than a hand in the reaching, handover and wiping
  motions this package learns, which peak at about 3 m/s; the KTH hands peak at 1.3 m/s, 2.1 m/s
  from one frame to the next) or turned from it faster than ``max_turn_rate_deg_s`` (default
  :data:`DEFAULT_MAX_TURN_RATE_DEG_S`, 7200 deg/s: above the skeleton solver's one-frame steps of
  about 25 degrees, 3000 deg/s at 120 Hz in the KTH taker's hand, below the 21 600 deg/s of a
  rigid body fitted upside down for one frame at 120 Hz; q and -q are the same rotation and never a
  jump). The samples from the jump on are dropped (missing) when the track jumps back within
  ``max_gap_s`` of the last good sample to where that one could have gone (an outlier burst: a
  swapped or ghost marker), and cut off when the recording begins or ends within ``max_gap_s`` of
  the jump. **A step that stays** (no jump back within ``max_gap_s``, away from the ends) is
  refused: a body cannot move that fast, so it is a relabelled rigid body or a cut in the
  recording, and which side is right cannot be told from the poses.
* **Ends**: missing samples before the first and after the last good one are cut off (they cannot
  be interpolated, and extrapolating them would invent motion); ``trimmed`` counts them.
* **Gaps**: between the first and the last good sample, every run of missing samples is filled at
  its own times, positions by piecewise cubic Hermite interpolation (PCHIP: local, and never beyond
  the samples either side, so that no excursion is invented), quaternions by slerp. A gap is the
  time between the good samples either side; an interval between two rows longer than 1.5 times the
  median one (samples missing from a time column or a bag, nothing to fill) is one too. The
  longest may be ``max_gap_s`` (default :data:`DEFAULT_MAX_GAP_S`, 0.1 s): a hand's voluntary motion
  has its power below about 5 Hz and a reach lasts 0.5-1 s, so 0.1 s is short against the motion;
  on the KTH hands and baton 0.1-s holes filled this way deviate from the recorded samples by
  1.0-1.4 mm median, 3-11 mm at the 95th percentile (0.2-s holes by about twice that); and the
  learner's derivatives already smooth over up to 0.1 s (the Savitzky-Golay window). A longer gap
  is refused, naming its rows and ``--max-gap``.

The quaternions returned by cleaning are unit and continuous (no sign flips between samples).

Report
------
A dict: ``rows`` (data rows, or messages, read), ``samples`` (returned), ``repeated``,
``dropouts``, ``jumps_dropped`` (samples dropped as tracking jumps, at the ends too),
``gaps_filled`` (runs of missing samples filled), ``longest_gap_s``, ``trimmed`` (rows cut off at
the ends), ``position_only``, ``cleaned``. Without cleaning the counts that were not checked are
None.

Refusals
--------
Each a one-line :class:`CCDMPError` that says what to change: options that are not 8 column names,
a position column ``-``, some but not all quaternion columns ``-``, a name given twice, no time
column and no ``rate_hz`` or both, a rate, gap or bound that is not a finite positive number, units
other than ``m``/``mm``; a file that cannot be read or is not UTF-8, a named column missing from the
header (row 1), a cell that is not a number (row, column); with cleaning, a time that is not finite
or not after the row before, an unusable pose (Inf, far, near-zero quaternion), fewer than 2 good
samples, a gap longer than ``max_gap_s`` (its rows and the time), a jump that stays (its row, the
distance or angle and the rate); without cleaning, what :func:`~ccdmp_ros.io.pose_csv.read_pose_csv`
refuses. Rows are 1-based file rows, the header is row 1; in a bag, messages are 0-based in time
order.
"""
from __future__ import annotations

import csv
from dataclasses import dataclass
import io
import math
from numbers import Real
import os
from typing import NamedTuple
import warnings

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.poses import angle_between, first_pose_problem
from ccdmp_ros.io.pose_csv import _checked_samples, _encoding_problem, POSE_COLUMNS, read_pose_csv

__all__ = ["DEFAULT_MAX_GAP_S", "DEFAULT_MAX_SPEED_M_S", "DEFAULT_MAX_TURN_RATE_DEG_S", "NO_COLUMN", "UNITS",
           "REPORT_KEYS", "HOLE_FACTOR", "ImportOptions", "Recording", "parse_columns", "read_recording",
           "clean_samples", "strict_report"]

#: The name that says the file lacks a column.
NO_COLUMN = "-"
#: Position units and their factor to metres.
UNITS = {"m": 1.0, "mm": 1e-3}
#: Longest gap filled (s); see the module docstring.
DEFAULT_MAX_GAP_S = 0.1
#: Fastest motion taken as a body's (m/s); faster is a tracking jump.
DEFAULT_MAX_SPEED_M_S = 10.0
#: Fastest turn taken as a body's (deg/s); faster is a tracking jump.
DEFAULT_MAX_TURN_RATE_DEG_S = 7200.0
#: An interval between rows longer than this many median intervals is a gap (samples missing).
HOLE_FACTOR = 1.5
#: The keys of the report, in order.
REPORT_KEYS = ("rows", "samples", "repeated", "dropouts", "jumps_dropped", "gaps_filled", "longest_gap_s",
               "trimmed", "position_only", "cleaned")
_IDENTITY_Q = (0.0, 0.0, 0.0, 1.0)


def parse_columns(text: str) -> tuple[str, ...]:
    """Return the column names of ``--columns T,X,Y,Z,QX,QY,QZ,QW`` (comma separated, spaces stripped)."""
    return tuple(c.strip() for c in str(text).split(","))


@dataclass(frozen=True)
class ImportOptions:
    """
    How to read a recording; the defaults read a pose CSV exactly as :func:`read_pose_csv` does.

    Parameters
    ----------
    columns : tuple of 8 str, or str
        The file's names of ``t, x, y, z, qx, qy, qz, qw``, :data:`NO_COLUMN` for one it lacks
        (a string is split at commas).
    rate_hz : float, optional
        The rate of a file without a time column.
    units : str
        ``m`` or ``mm``, the positions' unit.
    clean : bool
        Treat dropouts, repeated frames and tracking jumps (module docstring); off: every row is a sample.
    max_gap_s, max_speed_m_s, max_turn_rate_deg_s : float
        The longest gap filled, the fastest motion and turn taken as the body's (used when cleaning).

    """

    columns: tuple[str, ...] = POSE_COLUMNS
    rate_hz: float | None = None
    units: str = "m"
    clean: bool = False
    max_gap_s: float = DEFAULT_MAX_GAP_S
    max_speed_m_s: float = DEFAULT_MAX_SPEED_M_S
    max_turn_rate_deg_s: float = DEFAULT_MAX_TURN_RATE_DEG_S

    def __post_init__(self) -> None:
        cols = parse_columns(self.columns) if isinstance(self.columns, str) else tuple(self.columns)
        object.__setattr__(self, "columns", cols)
        _check_columns(cols)
        if self.rate_hz is not None:
            _check_positive("--rate", self.rate_hz)
            if cols[0] != NO_COLUMN:
                raise CCDMPError(f"--rate gives the times of a file without a time column, and --columns names one "
                                 f"({cols[0]!r}): give '-' for it to use the rate, or drop --rate to use the file's "
                                 "times (two clocks that may disagree)")
        elif cols[0] == NO_COLUMN:
            raise CCDMPError("--columns has no time column ('-' for T): give --rate HZ, the rate the file was "
                             "recorded at")
        if self.units not in UNITS:
            raise CCDMPError(f"--units must be one of {', '.join(UNITS)}, got {self.units!r}")
        for flag, v in (("--max-gap", self.max_gap_s), ("--max-speed", self.max_speed_m_s),
                        ("--max-turn-rate", self.max_turn_rate_deg_s)):
            _check_positive(flag, v)

    @property
    def position_only(self) -> bool:
        """Return True when the file has no quaternion columns (all four :data:`NO_COLUMN`)."""
        return self.columns[4] == NO_COLUMN

    @property
    def strict(self) -> bool:
        """Return True when these options read a file as :func:`read_pose_csv` does (its columns, no cleaning)."""
        return (not self.clean and self.columns == POSE_COLUMNS and self.rate_hz is None
                and self.units == "m")


def _check_positive(flag: str, v) -> None:
    ok = isinstance(v, Real) and not isinstance(v, bool) and math.isfinite(v) and v > 0
    if not ok:
        raise CCDMPError(f"{flag} must be a finite positive number, got {v!r}")


def _check_columns(cols: tuple[str, ...]) -> None:
    """Refuse column names that are not 8, a position ``-``, some quaternion columns ``-``, or a name twice."""
    if len(cols) != len(POSE_COLUMNS) or not all(cols):
        raise CCDMPError(f"--columns: expected {len(POSE_COLUMNS)} names T,X,Y,Z,QX,QY,QZ,QW ('-' for one the "
                         f"file lacks), got {','.join(cols)!r}")
    if NO_COLUMN in cols[1:4]:
        raise CCDMPError(f"--columns {','.join(cols)}: the position columns X,Y,Z cannot be '-'")
    absent = [POSE_COLUMNS[i] for i in range(4, 8) if cols[i] == NO_COLUMN]
    if absent and len(absent) != 4:
        raise CCDMPError(f"--columns {','.join(cols)}: {', '.join(absent)} '-' but not all four quaternion "
                         "columns: give all four, or '-' for all four (a position-only stream)")
    named = [c for c in cols if c != NO_COLUMN]
    twice = sorted({c for c in named if named.count(c) > 1})
    if twice:
        raise CCDMPError(f"--columns {','.join(cols)}: {', '.join(twice)} named for two columns")


class Recording(NamedTuple):
    """A read recording: ``t`` (n,), ``poses`` (n, 7) ``x y z qx qy qz qw`` and the report (a dict)."""

    t: NDArray[np.float64]
    poses: NDArray[np.float64]
    report: dict


def strict_report(n: int | None, position_only: bool = False) -> dict:
    """Return the report of ``n`` rows read without cleaning (every row a sample; the counts not checked)."""
    report = dict.fromkeys(REPORT_KEYS)
    report.update(rows=n, samples=n, position_only=bool(position_only), cleaned=False)
    return report


# --------------------------------------------------------------------------- reading


def read_recording(path: str | os.PathLike, options: ImportOptions | None = None) -> Recording:
    """
    Read a pose table with ``options`` (default: the package's pose CSV); return the :class:`Recording`.

    Raises :class:`CCDMPError` naming the file, the row and the problem (module docstring).
    """
    options = options or ImportOptions()
    if options.strict:
        t, poses = read_pose_csv(path)
        return Recording(t, poses, strict_report(len(t)))
    text = _read_text(path)
    reader = csv.reader(io.StringIO(text))
    try:
        header = _header(path, reader)
        used = [i for i, c in enumerate(options.columns) if c != NO_COLUMN]
        indices = _column_indices(path, header, [options.columns[i] for i in used])
        values, numbers = _table(path, text, reader, indices, header, options.clean)
    except csv.Error as exc:
        raise CCDMPError(f"{path}: row {reader.line_num}: {exc}") from exc
    data = np.full((values.shape[0], 8), np.nan)
    data[:, used] = values
    if options.rate_hz is not None:
        data[:, 0] = np.arange(data.shape[0]) / float(options.rate_hz)
    data[:, 1:4] *= UNITS[options.units]
    if options.position_only:
        data[:, 4:] = _IDENTITY_Q
    if not options.clean:
        t, poses = _checked_samples(path, data, list(numbers))
        return Recording(t, poses, strict_report(len(t), options.position_only))
    return clean_samples(data[:, 0], data[:, 1:], options, where=str(path), numbers=np.asarray(numbers),
                         noun="row", position_only=options.position_only)


def _read_text(path) -> str:
    try:
        f = open(path, newline="", encoding="utf-8-sig")
    except OSError as exc:
        raise CCDMPError(f"{path}: cannot read ({exc.strerror})") from exc
    with f:
        try:
            return f.read()
        except UnicodeDecodeError as exc:
            raise CCDMPError(f"{path}: {_encoding_problem(path)}") from exc
        except OSError as exc:  # a folder, or a read error half way
            raise CCDMPError(f"{path}: cannot read ({exc.strerror})") from exc


def _header(path, reader) -> list[str]:
    try:
        return [h.strip() for h in next(reader)]
    except StopIteration as exc:
        raise CCDMPError(f"{path}: empty file, expected a header line naming the columns") from exc


def _column_indices(path, header: list[str], names: list[str]) -> list[int]:
    """Return the header's index of each name, refused when one is missing (naming the header) or twice."""
    missing = [n for n in names if n not in header]
    if missing:
        raise CCDMPError(f"{path}: row 1: no column {', '.join(repr(n) for n in missing)} (the header has "
                         f"{','.join(header)[:200]}): --columns names the file's own columns, '-' for one it lacks")
    twice = [n for n in names if header.count(n) > 1]
    if twice:
        raise CCDMPError(f"{path}: row 1: column {twice[0]!r} appears twice in the header: rename one")
    return [header.index(n) for n in names]


def _table(path, text: str, reader, indices: list[int], header: list[str], empty_is_nan: bool):
    """Return the used columns of every data row (m, k) and the rows' numbers in the file."""
    lines = text.count("\n") + (0 if text.endswith("\n") else 1) - 1
    if lines >= 1:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)
                a = np.loadtxt(io.StringIO(text), delimiter=",", skiprows=1, usecols=indices, comments=None,
                               quotechar='"', ndmin=2, dtype=float)
            if a.shape[0] == lines:
                return a, range(2, lines + 2)
        except ValueError:
            pass  # empty cells, blank lines, ragged rows: row by row says which
    rows, numbers = [], []
    for r, row in enumerate(reader, start=2):
        if all(not c.strip() for c in row) and (len(row) <= 1 or not empty_is_nan):
            continue  # a blank line; a row of empty cells is an untracked frame of a recording
        if len(row) <= max(indices):
            raise CCDMPError(f"{path}: row {r}: expected at least {max(indices) + 1} columns, got {len(row)}")
        rows.append([_number(path, r, header[i], row[i], empty_is_nan) for i in indices])
        numbers.append(r)
    return np.array(rows, dtype=float).reshape(-1, len(indices)), numbers


def _number(path, r: int, name: str, cell: str, empty_is_nan: bool) -> float:
    if empty_is_nan and not cell.strip():
        return math.nan  # an untracked frame (Motive leaves the cells empty)
    try:
        return float(cell)
    except ValueError as exc:
        raise CCDMPError(f"{path}: row {r}: column {name!r} is not a number ({cell[:20]!r})") from exc


# --------------------------------------------------------------------------- cleaning


def clean_samples(t: ArrayLike, poses: ArrayLike, options: ImportOptions, where: str = "poses",
                  numbers: ArrayLike | None = None, noun: str = "sample", position_only: bool = False) -> Recording:
    """
    Clean a pose stream as the module docstring says; return the :class:`Recording`.

    Parameters
    ----------
    t : array (n,)
        Times (s), finite and strictly increasing.
    poses : array (n, 7)
        ``x y z qx qy qz qw`` as recorded (NaN or zeros where the tracker lost the body).
    options : ImportOptions
        The bounds (its columns, rate and units are not used here).
    where, numbers, noun : str, array (n,), str
        How refusals name the stream and its samples: ``"<where>: <noun> <numbers[k]>: ..."``
        (default: ``sample <index>``, 0-based).
    position_only : bool
        The quaternions are placeholders: neither compared nor checked for jumps.

    """
    t = np.asarray(t, dtype=float).reshape(-1)
    p = np.array(poses, dtype=float).reshape(-1, 7)
    names = _Names(where, noun, np.arange(t.size) if numbers is None else np.asarray(numbers))
    _check_clean_times(t, names)
    dropped = _dropouts(p, position_only)
    repeated = _repeats(p, dropped, position_only)
    good = ~dropped & ~repeated
    _check_usable(p, good, names)
    p[good, 3:] /= quat.norm(p[good, 3:])[:, None]
    idx = np.flatnonzero(good)
    jumps = _jump_samples(t, p, idx, options, names, position_only)
    good[jumps] = False
    idx = np.flatnonzero(good)
    if idx.size < 2:
        raise CCDMPError(f"{where}: {idx.size} usable sample(s) of {t.size}, needs at least 2 (the rest are "
                         "NaN, all-zero, repeated or tracking jumps)")
    first, last = int(idx[0]), int(idx[-1])
    gaps, longest = _gaps(t, idx, first, last, options, names)
    out = _filled(t, p, idx, first, last, position_only)
    report = {"rows": int(t.size), "samples": last - first + 1, "repeated": int(repeated.sum()),
              "dropouts": int(dropped.sum()), "jumps_dropped": int(jumps.size), "gaps_filled": gaps,
              "longest_gap_s": round(longest, 9), "trimmed": int(t.size - (last - first + 1)),
              "position_only": bool(position_only), "cleaned": True}
    return Recording(t[first:last + 1].copy(), out, report)


class _Names(NamedTuple):
    """How refusals name a stream and its samples."""

    where: str
    noun: str
    numbers: NDArray

    def one(self, k: int) -> str:
        return f"{self.noun} {int(self.numbers[k])}"

    def span(self, a: int, b: int) -> str:
        if a == b:
            return self.one(a)
        return f"{self.noun}s {int(self.numbers[a])}-{int(self.numbers[b])}"


def _check_clean_times(t: NDArray, names: _Names) -> None:
    bad = ~np.isfinite(t)
    bad[1:] |= ~(t[1:] > t[:-1])
    if bad.any():
        k = int(np.argmax(bad))
        if not math.isfinite(t[k]):
            raise CCDMPError(f"{names.where}: {names.one(k)}: t is {float(t[k])!r}, not a finite number")
        raise CCDMPError(f"{names.where}: {names.one(k)}: t = {float(t[k])!r} is not after the one before "
                         f"({float(t[k - 1])!r})")


def _dropouts(p: NDArray, position_only: bool) -> NDArray[np.bool_]:
    """Rows with NaN, a position of exactly zero, or (pose streams) a quaternion of exactly zero."""
    out = np.isnan(p).any(axis=1) | np.all(p[:, :3] == 0.0, axis=1)
    if not position_only:
        out |= np.all(p[:, 3:] == 0.0, axis=1)
    return out


def _repeats(p: NDArray, dropped: NDArray[np.bool_], position_only: bool) -> NDArray[np.bool_]:
    """Rows identical to the last row before them that is not a dropout, in every pose column (q up to its sign)."""
    out = np.zeros(len(p), dtype=bool)
    rows = np.flatnonzero(~dropped)
    a, b = p[rows[:-1]], p[rows[1:]]
    same = np.all(b[:, :3] == a[:, :3], axis=1)
    if not position_only:
        same &= np.all(b[:, 3:] == a[:, 3:], axis=1) | np.all(b[:, 3:] == -a[:, 3:], axis=1)
    out[rows[1:]] = same
    return out


def _check_usable(p: NDArray, good: NDArray[np.bool_], names: _Names) -> None:
    idx = np.flatnonzero(good)
    found = first_pose_problem(p[idx])
    if found is not None:
        raise CCDMPError(f"{names.where}: {names.one(int(idx[found[0]]))}: pose {found[1]}")


def _consistent(t: NDArray, p: NDArray, a, b, options: ImportOptions, position_only: bool) -> NDArray[np.bool_]:
    """Whether samples ``b`` are within the speed and turn bounds of samples ``a`` (index arrays or ints)."""
    dt = t[b] - t[a]
    ok = np.linalg.norm(p[b, :3] - p[a, :3], axis=-1) <= options.max_speed_m_s * dt
    if not position_only:
        ok &= np.degrees(angle_between(p[a, 3:], p[b, 3:])) <= options.max_turn_rate_deg_s * dt
    return ok


def _jump_samples(t: NDArray, p: NDArray, idx: NDArray, options: ImportOptions, names: _Names,
                  position_only: bool) -> NDArray[np.intp]:
    """
    Return the indices of the good samples ``idx`` that are tracking jumps (module docstring).

    A walk from the last good sample (the anchor): the consecutive steps within the bounds are taken
    at once; at a step beyond them the next samples within ``max_gap_s`` of the anchor are searched
    for one the anchor reaches within the bounds (a return).
    """
    m = idx.size
    if m < 2:
        return np.empty(0, dtype=np.intp)
    fails = np.flatnonzero(~_consistent(t, p, idx[:-1], idx[1:], options, position_only))
    drop = np.zeros(m, dtype=bool)
    start, anchor = 0, 0
    while True:
        k = np.searchsorted(fails, anchor)
        if k == fails.size:
            break
        anchor = int(fails[k])  # steps up to here are within the bounds
        i = anchor + 1
        j = _return(t, p, idx, anchor, options, position_only)
        if j is not None and j < m:  # an outlier burst: dropped, filled as a gap
            drop[i:j] = True
            anchor = j
        elif j is not None:  # the recording ends within max_gap_s: cut off
            drop[i:] = True
            break
        elif t[idx[anchor]] - t[idx[start]] <= options.max_gap_s:  # the recording began within max_gap_s
            drop[start:i] = True
            start = anchor = i
        else:
            _refuse_step(t, p, idx[anchor], idx[i], options, names, position_only)
    return idx[drop]


def _return(t: NDArray, p: NDArray, idx: NDArray, anchor: int, options: ImportOptions,
            position_only: bool) -> int | None:
    """
    Return the sample where the track jumps back after the jump out at ``anchor + 1``, within ``max_gap_s``.

    A return is a jump from the sample before it to one the anchor reaches within the bounds (a
    sample within the bounds of the one before it is on the track the jump led to, however far it
    may have been from the anchor). ``idx.size`` when the stream ends within ``max_gap_s`` without
    one, None when there is none.
    """
    ta = t[idx[anchor]]
    j = anchor + 2
    while j < idx.size and t[idx[j]] - ta <= options.max_gap_s:
        if (_consistent(t, p, idx[anchor], idx[j], options, position_only)
                and not _consistent(t, p, idx[j - 1], idx[j], options, position_only)):
            return j
        j += 1
    return idx.size if j == idx.size else None


def _refuse_step(t: NDArray, p: NDArray, a: int, b: int, options: ImportOptions, names: _Names,
                 position_only: bool) -> None:
    dt = float(t[b] - t[a])
    d = float(np.linalg.norm(p[b, :3] - p[a, :3]))
    if d > options.max_speed_m_s * dt:
        what = f"the position jumps {d:.3g} m in {dt * 1e3:.3g} ms ({d / dt:.3g} m/s, above --max-speed " \
               f"{options.max_speed_m_s:g})"
    else:
        angle = float(np.degrees(angle_between(p[a, 3:], p[b, 3:])))
        what = f"the orientation turns {angle:.3g} degrees in {dt * 1e3:.3g} ms ({angle / dt:.3g} deg/s, above " \
               f"--max-turn-rate {options.max_turn_rate_deg_s:g})"
    raise CCDMPError(f"{names.where}: {names.one(b)}: {what} and does not come back within --max-gap "
                     f"{options.max_gap_s:g} s: a relabelled body or a cut in the recording; cut the file there, "
                     "or raise the bound if the motion is real")


def _gaps(t: NDArray, idx: NDArray, first: int, last: int, options: ImportOptions,
          names: _Names) -> tuple[int, float]:
    """Return the number of runs of missing samples and the longest gap (s), refused beyond ``max_gap_s``."""
    dt_rows = np.diff(t[first:last + 1])
    dg = np.diff(t[idx])
    skipped = np.diff(idx) > 1
    gap = skipped | (dg > HOLE_FACTOR * np.median(dt_rows))
    if not gap.any():
        return 0, 0.0
    k = int(np.argmax(np.where(gap, dg, -1.0)))
    longest = float(dg[k])
    if longest > options.max_gap_s:
        a, b = int(idx[k]), int(idx[k + 1])
        rows = names.span(a + 1, b - 1) if b - a > 1 else f"between {names.one(a)} and {names.one(b)}"
        raise CCDMPError(f"{names.where}: {rows}: no usable sample for {longest:.3g} s (t = {float(t[a]):.6g} to "
                         f"{float(t[b]):.6g} s: dropouts, repeated frames or tracking jumps), longer than "
                         f"--max-gap {options.max_gap_s:g} s: give --max-gap {_round_up(longest):g} to fill it, "
                         "or cut the recording there")
    return int(skipped.sum()), longest


def _round_up(x: float) -> float:
    """``x`` rounded up to 2 significant digits (an option value that accepts ``x``)."""
    e = 10.0 ** (math.floor(math.log10(x)) - 1)
    return math.ceil(x / e - 1e-9) * e


def _filled(t: NDArray, p: NDArray, idx: NDArray, first: int, last: int, position_only: bool) -> NDArray:
    """Return the poses of rows ``first..last`` with the missing ones interpolated (PCHIP, slerp)."""
    tt = t[first:last + 1]
    out = np.empty((tt.size, 7))
    from scipy.interpolate import PchipInterpolator  # here: the command line reads this module's defaults

    out[:, :3] = PchipInterpolator(t[idx], p[idx, :3], axis=0)(tt)
    if position_only:
        out[:, 3:] = _IDENTITY_Q
    else:
        q = quat.slerp(tt, t[idx], p[idx, 3:])
        out[:, 3:] = q / quat.norm(q)[:, None]
    keep = idx - first
    out[keep] = p[idx]  # the measured samples as measured (unit quaternions)
    if not position_only:
        out[:, 3:] = quat.make_continuous(out[:, 3:])
    return out

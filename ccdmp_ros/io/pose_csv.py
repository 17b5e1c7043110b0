"""Pose CSV files: a header ``t,x,y,z,qx,qy,qz,qw`` (more columns may follow), one row per sample.

``t`` in seconds, strictly increasing; positions in metres in the world frame; quaternions in ROS
order. Every refusal is a :class:`CCDMPError` naming the file, the row (1-based, the header is
row 1) and the problem.
"""
import csv
import math
import os
import tempfile

import numpy as np

from ccdmp_ros.core.errors import CCDMPError

POSE_COLUMNS = ("t", "x", "y", "z", "qx", "qy", "qz", "qw")
LEADER_COLUMNS = tuple("leader_" + c for c in POSE_COLUMNS[1:])


def read_pose_csv(path):
    """Read a pose CSV; returns ``t`` (n,) and ``poses`` (n, 7) with unit quaternions."""
    try:
        f = open(path, newline="")
    except OSError as e:
        raise CCDMPError(f"{path}: cannot read ({e.strerror})") from None
    with f:
        reader = csv.reader(f)
        try:
            header = [h.strip() for h in next(reader)]
        except StopIteration:
            raise CCDMPError(f"{path}: empty file, expected a header {','.join(POSE_COLUMNS)}") from None
        except csv.Error as e:
            raise CCDMPError(f"{path}: row 1: {e}") from None
        missing = [c for c in POSE_COLUMNS if c not in header]
        if missing:
            raise CCDMPError(f"{path}: row 1: missing column(s) {', '.join(missing)}")
        idx = [header.index(c) for c in POSE_COLUMNS]
        rows = []
        last_t = -math.inf
        try:
            for r, row in enumerate(reader, start=2):
                if not row or all(not c.strip() for c in row):
                    continue
                try:
                    vals = [float(row[i]) for i in idx]
                except IndexError:
                    raise CCDMPError(f"{path}: row {r}: expected at least {len(header)} columns, got {len(row)}") from None
                except ValueError:
                    raise CCDMPError(f"{path}: row {r}: not a number") from None
                if not all(math.isfinite(v) for v in vals):
                    raise CCDMPError(f"{path}: row {r}: NaN or Inf")
                if vals[0] <= last_t:
                    raise CCDMPError(f"{path}: row {r}: t = {vals[0]!r} is not after the previous row's {last_t!r}")
                last_t = vals[0]
                n = math.sqrt(sum(v * v for v in vals[4:]))
                if n < 1e-9:
                    raise CCDMPError(f"{path}: row {r}: zero quaternion")
                vals[4:] = [v / n for v in vals[4:]]
                rows.append(vals)
        except csv.Error as e:
            raise CCDMPError(f"{path}: row {reader.line_num}: {e}") from None
    if len(rows) < 2:
        raise CCDMPError(f"{path}: needs at least 2 samples, got {len(rows)}")
    a = np.array(rows)
    return a[:, 0], a[:, 1:]


def write_pose_csv(path, t, poses, leader=None):
    """Write ``t,x,y,z,qx,qy,qz,qw`` (and ``leader_*`` columns with ``leader``) atomically."""
    t = np.asarray(t, dtype=float)
    data = np.column_stack([t, poses] + ([leader] if leader is not None else []))
    header = list(POSE_COLUMNS) + (list(LEADER_COLUMNS) if leader is not None else [])
    folder = os.path.dirname(os.path.abspath(path))
    try:
        fd, tmp = tempfile.mkstemp(prefix=".ccdmp-", suffix=".csv.tmp", dir=folder)
        with os.fdopen(fd, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(header)
            w.writerows(data.tolist())
        os.replace(tmp, path)
    except OSError as e:
        raise CCDMPError(f"{path}: cannot write ({e.strerror})") from None
    return path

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
What the command-line tools (``ccdmp play``, ``record``, ``call``) share.

One-line messages on stderr, checked option values, and SIGINT/SIGTERM turned into a stop event.
"""

from __future__ import annotations

import contextlib
import math
import signal
import sys
import threading

from ccdmp_ros.core.errors import CCDMPError, first_line

__all__ = ["info", "error", "positive_option", "count_option", "stop_on_signals"]


def info(msg) -> None:
    """Print a line for the user on stderr (progress, warnings)."""
    print(msg, file=sys.stderr, flush=True)


def error(exc: BaseException | str, verb: str | None = None) -> None:
    """
    Print the one line ``ccdmp <verb>: error: <first line>`` on stderr (a chained error may carry more lines).

    Without ``verb`` the line is ``error: <first line>``.
    """
    text = first_line(exc) if isinstance(exc, BaseException) else str(exc)
    prefix = f"ccdmp {verb}: " if verb else ""
    print(f"{prefix}error: {text}", file=sys.stderr, flush=True)


def positive_option(flag: str, value) -> float:
    """``value`` as a float; CCDMPError naming ``flag`` unless it is finite and > 0."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise CCDMPError(f"{flag} {value!r} must be a positive number") from exc
    if not (math.isfinite(v) and v > 0):
        raise CCDMPError(f"{flag} {v!r} must be a positive number")
    return v


def seconds_option(flag: str, value) -> float:
    """``value`` as a float; CCDMPError naming ``flag`` unless it is finite and >= 0 (a duration that may be zero)."""
    try:
        v = float(value)
    except (TypeError, ValueError) as exc:
        raise CCDMPError(f"{flag} {value!r} must be a number of seconds >= 0") from exc
    if not (math.isfinite(v) and v >= 0):
        raise CCDMPError(f"{flag} {v!r} must be a number of seconds >= 0")
    return v


def count_option(flag: str, value, most: int = 10000) -> int:
    """``value`` as an int; CCDMPError naming ``flag`` unless it is a whole number from 1 to ``most``."""
    try:
        v = int(str(value).strip())
    except ValueError as exc:
        raise CCDMPError(f"{flag} {value!r} must be a whole number from 1 to {most}") from exc
    if not 1 <= v <= most:
        raise CCDMPError(f"{flag} {v} must be a whole number from 1 to {most}")
    return v


@contextlib.contextmanager
def stop_on_signals(stop: threading.Event):
    """Set ``stop`` on SIGINT/SIGTERM while inside (main thread only; elsewhere do nothing)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {}

    def handler(signum, frame):
        stop.set()

    for sig in (signal.SIGINT, signal.SIGTERM):
        old[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)

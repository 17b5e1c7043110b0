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
The tests' ROS domains: one allocator, and localhost-only environments on them.

Every test that talks DDS is marked ``dds`` and takes its domain from :data:`ALLOCATOR` through
the fixtures of ``conftest.py`` (``ros_domain``: one test; ``module_domain``: the nodes a module
starts once); a test without the mark that asks for a domain fails, so ``pytest -m "not dds"``
never starts DDS. The ids are ``CCDMP_TEST_DOMAIN_BASE`` (default 50) and the
``CCDMP_TEST_DOMAIN_COUNT`` - 1 (default 49) above it, dealt out to the pytest-xdist workers in
turn (worker k of n holds base + k, base + k + n, ...), so parallel workers never share a domain; an
id is handed out again only after it was released and the worker's other free ids were used (a
participant killed without notice stays in its domain's graph until its lease ends).

:func:`ros_env` gives a subprocess's environment: ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``
(nothing leaves the machine), the domain, and ``ROS_LOG_DIR`` in a new temporary folder.
"""

from __future__ import annotations

import atexit
import collections
import os
import shutil
import tempfile

#: The first domain id of the tests (two suites side by side on one machine: give each its own base).
DOMAIN_BASE = int(os.environ.get("CCDMP_TEST_DOMAIN_BASE", "50"))
#: How many ids from DOMAIN_BASE on the tests may use (Linux keeps 0-101 clear of ephemeral ports).
DOMAIN_COUNT = int(os.environ.get("CCDMP_TEST_DOMAIN_COUNT", "50"))
#: The ROS log folders of one test run, under one folder that is removed when the run ends.
_LOG_ROOT = tempfile.mkdtemp(prefix="ccdmp-test-ros-logs-")
atexit.register(shutil.rmtree, _LOG_ROOT, ignore_errors=True)


class DomainError(RuntimeError):
    """A domain was asked for by a test not marked ``dds``, or none is free."""


def worker() -> tuple[int, int]:
    """
    Return this pytest-xdist worker's share of the ids and the number of workers (``(0, 1)`` without xdist).

    A worker that replaces a crashed one is named past the count (``gw2`` of 2): it takes the share
    of ``index % count``, which only a dead worker held.
    """
    name = os.environ.get("PYTEST_XDIST_WORKER", "")
    count = max(int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1") or 1), 1)
    index = int(name[2:]) if name.startswith("gw") and name[2:].isdigit() else 0
    return index % count, count


class DomainAllocator:
    """
    The domain ids of one test process: acquired and released, the least recently used first.

    Parameters
    ----------
    base, count : int
        The ids ``base`` .. ``base + count - 1``.
    index, n_workers : int
        This process takes every ``n_workers``-th of them, starting at ``base + index``.

    Attributes
    ----------
    allowed : bool
        Whether the running test may use DDS (set by conftest.py from its ``dds`` mark).
    current : str
        The running test's id, for the error messages.

    """

    def __init__(self, base: int, count: int, index: int = 0, n_workers: int = 1):
        ids = [base + j for j in range(count) if j % n_workers == index]
        if not ids:
            raise DomainError(f"no domain id for worker {index} of {n_workers} in {base}..{base + count - 1}")
        self._free = collections.deque(ids)
        self.held: set[int] = set()
        self.allowed = True
        self.current = ""

    def acquire(self) -> int:
        """Return a domain id no other test of this run is using."""
        if not self.allowed:
            raise DomainError(f"{self.current} uses DDS but is not marked dds (pytestmark = pytest.mark.dds)")
        if not self._free:
            raise DomainError(f"all of this worker's test domains are in use: {sorted(self.held)}")
        domain = self._free.popleft()
        self.held.add(domain)
        return domain

    def release(self, domain: int) -> None:
        """Give ``domain`` back; it is handed out again after the other free ids."""
        if domain in self.held:
            self.held.discard(domain)
            self._free.append(domain)


ALLOCATOR = DomainAllocator(DOMAIN_BASE, DOMAIN_COUNT, *worker())


def check_held(domain_id: int) -> None:
    """Refuse a domain the allocator did not give to a running test (a fixed id can meet another worker's)."""
    if int(domain_id) not in ALLOCATOR.held:
        raise DomainError(f"domain {domain_id} was not given by the allocator (use the ros_domain or module_domain "
                          f"fixture); held: {sorted(ALLOCATOR.held)}")


def ros_env(domain_id: int, **extra) -> dict:
    """
    Environment for a ROS 2 subprocess on ``domain_id``, localhost only.

    Parameters
    ----------
    domain_id : int
        ``ROS_DOMAIN_ID`` to use (from :data:`ALLOCATOR`).
    **extra
        More variables to set (values are converted with ``str``).

    Returns
    -------
    dict
        A copy of ``os.environ`` with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``,
        ``ROS_DOMAIN_ID`` and ``ROS_LOG_DIR`` (a new folder, removed when the test run ends) set and
        ``ROS_LOCALHOST_ONLY`` removed.

    """
    check_held(domain_id)
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(int(domain_id))
    env["ROS_LOG_DIR"] = tempfile.mkdtemp(prefix="ccdmp-test-log-", dir=_LOG_ROOT)
    env.pop("ROS_LOCALHOST_ONLY", None)
    env.pop("ROS_STATIC_PEERS", None)
    env["PYTHONUNBUFFERED"] = "1"
    env.update({k: str(v) for k, v in extra.items()})
    return env


#: The variables :func:`use_domain` sets in this process's environment.
ENV_KEYS = ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID", "ROS_LOG_DIR", "ROS_LOCALHOST_ONLY")


def use_domain(domain_id: int) -> dict:
    """Put ``domain_id``'s environment into ``os.environ``; return the old values (for :func:`restore`)."""
    old = {k: os.environ.get(k) for k in ENV_KEYS}
    env = ros_env(domain_id)
    for k in ENV_KEYS:
        if k in env:
            os.environ[k] = env[k]
        else:
            os.environ.pop(k, None)
    return old


def restore(old: dict) -> None:
    """Put back the values :func:`use_domain` returned."""
    for k, v in old.items():
        if v is None:
            os.environ.pop(k, None)
        else:
            os.environ[k] = v

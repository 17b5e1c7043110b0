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
The suite's set-up: the helpers package on the path, the ROS domain fixtures and the ``dds`` guard.

Tests are grouped by layer (``core/``, ``io/``, ``adapters/`` (msg_adapters), ``ros/``, ``nodes/``, ``cli/``), one file
per module or verb, with the cross-cutting runs in ``system/`` and the ROS package gates in
``package/``. Marks: ``dds`` (the test talks DDS: nodes, sessions, subprocesses on a domain) and
``slow`` (several seconds or more: the system runs, the lint gates); ``pytest -m "not dds"`` is the
quick inner loop.
"""

import os
import sys

import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from helpers import domains  # noqa: E402  (after the path is set)


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    """Let the test (and the fixtures it sets up) acquire domains only if it is marked ``dds``."""
    domains.ALLOCATOR.allowed = item.get_closest_marker("dds") is not None
    domains.ALLOCATOR.current = item.nodeid


@pytest.fixture
def ros_domain():
    """
    Give the test a domain of its own, also set in ``os.environ`` for in-process rclpy, restored afterwards.

    Yields
    ------
    int
        The domain id.

    """
    domain = domains.ALLOCATOR.acquire()
    old = domains.use_domain(domain)
    try:
        yield domain
    finally:
        domains.restore(old)
        domains.ALLOCATOR.release(domain)


@pytest.fixture(scope="module")
def module_domain():
    """
    Hold a domain for a whole module: the nodes a module starts once and its tests share.

    Yields
    ------
    int
        The domain id (not set in ``os.environ``: pass it to the sessions and processes).

    """
    domain = domains.ALLOCATOR.acquire()
    try:
        yield domain
    finally:
        domains.ALLOCATOR.release(domain)


#: The order the folders run in: the longest first, so that parallel workers (make test: pytest-xdist,
#: one file per worker at a time) do not end on a long file started last.
RUN_ORDER = ("system", "nodes", "cli", "package", "ros", "io", "adapters", "core")


def pytest_collection_modifyitems(config, items):
    """
    Run the folders in :data:`RUN_ORDER` (a stable sort: the order within a file is kept), and group them.

    For pytest-xdist's ``--dist loadgroup``: a file's tests stay on one worker (its module's nodes are
    started once), and the system runs (each several node processes, a player, a recorder) all on one
    worker, one after the other: two of them at once loaded these two cores enough that DDS matching
    a new participant held a publisher for 0.3 s. The system runs over DDS are also marked ``solo``:
    ``make test`` runs them after the others, with the machine to themselves (beside another worker's
    tests a node process was held 0.3 s, a best-effort tracker lost a fifth of a bag, a probe missed
    the leader poses it attributes goals to: in two of three idle runs). A system run marked
    ``shares_cores`` measures no timing (clean-up, files, answers) and runs with the others.
    """
    root = os.path.dirname(os.path.abspath(__file__))

    def folder(item):
        return os.path.relpath(str(item.path), root).split(os.sep)[0]

    items.sort(key=lambda item: RUN_ORDER.index(folder(item)) if folder(item) in RUN_ORDER else len(RUN_ORDER))
    for item in items:
        group = "system" if folder(item) == "system" else os.path.relpath(str(item.path), root)
        item.add_marker(pytest.mark.xdist_group(group))
        if (folder(item) == "system" and item.get_closest_marker("dds") is not None
                and item.get_closest_marker("shares_cores") is None):
            # several node processes whose timing the test measures: make test runs these alone
            item.add_marker(pytest.mark.solo)

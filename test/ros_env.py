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
Localhost-only ROS 2 environments for tests.

* :func:`ros_env` gives the environment for a subprocess on its own domain.
* :func:`ros_domain` (pytest fixture) puts a fresh domain into ``os.environ``
  for in-process rclpy tests and restores the old values afterwards.

Both set ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (nothing leaves the
machine), a ``ROS_DOMAIN_ID`` of their own and ``ROS_LOG_DIR`` in a new
temporary folder.
"""

from __future__ import annotations

import atexit
import itertools
import os
import shutil
import tempfile

import pytest

#: Domains these tests use (60-79 unless ``CCDMP_TEST_DOMAIN_BASE`` moves them, so two suites
#: run side by side on one machine without hearing each other); spread over processes by pid.
DOMAIN_BASE = int(os.environ.get("CCDMP_TEST_DOMAIN_BASE", "60"))
DOMAIN_COUNT = 20
_counter = itertools.count()
#: The ROS log folders of one test run, under one folder that is removed when the run ends.
_LOG_ROOT = tempfile.mkdtemp(prefix="ccdmp-test-ros-logs-")
atexit.register(shutil.rmtree, _LOG_ROOT, ignore_errors=True)


def next_domain_id() -> int:
    """
    Return a domain id in ``DOMAIN_BASE`` .. +19, different for consecutive calls (counter + pid).

    Returns
    -------
    int
        The domain id.

    """
    return DOMAIN_BASE + (os.getpid() * 7 + next(_counter)) % DOMAIN_COUNT


def shifted_domain(domain_id: int) -> int:
    """
    Return the domain a test's fixed id (80-99) stands for: 20 above ``DOMAIN_BASE``.

    Fixed ids are written relative to the default base (60), so ``CCDMP_TEST_DOMAIN_BASE`` moves
    them with the others; ids outside 80-99 are returned as they are.
    """
    return domain_id - 80 + DOMAIN_BASE + DOMAIN_COUNT if 80 <= domain_id < 100 else domain_id


def ros_env(domain_id: int, **extra) -> dict:
    """
    Environment for a ROS 2 subprocess on ``domain_id``, localhost only.

    Parameters
    ----------
    domain_id : int
        ``ROS_DOMAIN_ID`` to use.
    **extra
        More variables to set (values are converted with ``str``).

    Returns
    -------
    dict
        A copy of ``os.environ`` with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``,
        ``ROS_DOMAIN_ID`` and ``ROS_LOG_DIR`` (a new folder, removed when the test run ends) set and
        ``ROS_LOCALHOST_ONLY`` removed.

    """
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(shifted_domain(int(domain_id)))
    env["ROS_LOG_DIR"] = tempfile.mkdtemp(prefix="ccdmp-test-log-", dir=_LOG_ROOT)
    env.pop("ROS_LOCALHOST_ONLY", None)
    env.pop("ROS_STATIC_PEERS", None)
    env["PYTHONUNBUFFERED"] = "1"
    env.update({k: str(v) for k, v in extra.items()})
    return env


_KEYS = ("ROS_AUTOMATIC_DISCOVERY_RANGE", "ROS_DOMAIN_ID", "ROS_LOG_DIR", "ROS_LOCALHOST_ONLY")


@pytest.fixture
def ros_domain():
    """
    Set a fresh localhost-only ROS domain in ``os.environ`` for one test.

    Yields
    ------
    int
        The domain id (from ``DOMAIN_BASE``).

    """
    old = {k: os.environ.get(k) for k in _KEYS}
    domain = next_domain_id()
    env = ros_env(domain)
    for k in _KEYS:
        if k in env:
            os.environ[k] = env[k]
        else:
            os.environ.pop(k, None)
    try:
        yield domain
    finally:
        for k, v in old.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v

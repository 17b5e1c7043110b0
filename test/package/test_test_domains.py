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
The suite's domain ids (test/helpers/domains.py): each xdist worker its own, a replacement worker too.

A worker that crashed is replaced by one named past the count (``gw2`` of 2); in a CI run that new
worker could not start ("no domain id for worker 2 of 2") and every test left on it failed.
"""

import pytest

from helpers.domains import DomainAllocator, DomainError, worker


def _ids(index, n):
    alloc = DomainAllocator(50, 50, index, n)
    return [alloc.acquire() for _ in range(len(alloc._free))]


def test_workers_share_the_ids_without_overlap():
    a, b = set(_ids(0, 2)), set(_ids(1, 2))
    assert not a & b and a | b == set(range(50, 100))


@pytest.mark.parametrize("name, share", [("gw0", 0), ("gw1", 1), ("gw2", 0), ("gw3", 1), ("gw7", 1)])
def test_a_replacement_worker_takes_a_dead_workers_share(monkeypatch, name, share):
    monkeypatch.setenv("PYTEST_XDIST_WORKER", name)
    monkeypatch.setenv("PYTEST_XDIST_WORKER_COUNT", "2")
    assert worker() == (share, 2)
    assert set(_ids(*worker())) == set(_ids(share, 2))


def test_without_xdist_one_process_has_them_all(monkeypatch):
    monkeypatch.delenv("PYTEST_XDIST_WORKER", raising=False)
    monkeypatch.delenv("PYTEST_XDIST_WORKER_COUNT", raising=False)
    assert worker() == (0, 1)


def test_a_used_up_share_is_refused_not_shared():
    alloc = DomainAllocator(50, 2, 0, 2)
    assert alloc.acquire() == 50
    with pytest.raises(DomainError, match="in use"):
        alloc.acquire()
    alloc.release(50)
    assert alloc.acquire() == 50

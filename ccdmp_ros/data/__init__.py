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
Data installed with the package: real recordings the tests and experiments can always use.

``kth_handover/``: one human-human baton handover of the Handovers@RPL dataset (Khanna et al.,
KTH, MIT licence; its README and LICENSE are in the folder), OptiTrack exports at 120 Hz with the
header ``x,y,z,q0,q1,q2,q3`` (read with ``--columns -,x,y,z,q0,q1,q2,q3 --rate 120``).
"""
from __future__ import annotations

import atexit
from contextlib import ExitStack
from importlib import resources
from pathlib import Path

from ccdmp_ros.core.errors import CCDMPError

__all__ = ["KTH_HANDOVER_FILES", "kth_handover_path"]

#: The recordings of ``kth_handover/``.
KTH_HANDOVER_FILES = ("baton_pose_saved.csv", "giver_RHand_pose_saved.csv", "taker_RHand_pose_saved.csv",
                      "taker_RFArm_pose_saved.csv")

_extracted = ExitStack()  # files of a zipped install, extracted once, removed at exit
atexit.register(_extracted.close)


def kth_handover_path(name: str) -> Path:
    """
    Return the path of a file of the KTH handover recording (one of :data:`KTH_HANDOVER_FILES`, README.md, LICENSE).

    Raises :class:`CCDMPError` for another name.
    """
    if name not in KTH_HANDOVER_FILES + ("README.md", "LICENSE"):
        raise CCDMPError(f"kth_handover has no file {name!r}; it has {', '.join(KTH_HANDOVER_FILES)}, README.md, "
                         "LICENSE")
    resource = resources.files(__name__).joinpath("kth_handover", name)
    if isinstance(resource, Path):
        return resource
    return _extracted.enter_context(resources.as_file(resource))

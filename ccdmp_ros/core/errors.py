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

"""The one exception type of ccdmp_ros, and the one-line form of any exception's message."""
from __future__ import annotations

__all__ = ["CCDMPError", "first_line"]


class CCDMPError(ValueError):
    """The one exception type of ccdmp_ros; its message is one line naming the problem."""


def first_line(exc: BaseException) -> str:
    """
    Return the first line of ``exc``'s message (its type's name when the message is empty).

    What a :class:`CCDMPError` wrapping an exception of another library quotes.
    """
    text = str(exc).strip() or type(exc).__name__
    return text.splitlines()[0]

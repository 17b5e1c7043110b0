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

"""ccdmp_ros.io.files: atomic writes keep the old file when writing fails."""


import pytest

from ccdmp_ros.core.errors import CCDMPError
from helpers.cli import one_line_error


def test_atomic_write_keeps_the_old_file_when_writing_fails(tmp_path):
    """A write that fails half way leaves the old content and no temporary file."""
    from ccdmp_ros.io.files import atomic_write

    path = tmp_path / "f.txt"
    path.write_text("old")

    def half(f):
        f.write("new, half")
        raise OSError(28, "No space left on device")

    with pytest.raises(CCDMPError) as exc:
        atomic_write(path, half, what="test file")
    one_line_error(exc.value, str(path), "No space left")
    assert path.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["f.txt"]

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
The model file's YAML reader: plain data only, no aliases, bounded size and time, one-line reasons.

The bombs, the size limit over it and the nesting are in ``test_model_file.py``; here the reader's
own rules: what it accepts at its limits, what it refuses and how it names the place.
"""
import os

import pytest

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.io.model_yaml import MAX_FILE_BYTES, read_document, read_document_isolated


def put(tmp_path, data, name="m.yaml"):
    """Write ``data`` (bytes) as a file of ``tmp_path``; return its path as a string."""
    path = tmp_path / name
    path.write_bytes(data)
    return str(path)


def refusal(path, reader=read_document):
    """Return the one-line refusal of ``path`` by ``reader``."""
    with pytest.raises(CCDMPError) as exc:
        reader(path)
    msg = str(exc.value)
    assert msg.startswith(f"{path}: ") and "\n" not in msg, msg
    return msg


def test_an_anchor_alone_is_data_but_every_alias_is_refused(tmp_path):
    assert read_document(put(tmp_path, b"a: &x 1\nb: [&y 2, 3]\n")) == {"a": 1, "b": [2, 3]}
    for k, text in enumerate([b"a: &x 1\nb: 2\nc: *x\n",  # a scalar
                              b"a: &x {k: 1}\nb:\n  <<: *x\n",  # a merge key is an alias too
                              b"a: &x [1]\nb: [*x, *x]\n"]):
        msg = refusal(put(tmp_path, text, f"a{k}.yaml"))
        assert "YAML aliases (*name) are not allowed in a model file" in msg, msg


@pytest.mark.parametrize("tag", ["!!python/object/apply:os.system", "!!python/object/new:os.system",
                                 "!!python/name:os.system", "!!python/module:os", "!ccdmp/model"])
def test_tags_that_would_build_objects_are_refused_and_run_nothing(tmp_path, tag):
    marker = tmp_path / "ran"
    path = put(tmp_path, f"format: ccdmp_ros/model\nversion: 1\nlevels: {tag} ['touch {marker}']\n".encode())
    assert refusal(path) == f"{path}: not valid YAML at line 3"
    assert not marker.exists()


def test_syntax_errors_name_their_line_and_a_byte_order_mark_is_not_data(tmp_path):
    assert refusal(put(tmp_path, b"a: 1\nb: 2\nc: [1, 2\n")).endswith("not valid YAML at line 4")
    assert refusal(put(tmp_path, b"a: 1\n\xff\n")).endswith("not a model file (not UTF-8 text at byte 5)")
    assert read_document(put(tmp_path, b"\xef\xbb\xbfa: 1\n", "bom.yaml")) == {"a": 1}


def test_a_bad_byte_after_a_byte_order_mark_is_named_by_its_offset_in_the_file(tmp_path):
    data = b"\xef\xbb\xbfa: 1\n\xff\n"  # the bad byte is byte 8 of the file, byte 5 after the mark
    bad = data.index(b"\xff")
    assert refusal(put(tmp_path, data)).endswith(f"(not UTF-8 text at byte {bad})")


def test_the_size_limit_is_inclusive_and_bounds_a_file_without_a_size(tmp_path):
    path = tmp_path / "edge.yaml"
    head = b"a: 1\n#"
    path.write_bytes(head + b"x" * (MAX_FILE_BYTES - len(head)))  # a comment up to the last allowed byte
    assert os.path.getsize(path) == MAX_FILE_BYTES
    assert read_document(str(path)) == {"a": 1}
    # a character device reports size 0 and never ends: the read stops one byte past the limit
    assert refusal("/dev/zero") == f"/dev/zero: larger than a model file may be ({MAX_FILE_BYTES} bytes)"


def test_the_isolated_reader_gives_the_same_documents_and_the_same_reasons(tmp_path):
    good = put(tmp_path, b"format: ccdmp_ros/model\nversion: 1\nweights: [[1.5, -2.0e-3], [3, .inf]]\nd: 2001-12-14\n",
               "good.yaml")
    assert read_document_isolated(good) == read_document(good)
    big = tmp_path / "big.yaml"
    with open(big, "wb") as f:
        f.truncate(MAX_FILE_BYTES + 1)
    bad = [put(tmp_path, b"a: &x 1\nb: *x\n", "alias.yaml"), put(tmp_path, b"a: [\n", "syntax.yaml"),
           put(tmp_path, b"\x80", "binary.yaml"), put(tmp_path, b"a: !!python/name:os.system\n", "tag.yaml"),
           str(big), str(tmp_path / "missing.yaml"), str(tmp_path)]
    for path in bad:
        assert refusal(path, read_document_isolated) == refusal(path), path


def test_the_isolated_reader_bounds_the_time_it_waits(tmp_path):
    fifo = tmp_path / "never-written.yaml"
    os.mkfifo(fifo)  # the child blocks opening it: no writer ever comes
    assert refusal(str(fifo), lambda p: read_document_isolated(p, timeout_s=0.5)) == \
        f"{fifo}: parsing took longer than 0.5 s"

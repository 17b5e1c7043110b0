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
Reading a model file's YAML document: bounded in size, without aliases, never running code.

* The size is checked before anything is read: at most :data:`MAX_FILE_BYTES` (4 MiB; a
  two-level model of 5000 basis functions, the most a model may have, is about 1.3 MB).
* Aliases (``*name``) are refused: a few hundred bytes of nested aliases (a "billion laughs") are
  a billion values to whoever walks the document. A model file written by ``save_model`` has none.
* The parser is PyYAML's safe loader on libyaml where it is built in (plain data only: no tags
  construct objects, nothing is imported). libyaml also bounds the nesting (1000 levels).
* :func:`read_document_isolated` parses in a child process with bounded memory and time, for a
  caller whose other threads must keep running: libyaml builds the document in C without releasing
  the interpreter lock (190 ms for a 1.7 MB file), which would hold a control loop's thread.

This module imports only PyYAML, so that the child process starts in tens of milliseconds.
"""
from __future__ import annotations

import os
import pickle
import subprocess
import sys

import yaml

from ccdmp_ros.core.errors import CCDMPError, first_line

__all__ = ["MAX_FILE_BYTES", "read_document", "read_document_isolated", "PARSE_TIMEOUT_S", "PARSE_MEMORY_BYTES"]

#: Largest model file read (bytes): 4 MiB.
MAX_FILE_BYTES = 4 * 1024 * 1024
#: Longest a child process may parse a model file (s), and its address-space limit (bytes).
PARSE_TIMEOUT_S = 30.0
PARSE_MEMORY_BYTES = 1024 * 1024 * 1024

_BASE = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


class _AliasError(yaml.constructor.ConstructorError):
    """An alias in a model file."""


class _NoAliasLoader(_BASE):
    """The safe loader, refusing the second reference to any node: an alias."""

    def construct_object(self, node, deep=False):
        # a node is constructed once; meeting it again means an alias (or a recursive one) refers to it
        if node in self.constructed_objects or node in self.recursive_objects:
            raise _AliasError(None, None, "an alias", node.start_mark)
        return super().construct_object(node, deep)


def _read_bytes(path: str | os.PathLike) -> bytes:
    try:
        with open(path, "rb") as f:
            size = os.fstat(f.fileno()).st_size
            if size > MAX_FILE_BYTES:
                raise CCDMPError(f"{path}: {size} bytes, larger than a model file may be ({MAX_FILE_BYTES} bytes)")
            data = f.read(MAX_FILE_BYTES + 1)  # a pipe or a growing file is bounded too
    except OSError as exc:
        raise CCDMPError(f"{path}: cannot read the model ({exc.strerror or first_line(exc)})") from exc
    if len(data) > MAX_FILE_BYTES:
        raise CCDMPError(f"{path}: larger than a model file may be ({MAX_FILE_BYTES} bytes)")
    return data


def read_document(path: str | os.PathLike) -> object:
    """
    Return the YAML document of the model file ``path`` (plain Python data), in this process.

    Raises
    ------
    CCDMPError
        One line: the file cannot be read, is too large, is not UTF-8, not YAML, or has aliases.

    """
    data = _read_bytes(path)
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        # utf-8-sig counts from after a byte order mark: name the byte's offset in the file
        start = exc.start + (3 if data.startswith(b"\xef\xbb\xbf") else 0)
        raise CCDMPError(f"{path}: not a model file (not UTF-8 text at byte {start})") from exc
    try:
        return yaml.load(text, Loader=_NoAliasLoader)  # noqa: S506 - a safe loader: no tags run code
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark is not None else ""
        if isinstance(exc, _AliasError):
            raise CCDMPError(f"{path}: YAML aliases (*name) are not allowed in a model file (one{where})") from exc
        raise CCDMPError(f"{path}: not valid YAML{where}") from exc
    except (ValueError, OverflowError, RecursionError, MemoryError) as exc:
        # e.g. an integer of more digits than Python converts
        raise CCDMPError(f"{path}: not a valid model document ({first_line(exc)})") from exc


_CHILD = """
import pickle, resource, sys
sys.path.insert(0, sys.argv[1])
resource.setrlimit(resource.RLIMIT_AS, (int(sys.argv[2]), int(sys.argv[2])))
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.io.model_yaml import read_document
try:
    doc = read_document(sys.argv[3])
except CCDMPError as exc:
    sys.stderr.write(str(exc) + "\\n")
    sys.exit(2)
except MemoryError:
    sys.stderr.write(sys.argv[3] + ": not a valid model document (more memory than a model may take)\\n")
    sys.exit(2)
sys.stdout.buffer.write(pickle.dumps(doc, protocol=pickle.HIGHEST_PROTOCOL))
"""


def read_document_isolated(path: str | os.PathLike, timeout_s: float = PARSE_TIMEOUT_S) -> object:
    """
    Return :func:`read_document` of ``path``, parsed in a child process.

    The child has :data:`PARSE_MEMORY_BYTES` of address space and ``timeout_s`` seconds; this
    process only waits (its other threads run on) and unpickles the plain data the child made.

    Raises
    ------
    CCDMPError
        What :func:`read_document` raises, or that the child ran out of time or failed.

    """
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    cmd = [sys.executable, "-I", "-c", _CHILD, root, str(PARSE_MEMORY_BYTES), os.fspath(path)]
    try:
        done = subprocess.run(cmd, capture_output=True, timeout=timeout_s, stdin=subprocess.DEVNULL, check=False)
    except subprocess.TimeoutExpired as exc:
        raise CCDMPError(f"{path}: parsing took longer than {timeout_s:g} s") from exc
    except OSError as exc:
        raise CCDMPError(f"{path}: cannot start the model reader ({exc.strerror or first_line(exc)})") from exc
    if done.returncode == 0:
        return pickle.loads(done.stdout)  # noqa: S301 - made by our own child from plain YAML data
    lines = done.stderr.decode("utf-8", errors="replace").strip().splitlines()
    raise CCDMPError(lines[-1] if lines else f"{path}: the model reader failed (exit status {done.returncode})")

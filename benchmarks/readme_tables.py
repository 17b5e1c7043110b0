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
Put a benchmark's table into README.md between its markers.

So the README's figures are the last run's and never typed in: ``<!-- bench:NAME:begin -->`` ...
``<!-- bench:NAME:end -->``.
"""
import os
import re

README = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "README.md")


def replace_block(name, text, path=README):
    """Replace the text between the markers of ``name`` in ``path``; False if they are missing."""
    begin, end = f"<!-- bench:{name}:begin -->", f"<!-- bench:{name}:end -->"
    with open(path) as f:
        doc = f.read()
    pattern = re.compile(re.escape(begin) + ".*?" + re.escape(end), re.S)
    if not pattern.search(doc):
        return False
    doc = pattern.sub(lambda _m: f"{begin}\n{text.strip()}\n{end}", doc)
    with open(path, "w") as f:
        f.write(doc)
    return True

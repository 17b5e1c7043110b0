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
The tests' shared helpers: one package, imported as ``helpers.<module>``; no test imports another test.

* :mod:`helpers.domains` -- the one ROS domain-id allocator and the localhost-only environments;
* :mod:`helpers.nodes` -- node subprocesses, the tests' RosSession, pose streams;
* :mod:`helpers.data` -- demonstrations and files the tests write (handovers, wiping, CSVs, bombs);
* :mod:`helpers.cli` -- the ``ccdmp`` command line in a subprocess and in process, and its refusals;
* :mod:`helpers.code_shape` -- measures of the source files for the package gates.
"""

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
Coordinate Change Dynamic Movement Primitives (Zhou, Do, Asfour) for ROS 2.

The public API::

    from ccdmp_ros import CCDMP, Level, learn_ccdmp, load_model, save_model, CCDMPError

The package is layered (``docs/architecture.md``): :mod:`ccdmp_ros.core` (the equations, learning,
decomposition; numpy and scipy only), :mod:`ccdmp_ros.io` (model files, pose CSV files, bags),
:mod:`ccdmp_ros.ros` (rclpy plumbing), :mod:`ccdmp_ros.nodes` (the three nodes) and
:mod:`ccdmp_ros.cli` (the ``ccdmp`` command line); the message conversions are the separate
package ``msg_adapters``. The names below are imported on first use, so that importing one layer
does not import the others.
"""
import importlib

__version__ = "0.1.0"

#: public name -> module that defines it
_EXPORTS = {
    "CCDMPError": "ccdmp_ros.core.errors",
    "CCDMP": "ccdmp_ros.core.ccdmp",
    "Level": "ccdmp_ros.core.ccdmp",
    "MODES": "ccdmp_ros.core.ccdmp",
    "AmplitudeProfile": "ccdmp_ros.core.profiles",
    "TempoProfile": "ccdmp_ros.core.profiles",
    "DiscreteDMP": "ccdmp_ros.core.discrete_dmp",
    "PeriodicDMP": "ccdmp_ros.core.periodic_dmp",
    "PosePrimitive": "ccdmp_ros.core.pose_dmp",
    "MovingGoalDMP": "ccdmp_ros.core.baseline",
    "learn_ccdmp": "ccdmp_ros.core.learning",
    "decompose": "ccdmp_ros.core.decomposition",
    "load_model": "ccdmp_ros.io.model_file",
    "save_model": "ccdmp_ros.io.model_file",
    "read_pose_csv": "ccdmp_ros.io.pose_csv",
    "write_pose_csv": "ccdmp_ros.io.pose_csv",
    "read_pose_topic": "ccdmp_ros.io.bags",
    "write_pose_bag": "ccdmp_ros.io.bags",
}

__all__ = sorted(_EXPORTS) + ["__version__"]


def __getattr__(name):
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'ccdmp_ros' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # once imported, a plain attribute
    return value


def __dir__():
    return __all__

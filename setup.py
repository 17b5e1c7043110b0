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

from glob import glob

from setuptools import find_packages, setup

package_name = "ccdmp_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(include=["ccdmp_ros", "ccdmp_ros.*", "msg_adapters", "msg_adapters.*"]),
    # the real recordings of ccdmp_ros/data (ccdmp_ros.data.kth_handover_path), in wheels, installs and colcon builds
    package_data={"ccdmp_ros.data": ["kth_handover/*.csv", "kth_handover/README.md", "kth_handover/LICENSE"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
        # `ros2 launch ccdmp_ros <file>` looks in share/ccdmp_ros/launch
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
    ],
    install_requires=["setuptools"],
    # what makes `colcon test` run the suite with pytest (without it colcon falls back to unittest);
    # no tests_require: current setuptools rejects it as an unknown option
    extras_require={"test": ["pytest", "hypothesis"]},
    zip_safe=True,
    maintainer="ccdmp_ros maintainers",
    maintainer_email="ccdmp-ros@example.com",
    description="Coordinate Change Dynamic Movement Primitives (CCDMP) for ROS 2 Jazzy",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "ccdmp = ccdmp_ros.cli:main",
            "leader_tracker = ccdmp_ros.nodes.leader_tracker:main",
            "ccdmp_node = ccdmp_ros.nodes.ccdmp_node:main",
            "ccdmp_learner = ccdmp_ros.nodes.ccdmp_learner:main",
        ],
    },
)

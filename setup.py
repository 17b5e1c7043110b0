from glob import glob

from setuptools import find_packages, setup

package_name = "ccdmp_ros"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(include=["ccdmp_ros", "ccdmp_ros.*", "msg_adapters", "msg_adapters.*"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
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

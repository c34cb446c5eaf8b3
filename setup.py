"""ament_python package cdpr_workspace (installed into the project venv by `make setup`, or built by colcon)."""

from glob import glob
from pathlib import Path

from setuptools import find_packages, setup

package_name = "cdpr_workspace"
share = "share/" + package_name


def bag_files() -> list[tuple[str, list[str]]]:
    """Every pose bag of test/data (a folder with metadata.yaml), installed as share/cdpr_workspace/bags/NAME."""
    return [(f"{share}/bags/{bag.parent.name}", sorted(str(f) for f in bag.parent.iterdir() if f.is_file()))
            for bag in sorted(Path("test/data").glob("*/metadata.yaml"))]


setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "bench"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        (share, ["package.xml"]),
        (share + "/config", glob("config/*.yaml")),
        (share + "/launch", glob("launch/*.launch.py")),
        *bag_files(),
    ],
    install_requires=["numpy", "numba", "pyyaml", "rosbags"],
    zip_safe=True,
    maintainer="cdpr_workspace developers",
    maintainer_email="cdpr-workspace@example.com",
    description="Real-time wrench-closure translational workspace of cable-driven parallel robots.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "cdpr-workspace = cdpr_workspace.tools.cli:main",
            "cdpr-workspace-node = cdpr_workspace.ros.node:main",
        ],
    },
)

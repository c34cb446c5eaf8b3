"""ament_python package cdpr_workspace (installed into the project venv by `make setup`)."""

from glob import glob

from setuptools import find_packages, setup

package_name = "cdpr_workspace"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*", "bench"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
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

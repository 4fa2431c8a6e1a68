from glob import glob

from setuptools import find_packages, setup

package_name = "flexlink_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    package_data={package_name: ["py.typed", "presets/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/presets", glob("flexlink_sim/presets/*.yaml")),
        ("share/" + package_name + "/rviz", ["rviz/flexlink.rviz"]),
    ],
    install_requires=["setuptools", "numpy", "scipy", "numba", "PyYAML"],
    zip_safe=False,
    maintainer="flexlink developers",
    maintainer_email="flexlink-dev@example.com",
    description=(
        "Assumed-modes model of planar flexible-link arms, its compiled kernels, the simulator and its node."
    ),
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
    entry_points={
        "console_scripts": [
            "robot_info = flexlink_sim.info:main",
            "simulator = flexlink_sim.node.simulator_node:main",
        ],
    },
)

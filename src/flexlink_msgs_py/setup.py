from setuptools import find_packages, setup

package_name = "flexlink_msgs_py"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    package_data={package_name: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy", "PyYAML", "rosbags", "mcap"],
    zip_safe=False,
    maintainer="flexlink developers",
    maintainer_email="flexlink-dev@example.com",
    description=(
        "The flexlink interface and runtime: names, topics, QoS, topologies, the CDR codec, "
        "parameter tables, bag reading and recording, the node runner."
    ),
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
    entry_points={
        "console_scripts": [
            "recorder = flexlink_msgs_py.bag.recorder_node:main",
        ],
    },
)

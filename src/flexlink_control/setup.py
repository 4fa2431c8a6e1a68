from setuptools import find_packages, setup

package_name = "flexlink_control"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    package_data={package_name: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="flexlink developers",
    maintainer_email="flexlink-dev@example.com",
    description="Control laws for flexible-link arms (inverse dynamics, energy, sliding mode, force).",
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
    entry_points={
        "console_scripts": [
            "inverse_dynamics = flexlink_control.inverse_dynamics_node:main",
            "sliding_mode = flexlink_control.sliding_mode_node:main",
            "energy = flexlink_control.energy_node:main",
            "force = flexlink_control.force_node:main",
            "controller = flexlink_control.plugin_node:main",
        ],
        # the built-in laws are controller plugins like any other package's
        "flexlink.controllers": [
            "inverse_dynamics = flexlink_control.controller_spec:INVERSE_DYNAMICS",
            "energy = flexlink_control.controller_spec:ENERGY",
            "sliding_mode = flexlink_control.controller_spec:SLIDING_MODE",
            "force = flexlink_control.controller_spec:FORCE",
            # baselines, written through the public plugin interface only
            "joint_pd = flexlink_control.baselines:JOINT_PD",
            "lqr = flexlink_control.baselines:LQR",
        ],
    },
)

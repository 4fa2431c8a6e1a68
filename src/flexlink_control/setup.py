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
    install_requires=[
        "setuptools",
        "numpy",
        "scipy",
        "PyYAML",
        "matplotlib",
        "Pillow",
        "dask",
        "distributed",
        "gymnasium",
        "setproctitle",
    ],
    zip_safe=False,
    maintainer="flexlink developers",
    maintainer_email="flexlink-dev@example.com",
    description=(
        "Control laws for flexible-link arms as plugins, the controller node, the suite's launcher "
        "and the studies."
    ),
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
    entry_points={
        "console_scripts": [
            # the controller node: any plugin (-p controller:=NAME), or a built-in law by name
            "controller = flexlink_control.node.controller_node:main",
            "inverse_dynamics = flexlink_control.node.controller_node:inverse_dynamics",
            "sliding_mode = flexlink_control.node.controller_node:sliding_mode",
            "energy = flexlink_control.node.controller_node:energy",
            "force = flexlink_control.node.controller_node:force",
            # the command lines
            "flexlink-launch = flexlink_control.cli.launch:main",
            "flexlink-switch = flexlink_control.cli.switch:main",
            "flexlink-report = flexlink_control.cli.report:main",
            "flexlink-compare = flexlink_control.cli.compare:main",
            "flexlink-montecarlo = flexlink_control.cli.montecarlo:main",
            "flexlink-sweep = flexlink_control.cli.sweep:main",
            "flexlink-rest-to-rest = flexlink_control.cli.rest_to_rest:main",
            "flexlink-model-study = flexlink_control.cli.model_study:main",
            "flexlink-send-trajectory = flexlink_control.cli.send_trajectory:main",
            "flexlink-recover-bag = flexlink_control.cli.recover_bag:main",
            "flexlink-identify = flexlink_control.cli.identify:main",
        ],
        # every law is a controller plugin, the built-in ones like any other package's
        "flexlink.controllers": [
            "inverse_dynamics = flexlink_control.laws.inverse_dynamics:PLUGIN",
            "energy = flexlink_control.laws.energy:PLUGIN",
            "sliding_mode = flexlink_control.laws.sliding_mode:PLUGIN",
            "force = flexlink_control.laws.force:PLUGIN",
            # baselines, written through the public plugin interface only
            "joint_pd = flexlink_control.laws.baselines:JOINT_PD",
            "lqr = flexlink_control.laws.baselines:LQR",
            # a learned policy (flexlink_control.envs' observation) as a controller
            "policy = flexlink_control.laws.policy:POLICY",
            # an identification signal: a multisine torque on a PD hold
            "excitation = flexlink_control.laws.excitation:EXCITATION",
        ],
    },
)

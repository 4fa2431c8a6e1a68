from setuptools import find_packages, setup

package_name = "flexlink_estimation"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    package_data={package_name: ["py.typed"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy", "scipy", "numba", "filterpy"],
    zip_safe=False,
    maintainer="flexlink developers",
    maintainer_email="flexlink-dev@example.com",
    description="Kalman filter of a flexible-link arm's full state, and the estimator node.",
    license="Apache-2.0",
    extras_require={"test": ["pytest"]},
    entry_points={
        "console_scripts": [
            "estimator = flexlink_estimation.node.estimator_node:main",
        ],
    },
)

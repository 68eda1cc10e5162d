from setuptools import find_packages, setup

package_name = "grasp_eval"


setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Adaptive grasp maintainers",
    maintainer_email="maintainers@adaptive-grasp.dev",
    description="Faster-than-real-time evaluation of the grasp laws: the closed loop of "
    "plant, sensor models, slip filter, supervisor, controller and driver limits, "
    "the thesis scenarios, the Monte Carlo run, outcome classes, tables, figures.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "grasp_eval = grasp_eval.cli:main",
        ],
    },
)

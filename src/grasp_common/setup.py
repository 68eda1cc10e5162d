from setuptools import find_packages, setup

package_name = "grasp_common"


setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["data/*", "config/*", "graphs/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Adaptive grasp maintainers",
    maintainer_email="maintainers@adaptive-grasp.dev",
    description="Shared node runtime for the grasping graph: the interface contract (topic names, QoS), parameter declaration with ranges, diagnostics and the main() pattern.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [],
    },
)

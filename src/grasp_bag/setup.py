from setuptools import find_packages, setup

package_name = "grasp_bag"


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
    description="MCAP bags of the grasping graph: reader, writer, the replay sources of the "
    "sensor nodes and the grasp_bag tools (record, play, info, plot, recover).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "grasp_bag = grasp_bag.cli:main",
        ],
    },
)

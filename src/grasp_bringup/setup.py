from glob import glob

from setuptools import find_packages, setup

package_name = "grasp_bringup"


setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["data/*", "config/*", "graphs/*", "layouts/*.json"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        # The workspace's graph descriptions and parameter files (ros2_ws/).
        ("share/" + package_name + "/graphs", glob("../../ros2_ws/graphs/*.yaml")),
        ("share/" + package_name + "/params", glob("../../ros2_ws/params/*.yaml")),
        # The Foxglove layout, also installed beside the package's other shared files.
        ("share/" + package_name + "/layouts", glob(package_name + "/layouts/*.json")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="Adaptive grasp maintainers",
    maintainer_email="maintainers@adaptive-grasp.dev",
    description="Bring-up of the grasping graph: graph runner, graph descriptions and parameter files, the one-click demo and the live Foxglove bridge.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "grasp_graph = grasp_bringup.executables:grasp_graph",
            "grasp_demo = grasp_bringup.demo:main",
            "foxglove_bridge = grasp_bringup.executables:foxglove_bridge",
        ],
    },
)

from setuptools import find_packages, setup

package_name = "adaptive_grasp"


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
    description="Minimal-force adaptive grasp control: chapter-2 backstepping and nested laws, chapter-3 switched law (3.27), baselines, supervisor flowchart, controller and supervisor nodes.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "grasp_controller = adaptive_grasp.executables:grasp_controller",
            "grasp_supervisor = adaptive_grasp.executables:grasp_supervisor",
        ],
    },
)

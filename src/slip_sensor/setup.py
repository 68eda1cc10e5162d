from setuptools import find_packages, setup

package_name = "slip_sensor"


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
    description="Two darkfield laser-mouse slip sensors: sensor model, driver node (sim, replay and evdev sources) and the streaming slip filter node (3.28), (3.29).",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "slip_sensor = slip_sensor.executables:slip_sensor",
            "slip_filter = slip_sensor.executables:slip_filter",
        ],
    },
)

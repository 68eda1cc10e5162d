from setuptools import find_packages, setup

package_name = "fsr_driver"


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
    description="FlexiForce A201 force sensing resistor: sensor model, calibration, driver node (sim, replay and hardware sources) and calibration tool.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "fsr_driver = fsr_driver.executables:fsr_driver",
            "fsr_calibrate = fsr_driver.calibrate_cli:main",
        ],
    },
)

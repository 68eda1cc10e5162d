from setuptools import find_packages, setup

package_name = "gripper_sim"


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
    description="Plant model of a two-finger gripper holding an object (translational and rotational Coulomb slip, contact stiffness, lift), object catalog, simulator node and gripper driver node.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "gripper_sim = gripper_sim.executables:gripper_sim",
            "gripper_driver = gripper_sim.executables:gripper_driver",
        ],
    },
)

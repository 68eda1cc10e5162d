from setuptools import find_packages, setup

package_name = "hf_analysis"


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
    description="Human-factors statistics of chapter 4: covariance, Pearson and Spearman tests, factor groups, factorised joint distribution, PCA with varimax rotation; CLI and offline node.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "hf_analysis = hf_analysis.cli:main",
            "hf_analysis_node = hf_analysis.node:main",
        ],
    },
)

from setuptools import find_packages, setup

package_name = "gait_phase"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        # the parameter files of config/ (symlinks to the workspace's), as share/<pkg>/config for colcon users
        ("share/" + package_name + "/config", ["config/gait_phase.yaml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="PI2-AAN maintainers",
    maintainer_email="maintainers@pi2aan.invalid",
    description=(
        "Gait-phase estimation with adaptive frequency oscillators, heel-strike phase correction and stride "
        "segmentation."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "phase_estimator = gait_phase.phase_estimator_node:main",
        ],
    },
)

from setuptools import find_packages, setup

package_name = "safe_orthosis_driver"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml", "PROTOCOL.md"]),
        # the parameter files of config/ (symlinks to the workspace's), as share/<pkg>/config for colcon users
        ("share/" + package_name + "/config", ["config/driver.yaml"]),
    ],
    install_requires=["setuptools", "numpy", "PyYAML"],
    zip_safe=True,
    maintainer="PI2-AAN maintainers",
    maintainer_email="maintainers@pi2aan.invalid",
    description=(
        "ROS 2 driver for the SAFE ankle-foot orthosis: UDP device protocol, safety limits, watchdog, fault handling, "
        "and a board emulator."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "orthosis_driver = safe_orthosis_driver.driver_node:main",
            "board_emulator = safe_orthosis_driver.emulator_main:main",
        ],
    },
)

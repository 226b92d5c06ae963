from setuptools import find_packages, setup

package_name = "osl_orthosis_driver"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        # the parameter files of config/ (symlinks to the workspace's), as share/<pkg>/config for colcon users
        ("share/" + package_name + "/config", ["config/osl_driver.yaml"]),
    ],
    install_requires=["setuptools", "numpy", "opensourceleg"],
    zip_safe=True,
    maintainer="PI2-AAN maintainers",
    maintainer_email="maintainers@pi2aan.invalid",
    description="ROS 2 orthosis driver over opensourceleg's actuator API, with the SAFE driver's safety rules.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "osl_driver = osl_orthosis_driver.osl_node:main",
        ],
    },
)

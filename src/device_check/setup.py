from setuptools import find_packages, setup

package_name = "device_check"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools", "numpy"],
    zip_safe=True,
    maintainer="PI2-AAN maintainers",
    maintainer_email="maintainers@pi2aan.invalid",
    description="The device contract's conformance kit: pi2aan-device-check against any running orthosis driver.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "pi2aan-device-check = device_check.check_node:main",
        ],
    },
)

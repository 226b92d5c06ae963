from setuptools import find_packages, setup

package_name = "pi2aan_controller"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        # the parameter files of config/ (symlinks to the workspace's), as share/<pkg>/config for colcon users
        ("share/" + package_name + "/config", ["config/pi2aan.yaml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="PI2-AAN maintainers",
    maintainer_email="maintainers@pi2aan.invalid",
    description=(
        "PI2-AAN: the phase-dependent impedance force field (1)-(5), the PI2-AAN landscape learner (6)-(14), "
        "comparison learners and the target trajectory."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "impedance_controller = pi2aan_controller.impedance_node:main",
            "pi2aan_learner = pi2aan_controller.learner_node:main",
        ],
    },
)

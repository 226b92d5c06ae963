from setuptools import find_packages, setup

package_name = "training_session"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        # the parameter files of config/ (symlinks to the workspace's), as share/<pkg>/config for colcon users
        ("share/" + package_name + "/config", ["config/session.yaml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="PI2-AAN maintainers",
    maintainer_email="maintainers@pi2aan.invalid",
    description=(
        "The experimental protocol (BSLN, T-1..4, PT-1..3): the session plan and timeline, the target trajectory "
        "built from the baseline, and the session manager node."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "session_manager = training_session.session_manager_node:main",
        ],
    },
)

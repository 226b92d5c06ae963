from setuptools import find_packages, setup

package_name = "session_bag"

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
        "rosbag2/MCAP session bags: a crash-safe split writer, a checked reader, recovery of a killed recorder's bag, "
        "a column-wise chunk scanner, the session recorder and player nodes."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "session_recorder = session_bag.recorder_node:main",
            "session_player = session_bag.player_node:main",
            "pi2aan-bag-recover = session_bag.recovery:main",
        ],
    },
)

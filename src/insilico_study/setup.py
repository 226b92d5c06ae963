from setuptools import find_packages, setup

package_name = "insilico_study"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test", "tests"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        # the parameter files of config/ (symlinks to the workspace's), as share/<pkg>/config for colcon users
        ("share/" + package_name + "/config",
         ["config/driver.yaml", "config/gait_phase.yaml", "config/orthosis_sim.yaml", "config/pi2aan.yaml",
          "config/session.yaml", "config/cluster_slurm.yaml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="PI2-AAN maintainers",
    maintainer_email="maintainers@pi2aan.invalid",
    description=(
        "The in-silico trial: the in-process closed loop of the node graph's cores, populations of simulated subjects "
        "through the protocol, and the comparison of learners."
    ),
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "pi2aan-study = insilico_study.study:main",
            "pi2aan-compare = insilico_study.compare:compare_main",
            "pi2aan-reproduce = insilico_study.reproduce:main",
            "pi2aan-sweep = insilico_study.sweep:main",
        ],
    },
)

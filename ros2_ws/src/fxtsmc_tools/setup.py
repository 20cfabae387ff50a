from glob import glob

from setuptools import setup

package_name = "fxtsmc_tools"

setup(
    name=package_name,
    version="0.2.0",
    packages=[package_name, package_name + ".commands"],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        # Kept for one release (CHANGELOG.md, 0.2.0): the graph and the launch files are fxtsmc_bringup's.
        ("lib/" + package_name, ["scripts/graph"]),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
    ],
    zip_safe=False,
    maintainer="fxtsmc developers",
    maintainer_email="fxtsmc@example.org",
    description="The fxtsmc command: thin subcommands over the studies, the bring-up and the bag report.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["fxtsmc = fxtsmc_tools.cli:main"]},
)

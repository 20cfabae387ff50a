from glob import glob

from setuptools import setup

package_name = "fxtsmc_tools"

setup(
    name=package_name,
    version="0.1.0",
    packages=[package_name, package_name + ".ros2cli", package_name + ".bag"],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("lib/" + package_name, ["scripts/graph"]),  # for `ros2 run fxtsmc_tools graph`
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),  # for `ros2 launch fxtsmc_tools ...`
    ],
    zip_safe=False,
    maintainer="fxtsmc developers",
    maintainer_email="fxtsmc@example.org",
    description="fxtsmc command line: simulate, bring-up, report, and ros2-compatible verbs for wheel-only installs.",
    license="Apache-2.0",
    entry_points={"console_scripts": [
        "fxtsmc = fxtsmc_tools.cli:main",
        "fxtsmc-ros2 = fxtsmc_tools.ros2cli.main:main",
    ]},
)

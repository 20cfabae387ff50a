from setuptools import setup

package_name = "fxtsmc_bag"

setup(
    name=package_name,
    version="0.2.0",
    packages=[package_name],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    zip_safe=False,
    maintainer="fxtsmc developers",
    maintainer_email="fxtsmc@example.org",
    description="A stand-in for rosbag2 for wheel-only ROS 2 installs: ros2 bag record, play, info, reindex in rosbag2's MCAP layout.",
    license="Apache-2.0",
    entry_points={"console_scripts": []},
)

from setuptools import setup

package_name = "fxtsmc_ros2cli"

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
    description="A stand-in for ros2cli for wheel-only ROS 2 installs: ros2 run, param, node, topic and bag verbs with ros2cli's syntax and output.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["fxtsmc-ros2 = fxtsmc_ros2cli.main:main"]},
)

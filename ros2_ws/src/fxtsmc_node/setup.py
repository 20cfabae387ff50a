from setuptools import setup

package_name = "fxtsmc_node"

setup(
    name=package_name,
    version="0.2.0",
    packages=[package_name],
    package_data={package_name: ["fxtsmc_loopback.xml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    zip_safe=False,
    maintainer="fxtsmc developers",
    maintainer_email="fxtsmc@example.org",
    description="The node runtime of the suite's nodes: executor, main, parameter tables, the DDS profile, the reset epoch.",
    license="Apache-2.0",
    entry_points={"console_scripts": []},
)

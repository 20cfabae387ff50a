from setuptools import setup

package_name = "fxtsmc_msgs_py"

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
    description="fxtsmc interface: topic names, QoS profiles, message/numpy conversion, diagnostic layouts.",
    license="Apache-2.0",
    entry_points={"console_scripts": []},
)

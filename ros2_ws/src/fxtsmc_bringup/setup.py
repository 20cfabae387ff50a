from glob import glob  # noqa: F401 (launch files)

from setuptools import setup

package_name = "fxtsmc_bringup"

setup(
    name=package_name,
    version="0.2.0",
    packages=[package_name],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("lib/" + package_name, ["scripts/graph", "scripts/view"]),  # for `ros2 run fxtsmc_bringup graph` and `view`
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),  # for `ros2 launch fxtsmc_bringup ...`
    ],
    zip_safe=False,
    maintainer="fxtsmc developers",
    maintainer_email="fxtsmc@example.org",
    description="Bring-up of the fxtsmc graph: processes, domains, the start gate, the run and its stop; the three nodes composed in one process; launch files.",
    license="Apache-2.0",
    entry_points={"console_scripts": []},
)

from setuptools import setup

package_name = "fxtsmc_controller"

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
    description="The nonsingular fixed-time sliding-mode law (Arteaga, Moulay, Defoort 2024) as a pure numpy core, and its controller node.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["controller = fxtsmc_controller.controller_node:main"]},
)

from setuptools import setup

package_name = "fxtsmc_sim"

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
    description="PyBullet plant, references, perturbations, scenarios, and the plant and trajectory nodes.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["plant = fxtsmc_sim.plant_node:main", "trajectory = fxtsmc_sim.trajectory_node:main"]},
)

from setuptools import setup

package_name = "fxtsmc_studies"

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
    description="The in-process experiments, no rclpy: the closed loop and its tape, the continuous-time run, compare, delay, sensing, sweep, design check, theory audit, fingerprint, tables and figures.",
    license="Apache-2.0",
    entry_points={"console_scripts": []},
)

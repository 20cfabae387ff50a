from setuptools import setup

package_name = "fxtsmc_robots"

setup(
    name=package_name,
    version="0.2.0",
    packages=[package_name],
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", ["fxtsmc_robots/config/paper.yaml", "fxtsmc_robots/config/iiwa7.yaml"]),
    ],
    package_data={package_name: ["urdf/*.urdf", "config/*.yaml"]},
    zip_safe=False,
    maintainer="fxtsmc developers",
    maintainer_email="fxtsmc@example.org",
    description="Every fact about the suite's robots: URDFs, joints, limits, damping, the analytic arm3 model, "
                "bounds sampled from any URDF, inertia bounds and the default controller parameters files.",
    license="Apache-2.0",
)

from setuptools import setup

package_name = "fxtsmc_arithmetic"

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
    description="The same numbers on every machine: numpy's and libm's kernels pinned for every process of the "
                "suite, and the small (n <= 7) products and solves of the experiments kept off BLAS.",
    license="Apache-2.0",
)

from setuptools import find_packages, setup

PACKAGE = "lta_bringup"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["data/*", "data/profiles/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "recorder = lta_bringup.recorder:main",
            "run = lta_bringup.run:main",
            "bag = lta_bringup.bag:main",
            "command_script = lta_bringup.command_script:main",
        ],
    },
)

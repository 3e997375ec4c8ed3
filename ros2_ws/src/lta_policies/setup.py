from setuptools import find_packages, setup

PACKAGE = "lta_policies"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={PACKAGE: ["data/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "locomotion_policy = lta_policies.locomotion_node:main",
            "gait_selector = lta_policies.gait_selector_node:main",
            "train = lta_policies.train:main",
        ],
    },
)

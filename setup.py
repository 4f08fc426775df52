"""The colcon / ament_python entry: the metadata, modules, scripts and package data are in
pyproject.toml (one place, the same for pip); this adds what an ament index needs."""
from setuptools import setup

PACKAGE = "furuta_tnmpc"

setup(data_files=[
    ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
    (f"share/{PACKAGE}", ["package.xml"]),
])

"""Packaging: the folders of the source tree installed under the one top-level name ``mbd``.

``observers/``, ``robot/`` and ``sam_models/`` stay where the layout has them and install as
``mbd.observers``, ``mbd.robot`` and ``mbd.sam_models`` (setuptools ``package_dir``), so that mbd
takes no generic top-level name (Robot Framework's distribution installs a package ``robot``).
Everything else is declared in pyproject.toml.
"""

from setuptools import find_namespace_packages, setup

FOLDERS = {"mbd": "mbd", "mbd.observers": "observers", "mbd.robot": "robot", "mbd.sam_models": "sam_models"}

packages: list[str] = []
for name, folder in FOLDERS.items():
    packages.append(name)
    packages.extend(
        f"{name}.{sub}" for sub in find_namespace_packages(folder, exclude=["__pycache__", "*.__pycache__"])
    )

setup(packages=packages, package_dir=FOLDERS)

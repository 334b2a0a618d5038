"""The one setup() of every cpt ament_python package: a package's setup.py names only its console
scripts; name, version, description, maintainer and license come from its package.xml, and every
non-Python file inside its Python package is package data (scenario YAMLs, a DDS profile).

Each src/<pkg>/package_setup.py is a symlink to this file, so colcon (which runs each setup.py from its
package's folder) and pip -e find it beside the setup.py that imports it.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

from setuptools import find_packages, setup


def setup_package(here: str, console_scripts: tuple[str, ...] = ()) -> None:
    """setup() for the package whose setup.py is ``here`` (its ``__file__``)."""
    root = Path(here).resolve().parent if Path(here).name == "setup.py" else Path(here)
    xml = ET.parse(root / "package.xml").getroot()
    name = xml.findtext("name")
    maintainer = xml.find("maintainer")
    data = sorted(str(p.relative_to(root / name)) for p in (root / name).rglob("*")
                  if p.is_file() and p.suffix not in (".py", ".pyc") and "__pycache__" not in p.parts)
    setup(
        name=name,
        version=xml.findtext("version"),
        packages=find_packages(str(root), exclude=["test", "test.*"]),
        data_files=[
            ("share/ament_index/resource_index/packages", [f"resource/{name}"]),
            (f"share/{name}", ["package.xml"]),
        ],
        package_data={name: data} if data else {},
        install_requires=["setuptools"],
        zip_safe=False,
        maintainer=maintainer.text,
        maintainer_email=maintainer.get("email"),
        description=xml.findtext("description"),
        license=xml.findtext("license"),
        entry_points={"console_scripts": list(console_scripts)} if console_scripts else {},
    )

"""Packaging beyond pyproject.toml: the bundled sites go into the wheel.

The sites live at the top of the repository (``networks/<site>/``, where
``make nets`` rebuilds them); a built package carries a copy as
``v2i2v/networks/<site>/``, where :data:`v2i2v.sites.site.NETWORKS_DIR` finds it.
"""

import shutil
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

SITE_FILES = ("site.yaml", "*.net.xml", "*.nod.xml", "*.edg.xml", "*.con.xml", "*.tll.xml", "*.netccfg")


class build_py_with_sites(build_py):
    """build_py that also copies networks/<site>/ into the package (not for editable installs,
    which find the sites in the checkout)."""

    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return
        source = Path(__file__).resolve().parent / "networks"
        target = Path(self.build_lib) / "v2i2v" / "networks"
        for site in sorted(p for p in source.iterdir() if (p / "site.yaml").is_file()):
            for pattern in SITE_FILES:
                for path in sorted(site.glob(pattern)):
                    (target / site.name).mkdir(parents=True, exist_ok=True)
                    shutil.copy2(path, target / site.name / path.name)


setup(cmdclass={"build_py": build_py_with_sites})

"""Build step: the wheel carries the example files without a second copy in git.

``data/scenarios/`` and ``configs/`` stay at the top of the repository; building
a wheel copies their files into ``dessim/_resources/`` of the build tree, where
:mod:`dessim.resources` finds them after a normal install. An editable install
skips the copy and reads the repository's folders instead. All other settings
are in pyproject.toml.
"""

from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

#: Must match dessim.resources.FOLDERS.
FOLDERS = ("configs", "data/scenarios")
ROOT = Path(__file__).resolve().parent


class BuildPyWithResources(build_py):
    """``build_py`` plus the example files under ``dessim/_resources/``."""

    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return
        target = Path(self.build_lib) / "dessim" / "_resources"
        for folder in FOLDERS:
            for source in sorted((ROOT / folder).iterdir()):
                if source.is_file() and not source.name.startswith("."):
                    destination = target / folder / source.name
                    self.mkpath(str(destination.parent))
                    self.copy_file(str(source), str(destination))


setup(cmdclass={"build_py": BuildPyWithResources})

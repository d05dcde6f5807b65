"""The example files that ship with dessim: the paper's scenarios and the study configs.

``data/scenarios/*.yaml`` (the missions of the paper's Figures 3 and 7) and
``configs/*`` (the Monte-Carlo studies, which refer to ``../data/scenarios/…``,
and the Foxglove layout) live once, at the top of the repository. A built wheel
carries copies under ``dessim/_resources/`` (made by the build step in
setup.py); an editable install or a checkout reads the repository's folders. In
both cases :func:`example_files` gives them with their paths relative to a
project folder, so that writing them into a new folder (``dessim init``) yields
a folder in which the shipped studies run as they do in the repository.
"""

from __future__ import annotations

from pathlib import Path

from dessim.errors import InputError
from dessim.files import atomic_write

#: The folders whose files ship, relative to the repository (and to ``_resources``).
FOLDERS: tuple[str, ...] = ("configs", "data/scenarios")

_PACKAGED = Path(__file__).resolve().parent / "_resources"
_CHECKOUT = Path(__file__).resolve().parents[1]


def resource_root() -> Path:
    """The folder holding ``configs/`` and ``data/scenarios/``: the wheel's copy or the checkout."""
    for root in (_PACKAGED, _CHECKOUT):
        if all((root / folder).is_dir() for folder in FOLDERS):
            return root
    raise InputError(str(_PACKAGED), "the example files are missing from this installation")


def example_files() -> dict[str, Path]:
    """Relative path (POSIX, e.g. ``configs/dmax_sweep.yaml``) → the shipped file."""
    root = resource_root()
    files: dict[str, Path] = {}
    for folder in FOLDERS:
        for path in sorted((root / folder).iterdir()):
            if path.is_file() and not path.name.startswith("."):
                files[f"{folder}/{path.name}"] = path
    return files


def write_examples(directory: str | Path, force: bool = False) -> list[Path]:
    """Copy the example files into ``directory``; returns the files written.

    Without ``force`` an existing file is never overwritten: the first one found
    raises :class:`InputError` naming it, before anything is written.
    """
    root = Path(directory)
    targets = {root / relative: source for relative, source in example_files().items()}
    if not force:
        for target in targets:
            if target.exists():
                raise InputError(str(target), "already exists; refusing to overwrite it")
    written = []
    for target, source in targets.items():
        try:
            target.parent.mkdir(parents=True, exist_ok=True)
            data = source.read_bytes()
        except OSError as error:
            raise InputError(str(target), f"cannot write ({error.strerror})") from None
        with atomic_write(target, "wb", what="the example file") as stream:
            stream.write(data)
        written.append(target)
    return written

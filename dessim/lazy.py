"""Lazy re-exports for a package's ``__init__`` (PEP 562), so that importing it stays cheap.

A package lists its public names and the modules that define them; the first
access to a name imports that module, and the value is then cached in the
package's namespace so later look-ups never come back here. ``dessim``,
``dessim.trace`` and ``studies`` export this way: ``import dessim`` loads no
numpy, SciPy, pandas or protobuf until a name that needs one is used.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping
from typing import Any


def lazy_exports(
    package: str, exports: Mapping[str, str]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of ``package`` for ``exports``.

    ``exports`` maps each public name to the module that defines it, absolute
    (``"dessim.noise"``) or relative to the package (``".writer"``).
    """

    def __getattr__(name: str) -> Any:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module, package), name)
        vars(sys.modules[package])[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted({*vars(sys.modules[package]), *exports})

    return __getattr__, __dir__

"""``dessim.trace`` is cheap to import, re-exports its public names, and never names a flag."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

import dessim.trace
from dessim.trace import schema

HEAVY = ("google.protobuf", "mcap", "matplotlib", "pandas")


def _loaded(statement: str) -> list[str]:
    code = f"import sys\n{statement}\nprint(' '.join(m for m in {HEAVY!r} if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return out.stdout.split()


@pytest.mark.parametrize("statement", ["import dessim.trace", "import dessim.trace.schema"])
def test_import_is_cheap(statement: str) -> None:
    """No protobuf, mcap, matplotlib or pandas, and so no protobuf class built at import."""
    assert _loaded(statement) == []


def test_public_names_resolve_lazily() -> None:
    exports = dessim.trace._EXPORTS
    assert sorted(dessim.trace.__all__) == sorted(exports)
    for name, module in exports.items():
        value = getattr(dessim.trace, name)
        assert value is getattr(sys.modules[f"dessim.trace{module}"], name)
    assert set(dessim.trace.__all__) <= set(dir(dessim.trace))
    with pytest.raises(AttributeError):
        _ = dessim.trace.no_such_name  # type: ignore[attr-defined]


def test_message_classes_built_once() -> None:
    classes = schema.message_classes()
    assert classes is schema.message_classes()
    assert {c.DESCRIPTOR.full_name for c in classes.values()} == {
        f"dessim.{name}" for name in schema.SCHEMA_FIELDS
    }
    assert schema.UAVStatus is classes["UAVStatus"]
    assert schema.EventMessage is classes["Event"]
    fields = [f.name for f in classes["CarrierStatus"].DESCRIPTOR.fields]
    assert fields == [name for name, _ in schema.SCHEMA_FIELDS["CarrierStatus"]]


def test_the_library_never_names_a_flag() -> None:
    """Flags are the command line's business: dessim/trace/ speaks of arguments."""
    package = Path(dessim.trace.__file__).parent
    for source in sorted(package.glob("*.py")):
        for number, line in enumerate(source.read_text().splitlines(), start=1):
            assert not re.search(r"--[a-z]", line), f"{source.name}:{number}: {line.strip()}"

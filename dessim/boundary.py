"""The file boundary: safe YAML loading and validation with one-line errors.

Every file dessim reads (scenario, noise, plan, study) passes through here, so
that bad input always reads the same way: ``FILE: field.path: problem`` (or
``ARGUMENT: field.path: problem`` for a library argument such as ``overrides``,
the dotted ``KEY=VALUE`` assignments of a scenario). YAML is
loaded with the safe loader only (tags that would construct Python objects are
refused); validation uses pydantic models whose error paths name the field.
"""

from __future__ import annotations

import copy
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from dessim.errors import InputError

ModelT = TypeVar("ModelT", bound=BaseModel)


def read_text(path: Path) -> str:
    """The file's text, or an InputError when it cannot be read."""
    try:
        return path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(str(path), "no such file") from None
    except IsADirectoryError:
        raise InputError(str(path), "is a directory, not a file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(str(path), f"cannot be read ({error.__class__.__name__})") from None


def parse_yaml_mapping(text: str, source: str) -> dict[str, Any]:
    """Parse YAML text whose top level must be a mapping (safe loader only)."""
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        problem = getattr(error, "problem", None) or "malformed YAML"
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise InputError(source, f"invalid YAML{where}: {problem}") from None
    if data is None:
        raise InputError(source, "the file is empty")
    if not isinstance(data, dict):
        kind = type(data).__name__
        raise InputError(source, f"the top level must be a mapping of keys, not a {kind}")
    return data


def load_yaml_mapping(path: Path) -> dict[str, Any]:
    """Read a YAML file whose top level is a mapping."""
    return parse_yaml_mapping(read_text(path), str(path))


def load_json_mapping(path: Path) -> dict[str, Any]:
    """Read a JSON file whose top level is an object."""
    text = read_text(path)
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise InputError(
            str(path), f"invalid JSON at line {error.lineno}, column {error.colno}: {error.msg}"
        ) from None
    if not isinstance(data, dict):
        raise InputError(str(path), "the top level must be a JSON object")
    return data


def _describe(error: Mapping[str, Any]) -> str:
    kind = str(error.get("type", ""))
    value = error.get("input")
    if kind == "extra_forbidden":
        return "unknown key"
    if kind == "missing":
        return "missing required key"
    if kind in {"finite_number"} or (isinstance(value, float) and not math.isfinite(value)):
        return f"must be a finite number (got {value})"
    message = str(error.get("msg", "invalid value"))
    message = message.removeprefix("Value error, ")
    shown = repr(value)
    if len(shown) > 40:
        shown = shown[:37] + "..."
    if isinstance(value, dict | list):
        return message[0].lower() + message[1:]
    return f"{message[0].lower() + message[1:]} (got {shown})"


def validate_model(
    model: type[ModelT], data: Any, source: str, prefix: Sequence[str | int] = ()
) -> ModelT:
    """Validate ``data`` against a pydantic model; the first problem becomes an InputError.

    ``prefix`` is the path of ``data`` inside its file (e.g. ``["noise"]`` in a study).
    """
    try:
        return model.model_validate(data)
    except ValidationError as error:
        first = error.errors()[0]
        location = [*prefix, *(part for part in first["loc"] if isinstance(part, str | int))]
        raise InputError(source, _describe(first), location) from None


def parse_assignment(text: str, source: str = "overrides") -> tuple[str, Any]:
    """Split ``KEY=VALUE``; the value is read as a YAML scalar or flow collection.

    ``source`` names the argument the text came from (``overrides``, ``params``)
    in the :class:`InputError` for a malformed assignment.
    """
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise InputError(source, f"expected KEY=VALUE, got {text!r}")
    try:
        value = yaml.safe_load(raw) if raw.strip() else ""
    except yaml.YAMLError:
        raise InputError(source, f"cannot read the value {raw!r}", key.split(".")) from None
    return key, value


def set_dotted(
    data: dict[str, Any],
    dotted: str,
    value: Any,
    model: type[BaseModel],
    source: str,
) -> dict[str, Any]:
    """A deep copy of ``data`` with ``dotted`` (e.g. ``uav.range``, ``tasks.0``) set to ``value``.

    The path is checked against the pydantic model's fields, so a misspelt key is
    reported even when the file leaves that key at its default.
    """
    parts = dotted.split(".")
    result = copy.deepcopy(data)
    node: Any = result
    current: type[BaseModel] | None = model
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise InputError(source, f"no list element {part!r}", parts[: depth + 1])
            index = int(part)
            if last:
                node[index] = value
            else:
                node = node[index]
            current = None
            continue
        if current is not None:
            if part not in current.model_fields:
                raise InputError(source, "unknown key", parts[: depth + 1])
            annotation = current.model_fields[part].annotation
            current = (
                annotation
                if isinstance(annotation, type) and issubclass(annotation, BaseModel)
                else None
            )
        if not isinstance(node, dict):
            raise InputError(source, "not a mapping", parts[:depth])
        if last:
            node[part] = value
        else:
            node = node.setdefault(part, {})
    return result


def known_dotted_path(dotted: str, model: type[BaseModel]) -> bool:
    """Whether ``dotted`` names a field of ``model`` (list indices accepted after a list field)."""
    current: type[BaseModel] | None = model
    for part in dotted.split("."):
        if current is None:
            return part.isdigit()
        if part not in current.model_fields:
            return False
        annotation = current.model_fields[part].annotation
        current = (
            annotation
            if isinstance(annotation, type) and issubclass(annotation, BaseModel)
            else None
        )
    return True


def apply_assignments(
    data: dict[str, Any],
    assignments: Sequence[tuple[str, Any]],
    model: type[BaseModel],
    source: str,
) -> dict[str, Any]:
    """Apply several dotted assignments in turn."""
    for dotted, value in assignments:
        data = set_dotted(data, dotted, value, model, source)
    return data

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
import os
import re
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Annotated, Any, TypeVar

import yaml
from pydantic import AfterValidator, BaseModel, Field, ValidationError

from dessim.errors import InputError, short_repr

ModelT = TypeVar("ModelT", bound=BaseModel)


#: Largest file dessim reads (bytes): 256 MiB holds ~3 million tasks in YAML.
MAX_FILE_BYTES = 256 * 1024 * 1024
#: Deepest nesting of mappings and lists accepted in a YAML or JSON file.
MAX_DEPTH = 64
#: Most nodes a YAML document may have with its aliases expanded (an "alias bomb"
#: of 9 levels of 9 aliases is 9**9 ≈ 387 million); a million-task file has ~4 million.
MAX_YAML_NODES = 20_000_000
#: Most aliases (``*name``) in one YAML document.
MAX_YAML_ALIASES = 10_000

#: The YAML 1.2 core schema (yaml.org/spec/1.2.2, 10.3), which every file is read with
#: (PyYAML implements YAML 1.1, whose octal ``010`` = 8, sexagesimal ``1:30`` = 90,
#: ``1_000``, booleans ``yes``/``on``/``off`` and timestamps are plain strings here):
#: null, booleans, decimal (``010`` is 10), ``0o`` octal and ``0x`` hex integers, floats
#: with an optional exponent (``1e3``, ``5e-324``), ``.inf`` and ``.nan``. PyYAML's merge
#: key ``<<`` is kept.
_CORE_SCHEMA: tuple[tuple[str, str, str], ...] = (
    ("tag:yaml.org,2002:null", r"^(?:~|null|Null|NULL|)$", "~nN"),
    ("tag:yaml.org,2002:bool", r"^(?:true|True|TRUE|false|False|FALSE)$", "tTfF"),
    ("tag:yaml.org,2002:int", r"^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$", "-+0123456789"),
    (
        "tag:yaml.org,2002:float",
        r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
        r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$",
        "-+0123456789.",
    ),
    ("tag:yaml.org,2002:merge", r"^(?:<<)$", "<"),
)

_PLAIN_FLOAT = re.compile(r"[-+]?[0-9]+\.[0-9]*\Z")
_PLAIN_INT = re.compile(r"[-+]?(?:0|[1-9][0-9]*)\Z")

_BaseLoader: type[yaml.SafeLoader] = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


_FLOAT_TAG = "tag:yaml.org,2002:float"
_INT_TAG = "tag:yaml.org,2002:int"


def _plain_numbers(children: list[Any]) -> list[Any] | None:
    """The numbers of a sequence of plain decimal scalars, or None if any is something else."""
    if not children or len(children) > 16:
        return None
    values: list[Any] = []
    for child in children:
        if type(child) is not yaml.ScalarNode or child.style is not None:
            return None
        if child.tag == _FLOAT_TAG and _PLAIN_FLOAT.match(child.value):
            values.append(float(child.value))
        elif child.tag == _INT_TAG and _PLAIN_INT.match(child.value):
            values.append(int(child.value))
        else:
            return None
    return values


class _Duplicate(Exception):
    """A key given twice in one mapping (raised while constructing, turned into InputError)."""

    def __init__(self, key: Any, first: int | None, second: int | None) -> None:
        super().__init__(key)
        self.key, self.first, self.second = key, first, second


def _line(node: Any) -> int | None:
    mark = getattr(node, "start_mark", None)
    return mark.line + 1 if mark is not None else None


def _check_duplicates(node: yaml.MappingNode) -> None:
    seen: dict[Any, Any] = {}
    for key_node, _ in node.value:
        if not isinstance(key_node, yaml.ScalarNode) or key_node.tag == "tag:yaml.org,2002:merge":
            continue
        key = (key_node.tag, key_node.value)
        if key in seen:
            raise _Duplicate(key_node.value, _line(seen[key]), _line(key_node))
        seen[key] = key_node


class _Loader(_BaseLoader):  # type: ignore[misc,valid-type]
    """The safe loader (C where libyaml is present) with YAML 1.2 floats, refusing
    duplicate keys, deep nesting and documents that grow too large through aliases."""

    def resolve(self, kind: Any, value: Any, implicit: Any) -> Any:
        # fast path for the plain decimals that make up task lists (same tags as YAML 1.1)
        if kind is yaml.ScalarNode and implicit[0] and isinstance(value, str):
            if _PLAIN_FLOAT.match(value):
                return "tag:yaml.org,2002:float"
            if _PLAIN_INT.match(value):
                return "tag:yaml.org,2002:int"
        return yaml.resolver.Resolver.resolve(self, kind, value, implicit)  # type: ignore[no-untyped-call]

    def construct_object(self, node: Any, deep: bool = False) -> Any:
        # fast path for a list of plain decimals (a task [x, y, z]); the same values as
        # PyYAML's constructors give, without a Python call per number
        if type(node) is yaml.SequenceNode and node not in self.constructed_objects:
            values = _plain_numbers(node.value)
            if values is not None:
                self.constructed_objects[node] = values
                return values
        return yaml.constructor.SafeConstructor.construct_object(self, node, deep=deep)

    def construct_mapping(self, node: Any, deep: bool = False) -> Any:
        if isinstance(node, yaml.MappingNode):
            _check_duplicates(node)
        return yaml.constructor.SafeConstructor.construct_mapping(self, node, deep=deep)

    def construct_document(self, node: Any) -> Any:
        _check_size(node)
        return yaml.constructor.SafeConstructor.construct_document(self, node)

    def construct_yaml_int(self, node: Any) -> int:
        """A core-schema integer: decimal whatever its leading zeros, ``0o`` octal, ``0x``
        hex (an explicit ``!!int`` with another spelling is refused as not a number)."""
        text = str(self.construct_scalar(node))
        try:
            if text.startswith(("0o", "0x")):
                return int(text[2:], 8 if text[1] == "o" else 16)
            return int(text, 10)
        except ValueError:
            raise yaml.constructor.ConstructorError(
                None, None, f"{short_repr(text)} is not a YAML 1.2 integer", node.start_mark
            ) from None


class _PurePythonLoader(yaml.SafeLoader):
    """The same rules on PyYAML's pure-Python loader (used when libyaml is missing; tested)."""

    resolve = _Loader.resolve
    construct_object = _Loader.construct_object
    construct_mapping = _Loader.construct_mapping
    construct_document = _Loader.construct_document
    construct_yaml_int = _Loader.construct_yaml_int


for _loader in (_Loader, _PurePythonLoader):
    _loader.yaml_implicit_resolvers = {}  # YAML 1.1's, replaced by the core schema
    for _tag, _pattern, _first in _CORE_SCHEMA:
        _starts: list[Any] = list(_first) + ([""] if _tag.endswith(":null") else [])
        _loader.add_implicit_resolver(_tag, re.compile(_pattern), _starts)
    _loader.add_constructor("tag:yaml.org,2002:int", _loader.construct_yaml_int)
    _loader.yaml_constructors = {
        tag: function
        for tag, function in _loader.yaml_constructors.items()
        if tag != "tag:yaml.org,2002:timestamp"  # no implicit dates: an explicit one is refused
    } | {"tag:yaml.org,2002:int": _loader.construct_yaml_int}


class _TooLarge(Exception):
    pass


def _check_size(root: Any) -> None:
    """Refuse a node graph that is too deep, or too large with its aliases expanded.

    A first pass over the collections checks the depth and whether any collection is
    shared (an alias); only then is the expanded size counted (:func:`_check_expansion`).
    Iterative: no recursion limit, whatever the depth.
    """
    seen: set[int] = set()
    shared = False
    stack: list[tuple[Any, int]] = [(root, 1)]
    scalar = yaml.ScalarNode
    while stack:
        node, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise _TooLarge(f"nested more than {MAX_DEPTH} levels deep")
        key = id(node)
        if key in seen:
            shared = True
            continue
        seen.add(key)
        if isinstance(node, yaml.MappingNode):
            children = [part for pair in node.value for part in pair]
        elif isinstance(node, yaml.SequenceNode):
            children = node.value
        else:
            continue
        for child in children:
            if type(child) is not scalar:
                stack.append((child, depth + 1))
    if shared:
        _check_expansion(root)


def _check_expansion(root: Any) -> None:
    """Count the nodes of ``root`` with aliases expanded, memoised (linear in distinct
    nodes); refuse too many, too many aliases, and an alias inside its own anchor."""
    sizes: dict[int, int] = {}
    aliases = 0
    stack: list[tuple[Any, bool]] = [(root, False)]
    on_path: set[int] = set()
    while stack:
        node, done = stack.pop()
        key = id(node)
        if done:
            on_path.discard(key)
            sizes[key] = 1 + sum(sizes.get(id(child), 1) for child in _children(node))
            if sizes[key] > MAX_YAML_NODES:
                raise _TooLarge(
                    f"more than {MAX_YAML_NODES:,} values once its aliases are expanded"
                )
            continue
        if key in sizes:
            aliases += 1
            if aliases > MAX_YAML_ALIASES:
                raise _TooLarge(f"more than {MAX_YAML_ALIASES:,} aliases")
            continue
        if key in on_path:
            raise _TooLarge("an alias refers to a collection that contains it")
        children = _children(node)
        if not children:
            sizes[key] = 1
            continue
        on_path.add(key)
        stack.append((node, True))
        stack.extend((child, False) for child in reversed(children))


def _children(node: Any) -> list[Any]:
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    if isinstance(node, yaml.MappingNode):
        return [part for pair in node.value for part in pair]
    return []


def yaml_loader(pure_python: bool = False) -> type[yaml.SafeLoader]:
    """The loader class dessim reads YAML with (``pure_python`` for PyYAML's own parser)."""
    return _PurePythonLoader if pure_python else _Loader


def load_yaml_text(text: str, source: str, *, pure_python: bool = False) -> Any:
    """Parse one YAML document with dessim's rules; problems are InputErrors naming ``source``."""
    try:
        return yaml.load(text, Loader=yaml_loader(pure_python))  # a safe loader
    except _Duplicate as error:
        lines = (
            f" (lines {error.first} and {error.second})"
            if error.first is not None and error.second is not None
            else ""
        )
        raise InputError(source, f"duplicate key {short_repr(error.key)}{lines}") from None
    except _TooLarge as error:
        raise InputError(source, f"the YAML document is refused: {error}") from None
    except RecursionError:
        raise InputError(
            source, f"the YAML document is nested more than {MAX_DEPTH} levels deep"
        ) from None
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        problem = getattr(error, "problem", None) or "malformed YAML"
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        if "maximum nesting depth" in str(problem):  # libyaml's own limit (1000)
            raise InputError(
                source, f"the YAML document is nested more than {MAX_DEPTH} levels deep"
            ) from None
        raise InputError(source, f"invalid YAML{where}: {str(problem)[:200]}") from None
    except (ValueError, OverflowError) as error:  # e.g. a timestamp out of range
        raise InputError(source, f"invalid YAML: {short_repr(str(error))}") from None


def read_bytes(path: Path, limit: int = MAX_FILE_BYTES) -> bytes:
    """The file's bytes, at most ``limit``: more is an InputError, whatever ``stat`` says
    (a device such as /dev/zero or a FIFO reports size 0), so at most ``limit`` + 1
    bytes are ever read."""
    try:
        with path.open("rb") as stream:
            size = os.fstat(stream.fileno()).st_size
            if size > limit:
                data = b""
            else:
                data = stream.read(limit + 1)
                size = len(data) if len(data) > limit else size
    except FileNotFoundError:
        raise InputError(str(path), "no such file") from None
    except IsADirectoryError:
        raise InputError(str(path), "is a directory, not a file") from None
    except OSError as error:
        raise InputError(str(path), f"cannot be read ({error.strerror})") from None
    except ValueError:  # an embedded NUL in the name
        raise InputError(short_repr(str(path)), "is not a valid file name") from None
    if size > limit or len(data) > limit:
        if len(data) > limit:  # stat did not know (a device, a FIFO, a growing file)
            raise InputError(str(path), f"holds more than the limit of {limit:,} bytes")
        raise InputError(str(path), f"the file is {size:,} bytes, more than the limit of {limit:,}")
    return data


def read_text(path: Path) -> str:
    """The file's text, or an InputError when it cannot be read, is too large
    (:func:`read_bytes`) or is not UTF-8."""
    data = read_bytes(path)
    try:  # universal newlines, as text mode reads them
        return data.decode("utf-8").replace("\r\n", "\n").replace("\r", "\n")
    except UnicodeDecodeError as error:
        raise InputError(
            str(path), f"is not UTF-8 text (byte {error.start}: {error.reason})"
        ) from None


class _NotFast(Exception):
    """The fast paths of :func:`parse_yaml_mapping` do not apply: parse with PyYAML."""


def _no_constant(name: str) -> Any:
    raise _NotFast(name)  # NaN, Infinity: JSON's, not YAML's; YAML reads them as text


def _json_mapping(text: str) -> dict[str, Any]:
    """A JSON document (YAML 1.2 reads JSON to the same values) by the C decoder: a
    million-task scenario in a second, where PyYAML takes half a minute. Anything the
    decoder refuses, duplicate keys, NaN, or nesting past MAX_DEPTH goes to PyYAML, whose
    messages (with line numbers) are the ones users see."""
    try:
        data = json.loads(text, object_pairs_hook=_refuse_duplicates, parse_constant=_no_constant)
    except (ValueError, _Duplicate, RecursionError):
        raise _NotFast from None
    if not isinstance(data, dict):
        raise _NotFast
    stack: list[tuple[Any, int]] = [(data, 1)]
    while stack:  # the depth limit, as for YAML
        node, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise _NotFast
        children = node.values() if isinstance(node, dict) else node
        stack.extend((child, depth + 1) for child in children if isinstance(child, dict | list))
    return data


#: A plain YAML 1.2 decimal number (int without a dot or exponent, else float).
_NUMBER = r"[-+]?(?:0|[1-9][0-9]*)(?:\.[0-9]*)?(?:[eE][-+]?[0-9]+)?"
_TASK_LINES = re.compile(
    rf"^( *)- \[ *({_NUMBER}) *, *({_NUMBER}) *, *({_NUMBER}) *\] *$", re.MULTILINE
)
#: Where a top-level block ends: a line that starts with neither a space nor ``-``.
_BLOCK_END = re.compile(r"\n(?=[^ \n-])")


def _numbers(texts: list[str]) -> list[int | float]:
    """Plain decimals as YAML 1.2 reads them: int without a dot or exponent, else float."""
    try:
        return [int(text) for text in texts]  # all integers (rare in large files)
    except ValueError:
        pass
    return [int(t) if "." not in t and "e" not in t and "E" not in t else float(t) for t in texts]


def _task_block(text: str) -> tuple[list[list[int | float]], str] | None:
    """The top-level ``tasks:`` block of a block-style YAML file when every item is a
    plain ``- [x, y, z]`` line of decimal numbers (how dessim and most tools write it):
    the tasks, read as YAML 1.2 reads them, and the text with those lines emptied (so
    PyYAML parses the rest with its line numbers unchanged and ``tasks`` null). None
    when the file has no such block: PyYAML then reads all of it."""
    start = 0 if text.startswith("tasks:") else text.find("\ntasks:") + 1
    if start == 0 and not text.startswith("tasks:"):
        return None
    head_end = text.find("\n", start)
    if head_end < 0 or text[start:head_end].strip() != "tasks:":
        return None
    stop = _BLOCK_END.search(text, head_end)
    end = stop.start() + 1 if stop is not None else len(text)
    block = text[head_end + 1 : end]
    found = _TASK_LINES.findall(block)
    lines = sum(1 for line in block.split("\n") if line.strip())
    if not found or len(found) != lines or len({row[0] for row in found}) != 1:
        return None
    values = _numbers([text for row in found for text in row[1:]])
    tasks = [values[k : k + 3] for k in range(0, len(values), 3)]
    return tasks, text[: head_end + 1] + "\n" * block.count("\n") + text[end:]


def parse_yaml_mapping(text: str, source: str) -> dict[str, Any]:
    """Parse YAML text whose top level must be a mapping (safe loader only).

    Two fast paths give the same values as PyYAML with the YAML 1.2 core schema, for
    the large files that make up scenarios: a JSON document, and a top-level ``tasks:``
    block of plain ``- [x, y, z]`` lines (:func:`_task_block`)."""
    if text.lstrip().startswith("{"):
        try:
            return _json_mapping(text)
        except _NotFast:
            pass
    block = _task_block(text)
    if block is not None:
        tasks, rest = block
        data = load_yaml_text(rest, source)
        if isinstance(data, dict) and data.get("tasks", ...) is None:
            data["tasks"] = tasks
            return data
    data = load_yaml_text(text, source)
    if data is None:
        raise InputError(source, "the file is empty")
    if not isinstance(data, dict):
        kind = type(data).__name__
        raise InputError(source, f"the top level must be a mapping of keys, not a {kind}")
    return data


def load_yaml_mapping(path: Path) -> dict[str, Any]:
    """Read a YAML file whose top level is a mapping."""
    return parse_yaml_mapping(read_text(path), str(path))


def _refuse_duplicates(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    result = dict(pairs)
    if len(result) != len(pairs):
        seen: set[str] = set()
        for key, _ in pairs:
            if key in seen:
                raise _Duplicate(key, None, None)
            seen.add(key)
    return result


def _json_key_lines(text: str, key: str) -> tuple[int, int] | None:
    """Lines of the first key given twice in one object, found by a slow re-scan."""
    decoder = json.JSONDecoder()
    whitespace = re.compile(r"[ \t\n\r]*")
    found: list[tuple[int, int]] = []

    def line_of(index: int) -> int:
        return text.count("\n", 0, index) + 1

    def value(index: int, depth: int) -> int:
        index = whitespace.match(text, index).end()  # type: ignore[union-attr]
        char = text[index : index + 1]
        if char == "{":
            index += 1
            seen: dict[str, int] = {}
            while True:
                index = whitespace.match(text, index).end()  # type: ignore[union-attr]
                if text[index : index + 1] == "}":
                    return index + 1
                name, end = json.decoder.scanstring(  # type: ignore[attr-defined]
                    text, index + 1
                )
                if name in seen and name == key and not found:
                    found.append((line_of(seen[name]), line_of(index)))
                seen.setdefault(name, index)
                index = whitespace.match(text, end).end() + 1  # type: ignore[union-attr]
                index = value(index, depth + 1)
                index = whitespace.match(text, index).end()  # type: ignore[union-attr]
                if text[index : index + 1] == ",":
                    index += 1
        if char == "[":
            index += 1
            while True:
                index = whitespace.match(text, index).end()  # type: ignore[union-attr]
                if text[index : index + 1] == "]":
                    return index + 1
                index = value(index, depth + 1)
                index = whitespace.match(text, index).end()  # type: ignore[union-attr]
                if text[index : index + 1] == ",":
                    index += 1
        _, end = decoder.raw_decode(text, index)
        return end

    try:
        value(0, 0)
    except (ValueError, IndexError, RecursionError):
        return None
    return found[0] if found else None


def load_json_mapping(path: Path) -> dict[str, Any]:
    """Read a JSON file whose top level is an object (no key twice in one object)."""
    text = read_text(path)
    try:
        data = json.loads(text, object_pairs_hook=_refuse_duplicates)
    except json.JSONDecodeError as error:
        raise InputError(
            str(path), f"invalid JSON at line {error.lineno}, column {error.colno}: {error.msg}"
        ) from None
    except _Duplicate as error:
        lines = _json_key_lines(text, error.key)
        where = f" (lines {lines[0]} and {lines[1]})" if lines else ""
        raise InputError(str(path), f"duplicate key {short_repr(error.key)}{where}") from None
    except RecursionError:  # the C decoder stops at the interpreter's recursion limit
        raise InputError(str(path), "the JSON document is nested too deeply") from None
    except ValueError as error:  # e.g. an integer of more than 4300 digits
        raise InputError(str(path), f"invalid JSON: {short_repr(str(error))}") from None
    if not isinstance(data, dict):
        raise InputError(str(path), "the top level must be a JSON object")
    return data


def printable(text: str) -> str:
    """``text`` if every character prints (no control character such as a carriage
    return, no line break, no bidirectional override); else a ValueError saying which."""
    for char in text:
        if not char.isprintable():
            raise ValueError(
                f"must hold printable characters only, not {char!a} (a control or "
                "formatting character)"
            )
    return text


#: A name a file gives (a scenario's ``name``): 1–200 printable characters.
PrintableName = Annotated[str, Field(min_length=1, max_length=200), AfterValidator(printable)]


def _describe(error: Mapping[str, Any]) -> str:
    kind = str(error.get("type", ""))
    value = error.get("input")
    if kind == "extra_forbidden":
        return "unknown key"
    if kind == "missing":
        return "missing required key"
    if kind in {"model_type", "model_attributes_type", "dataclass_type", "dict_type"}:
        return f"must be a mapping of keys (got {short_repr(value, 60)})"  # no class names
    if kind in {"finite_number"} or (isinstance(value, float) and not math.isfinite(value)):
        return f"must be a finite number (got {value})"
    message = str(error.get("msg", "invalid value"))
    message = message.removeprefix("Value error, ")
    shown = short_repr(value, 60)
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
        problems = error.errors()
        paths = [_data_path(data, problem["loc"], problem["type"]) for problem in problems]
        # A value that fits none of a union's members gets one error per member; the one
        # that got furthest into the value (a bad field of a mapping member) says most.
        chosen = max(
            (i for i, path in enumerate(paths) if path[: len(paths[0])] == paths[0]),
            key=lambda i: len(paths[i]),
        )
        location = [*prefix, *paths[chosen]]
        raise InputError(source, _describe(problems[chosen]), location) from None


def _data_path(data: Any, loc: Sequence[Any], kind: str) -> list[str | int]:
    """The error's location as a path into ``data``: the tags pydantic inserts for a
    union's members (``str``, a model's class name) are not keys of the data and go."""
    path: list[str | int] = []
    current = data
    last = len(loc) - 1
    for index, part in enumerate(loc):
        if isinstance(current, Mapping) and part in current:
            current = current[part]
        elif isinstance(current, list | tuple) and isinstance(part, int):
            current = current[part] if 0 <= part < len(current) else None
        elif not (isinstance(current, Mapping) and index == last and kind == "missing"):
            continue  # a union member's tag (the missing field itself is kept)
        path.append(part)
    return path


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
        value = load_yaml_text(raw, source) if raw.strip() else ""
    except InputError as error:
        raise InputError(
            source, f"cannot read the value {short_repr(raw)}: {error.problem}", key.split(".")
        ) from None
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

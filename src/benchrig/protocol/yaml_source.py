"""YAML loaded safely with the file position of every key and value kept for error messages.

Only YAML's plain data types are built (``yaml.SafeLoader`` semantics: no object construction);
a duplicate key, a custom tag or a syntax error is reported with ``file:line:column``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from benchrig.errors import ProtocolError

PathKey = tuple[str | int, ...]


@dataclass(frozen=True)
class Position:
    """A 1-based line and column in a named file."""

    file: str
    line: int
    column: int

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"


@dataclass
class YamlSource:
    """A parsed YAML document, its raw bytes and the position of every node by its path."""

    path: Path
    raw: bytes
    data: Any
    positions: dict[PathKey, Position] = field(default_factory=dict)
    key_positions: dict[PathKey, Position] = field(default_factory=dict)

    def position(self, path: PathKey) -> Position:
        """Position of the value at ``path``, or of its nearest ancestor that exists."""
        for end in range(len(path), -1, -1):
            prefix = path[:end]
            if end == len(path) and prefix in self.key_positions:
                return self.key_positions[prefix]
            if prefix in self.positions:
                return self.positions[prefix]
        return Position(str(self.path), 1, 1)

    def value_position(self, path: PathKey) -> Position:
        """Position of the value (not its key) at ``path``, or of the nearest ancestor."""
        for end in range(len(path), -1, -1):
            if path[:end] in self.positions:
                return self.positions[path[:end]]
        return Position(str(self.path), 1, 1)


_PLAIN_TAGS = frozenset({"tag:yaml.org,2002:map", "tag:yaml.org,2002:seq"})

#: More nodes than this (after alias expansion) is refused: no file of ours is that big, and an
#: alias bomb ("billion laughs") would otherwise exhaust memory.
MAX_NODES = 200_000


class _Builder:
    def __init__(self, name: str) -> None:
        self.name = name
        self.count = 0
        self.positions: dict[PathKey, Position] = {}
        self.key_positions: dict[PathKey, Position] = {}
        self.constructor = yaml.SafeLoader("")

    def pos(self, node: yaml.Node) -> Position:
        return Position(self.name, node.start_mark.line + 1, node.start_mark.column + 1)

    def build(self, node: yaml.Node, path: PathKey) -> Any:
        self.count += 1
        if self.count > MAX_NODES:
            raise self.error(node, f"document too large (over {MAX_NODES} nodes after aliases)")
        self.positions[path] = self.pos(node)
        if isinstance(node, yaml.ScalarNode):
            return self.scalar(node)
        if node.tag not in _PLAIN_TAGS:
            raise self.error(node, f"unsupported YAML tag {node.tag!r}: only plain data is allowed")
        if isinstance(node, yaml.MappingNode):
            return self.mapping(node, path)
        return [self.build(item, (*path, i)) for i, item in enumerate(node.value)]

    def mapping(self, node: yaml.MappingNode, path: PathKey) -> dict[str, Any]:
        self.constructor.flatten_mapping(node)
        result: dict[str, Any] = {}
        for key_node, value_node in node.value:
            key = self.key(key_node)
            if key in result:
                raise self.error(key_node, f"duplicate key {key!r}")
            self.key_positions[(*path, key)] = self.pos(key_node)
            result[key] = self.build(value_node, (*path, key))
        return result

    def key(self, node: yaml.Node) -> str:
        key = self.scalar(node)
        if not isinstance(key, str | int | float) or isinstance(key, bool):
            raise self.error(node, f"mapping key {key!r} must be a plain name")
        return str(key)

    def scalar(self, node: yaml.Node) -> Any:
        if not isinstance(node, yaml.ScalarNode):
            raise self.error(node, "a mapping key must be a scalar")
        try:
            return self.constructor.construct_object(node, deep=True)
        except yaml.constructor.ConstructorError as err:
            raise self.error(node, f"unsupported YAML value: {err.problem}") from err

    def error(self, node: yaml.Node, message: str) -> ProtocolError:
        return ProtocolError(f"{self.pos(node)}: {message}")


def _read(path: Path) -> bytes:
    try:
        return path.read_bytes()
    except FileNotFoundError:
        raise ProtocolError(f"{path}: file not found") from None
    except IsADirectoryError:
        raise ProtocolError(f"{path}: is a directory, expected a YAML file") from None
    except OSError as err:
        raise ProtocolError(f"{path}: cannot read: {err.strerror}") from err


def _decode(raw: bytes, name: str) -> str:
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as err:
        raise ProtocolError(f"{name}: not UTF-8 text (byte {err.start})") from err


def _compose(raw: bytes, name: str) -> yaml.Node:
    """The one YAML document of ``raw`` as nodes (positions kept)."""
    nodes = _documents(_decode(raw, name), name)
    if len(nodes) > 1:
        raise ProtocolError(f"{name}: holds {len(nodes)} YAML documents, expected one")
    if not nodes or nodes[0] is None:
        raise ProtocolError(f"{name}:1:1: the file is empty")
    node: yaml.Node = nodes[0]
    return node


def _documents(text: str, name: str) -> list[yaml.Node | None]:
    """Every YAML document of ``text`` as nodes; a syntax error with file, line and column."""
    try:
        return list(yaml.compose_all(text, Loader=yaml.SafeLoader))
    except yaml.MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        where = f"{name}:{mark.line + 1}:{mark.column + 1}" if mark else name
        problem = err.problem or err.context or "invalid YAML"
        raise ProtocolError(f"{where}: YAML syntax error: {problem}") from err
    except yaml.YAMLError as err:
        raise ProtocolError(f"{name}: YAML error: {err}") from err


def load_yaml(path: Path, raw: bytes | None = None) -> YamlSource:
    """Read and parse ``path`` (or ``raw``) into plain data with positions.

    Raises ``ProtocolError`` (exit 2) for a missing file, bad encoding or YAML syntax, with the
    file, line and column.
    """
    name = str(path)
    if raw is None:
        raw = _read(path)
    builder = _Builder(name)
    data = builder.build(_compose(raw, name), ())
    return YamlSource(path, raw, data, builder.positions, builder.key_positions)

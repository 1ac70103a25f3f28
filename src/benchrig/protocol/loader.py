"""Load protocol and rig files: every problem at once, each with file:line:column and the field."""

from __future__ import annotations

import difflib
import hashlib
import types
import typing
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Generic, TypeVar

from pydantic import BaseModel, ValidationError

from benchrig.errors import ProtocolError, RigError
from benchrig.protocol.rig_schema import Rig
from benchrig.protocol.schema import Protocol
from benchrig.protocol.yaml_source import PathKey, YamlSource, load_yaml

ModelT = TypeVar("ModelT", bound=BaseModel)

#: The rig used when none is named: the built-in simulated bench.
SIM_RIG_RESOURCE = "sim-rig.yaml"


@dataclass(frozen=True)
class Loaded(Generic[ModelT]):
    """A validated file: the model, its source (raw bytes, positions) and its SHA-256."""

    model: ModelT
    source: YamlSource

    @property
    def sha256(self) -> str:
        """Hex digest of the bytes as loaded."""
        return hashlib.sha256(self.source.raw).hexdigest()

    @property
    def path(self) -> Path:
        """The file it came from."""
        return self.source.path


def load_protocol(path: Path) -> Loaded[Protocol]:
    """Parse and validate a protocol file; raises ``ProtocolError`` listing every problem."""
    return _load(path, Protocol, ProtocolError, "protocol")


def load_rig(path: Path | None) -> Loaded[Rig]:
    """Parse and validate a rig file (``None``: the built-in simulated rig)."""
    if path is None:
        raw = resources.files("benchrig.data").joinpath(SIM_RIG_RESOURCE).read_bytes()
        return _load(Path(f"<built-in {SIM_RIG_RESOURCE}>"), Rig, RigError, "rig", raw)
    return _load(path, Rig, RigError, "rig")


def _load(
    path: Path,
    model: type[ModelT],
    error: type[ProtocolError] | type[RigError],
    what: str,
    raw: bytes | None = None,
) -> Loaded[ModelT]:
    try:
        source = load_yaml(path, raw)
    except ProtocolError as err:
        raise error(str(err)) from None
    if not isinstance(source.data, dict):
        raise error(
            f"{path}:1:1: a {what} file is a mapping of keys, got {type(source.data).__name__}"
        )
    try:
        validated = model.model_validate(source.data)
    except ValidationError as err:
        problems = format_validation_errors(err, source, model)
        count = f"{len(problems)} problem{'s' if len(problems) > 1 else ''}"
        message = f"{path}: invalid {what} file ({count}):\n  " + "\n  ".join(problems)
        if error is RigError:
            raise RigError(message) from None
        raise ProtocolError(message, problems) from None
    return Loaded(validated, source)


def format_validation_errors(
    err: ValidationError, source: YamlSource, root: type[BaseModel]
) -> list[str]:
    """One line per problem: ``file:line:col: field: message``, deduplicated, in file order."""
    seen: set[tuple[PathKey, str]] = set()
    lines: list[tuple[int, int, str]] = []
    for item in err.errors(include_url=False):
        loc = _clean_loc(item["loc"], source)
        message = _message(item, tuple(item["loc"]), root)
        if (loc, message) in seen:
            continue
        seen.add((loc, message))
        unknown_key = item["type"] == "extra_forbidden"
        pos = source.position(loc) if unknown_key else source.value_position(loc)
        lines.append((pos.line, pos.column, f"{pos}: {_dotted(loc) or '(top level)'}: {message}"))
    return [text for _, _, text in sorted(lines)]


def _clean_loc(loc: tuple[Any, ...], source: YamlSource) -> PathKey:
    """The path as written in the YAML: pydantic's union tags and type markers dropped."""
    cleaned: list[str | int] = []
    for i, part in enumerate(loc):
        candidate = (*cleaned, part)
        in_file = candidate in source.positions or candidate in source.key_positions
        last = i == len(loc) - 1
        if isinstance(part, int) or in_file or (last and not _is_marker(part)):
            cleaned.append(part)
    return tuple(cleaned)


def _is_marker(part: Any) -> bool:
    text = str(part)
    return any(ch in text for ch in "[](),") or text in {"float", "int", "str", "dict", "list"}


def _dotted(loc: PathKey) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _message(item: Any, loc: tuple[Any, ...], root: type[BaseModel]) -> str:
    """The problem in words; ``loc`` is pydantic's own (with union tags) to find allowed keys."""
    kind, msg, ctx = item["type"], item["msg"], item.get("ctx") or {}
    if kind == "extra_forbidden":
        allowed = _allowed_keys(root, loc[:-1])
        key = str(loc[-1]) if loc else "?"
        hint = difflib.get_close_matches(key, allowed, n=1)
        tip = f" (did you mean {hint[0]!r}?)" if hint else ""
        return f"unknown key {key!r}{tip}; allowed: {', '.join(allowed)}"
    if kind == "missing":
        return "required field is missing"
    if kind == "literal_error":
        return f"{msg[0].lower()}{msg[1:]}, got {item.get('input')!r}"
    if kind == "union_tag_invalid":
        tag = str(ctx.get("tag"))
        expected = [t.strip().strip("'") for t in str(ctx.get("expected_tags", "")).split(",")]
        what = "step" if ctx.get("discriminator") == "'kind'" else "method"
        hint = difflib.get_close_matches(tag, expected, n=1)
        tip = f" (did you mean {hint[0]!r}?)" if hint else ""
        return f"unknown {what} {tag!r}{tip}; allowed: {', '.join(expected)}"
    if kind == "union_tag_not_found":
        if ctx.get("discriminator") == "'kind'":
            return (
                "a step is a mapping with one key, the step kind, with its parameters as a "
                "mapping, e.g. '- hold: {duration: 1 s}'"
            )
        return f"needs the key {ctx.get('discriminator')}"
    if kind in {
        "greater_than",
        "greater_than_equal",
        "less_than",
        "less_than_equal",
        "too_short",
        "too_long",
    }:
        return f"{msg[0].lower()}{msg[1:]}, got {item.get('input')!r}"
    if kind in {"value_error", "assertion_error"}:
        return str(msg).removeprefix("Value error, ").removeprefix("Assertion failed, ")
    return f"{msg[0].lower()}{msg[1:]}"


def _allowed_keys(root: type[BaseModel], loc: tuple[Any, ...]) -> list[str]:
    """Field names of the model found at ``loc`` (following lists, dicts and tagged unions)."""
    annotation: Any = root
    for part in loc:
        annotation = _step_into(annotation, part)
        if annotation is None:
            return []
    model = _as_model(annotation, None)
    return [name for name in model.model_fields if name != "kind"] if model else []


def _members(annotation: Any) -> list[Any]:
    origin = typing.get_origin(annotation)
    if origin is typing.Annotated:
        return _members(typing.get_args(annotation)[0])
    if origin in (typing.Union, types.UnionType):
        return [m for a in typing.get_args(annotation) for m in _members(a)]
    return [annotation]


def _as_model(annotation: Any, tag: Any) -> type[BaseModel] | None:
    for member in _members(annotation):
        if isinstance(member, type) and issubclass(member, BaseModel):
            if tag is None:
                return member
            for discriminator in ("kind", "method"):
                field = member.model_fields.get(discriminator)
                if field is not None and field.default == tag:
                    return member
    return None


def _step_into(annotation: Any, part: str | int) -> Any:
    if isinstance(part, str) and _is_marker(part):
        return annotation  # pydantic's marker of a union member or a validator: same place
    for member in _members(annotation):
        origin = typing.get_origin(member)
        if origin in (list, tuple) and isinstance(part, int):
            return typing.get_args(member)[0]
        if origin is dict and isinstance(part, str):
            return typing.get_args(member)[1]
    models = [m for m in _members(annotation) if isinstance(m, type) and issubclass(m, BaseModel)]
    if len(models) > 1:
        return _as_model(annotation, part)  # a tagged union: pydantic puts the tag in the loc
    if models and isinstance(part, str) and part in models[0].model_fields:
        return models[0].model_fields[part].annotation
    return None

"""Load protocol and rig files: every problem at once, each with file:line:column and the field."""

from __future__ import annotations

import difflib
import functools
import hashlib
import types
import typing
from collections.abc import Callable
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Generic, TypeVar

from pydantic import BaseModel, ValidationError
from pydantic_core import ErrorDetails

from benchrig.errors import ProtocolError, RigError
from benchrig.protocol.rig_schema import Rig
from benchrig.protocol.schema import Protocol
from benchrig.protocol.yaml_source import PathKey, YamlSource, load_yaml

ModelT = TypeVar("ModelT", bound=BaseModel)
#: Where pydantic found a problem: keys, indices and its own union tags and type markers.
Loc = tuple[int | str, ...]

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


def load_rig(path: Path | None, raw: bytes | None = None) -> Loaded[Rig]:
    """Parse and validate a rig file (``None``: the built-in simulated rig; ``raw``: the file's
    bytes as kept elsewhere, e.g. a log's ``rig.yaml`` attachment, named ``path``)."""
    if path is None:
        raw = resources.files("benchrig.data").joinpath(SIM_RIG_RESOURCE).read_bytes()
        return _load(Path(f"<built-in {SIM_RIG_RESOURCE}>"), Rig, RigError, "rig", raw)
    return _load(path, Rig, RigError, "rig", raw)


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


def _clean_loc(loc: Loc, source: YamlSource) -> PathKey:
    """The path as written in the YAML: pydantic's union tags and type markers dropped."""
    cleaned: list[str | int] = []
    for i, part in enumerate(loc):
        candidate = (*cleaned, part)
        in_file = candidate in source.positions or candidate in source.key_positions
        last = i == len(loc) - 1
        if isinstance(part, int) or in_file or (last and not _is_marker(part)):
            cleaned.append(part)
    return tuple(cleaned)


def _is_marker(part: str | int) -> bool:
    text = str(part)
    return any(ch in text for ch in "[](),") or text in {"float", "int", "str", "dict", "list"}


def _dotted(loc: PathKey) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def _lower_first(text: str) -> str:
    return f"{text[0].lower()}{text[1:]}" if text else text


def _extra_forbidden(item: ErrorDetails, loc: Loc, root: type[BaseModel]) -> str:
    allowed = _allowed_keys(root, loc[:-1])
    key = str(loc[-1]) if loc else "?"
    return f"unknown key {key!r}{_did_you_mean(key, allowed)}; allowed: {', '.join(allowed)}"


def _union_tag_invalid(item: ErrorDetails, loc: Loc, root: type[BaseModel]) -> str:
    ctx = item.get("ctx") or {}
    tag = str(ctx.get("tag"))
    expected = [t.strip().strip("'") for t in str(ctx.get("expected_tags", "")).split(",")]
    what = "step" if ctx.get("discriminator") == "'kind'" else "method"
    return f"unknown {what} {tag!r}{_did_you_mean(tag, expected)}; allowed: {', '.join(expected)}"


def _union_tag_not_found(item: ErrorDetails, loc: Loc, root: type[BaseModel]) -> str:
    ctx = item.get("ctx") or {}
    if ctx.get("discriminator") == "'kind'":
        return (
            "a step is a mapping with one key, the step kind, with its parameters as a "
            "mapping, e.g. '- hold: {duration: 1 s}'"
        )
    return f"needs the key {ctx.get('discriminator')}"


def _with_input(item: ErrorDetails, loc: Loc, root: type[BaseModel]) -> str:
    return f"{_lower_first(item['msg'])}, got {item.get('input')!r}"


def _custom(item: ErrorDetails, loc: Loc, root: type[BaseModel]) -> str:
    return str(item["msg"]).removeprefix("Value error, ").removeprefix("Assertion failed, ")


def _did_you_mean(word: str, choices: list[str]) -> str:
    hint = difflib.get_close_matches(word, choices, n=1)
    return f" (did you mean {hint[0]!r}?)" if hint else ""


_Wording = Callable[[ErrorDetails, Loc, type[BaseModel]], str]

#: pydantic error type -> how it is said (the rest: pydantic's message, lower-cased).
_WORDINGS: dict[str, _Wording] = {
    "extra_forbidden": _extra_forbidden,
    "missing": lambda item, loc, root: "required field is missing",
    "literal_error": _with_input,
    "union_tag_invalid": _union_tag_invalid,
    "union_tag_not_found": _union_tag_not_found,
    "greater_than": _with_input,
    "greater_than_equal": _with_input,
    "less_than": _with_input,
    "less_than_equal": _with_input,
    "too_short": _with_input,
    "too_long": _with_input,
    "value_error": _custom,
    "assertion_error": _custom,
}


def _message(item: ErrorDetails, loc: Loc, root: type[BaseModel]) -> str:
    """The problem in words; ``loc`` is pydantic's own (with union tags) to find allowed keys."""
    wording = _WORDINGS.get(item["type"])
    return wording(item, loc, root) if wording else _lower_first(item["msg"])


def _allowed_keys(root: type[BaseModel], loc: Loc) -> list[str]:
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


def _models(annotation: Any) -> list[type[BaseModel]]:
    """The pydantic models among the members of ``annotation``."""
    return [m for m in _members(annotation) if isinstance(m, type) and issubclass(m, BaseModel)]


def _tag_of(model: type[BaseModel]) -> Any:
    """The default of the model's discriminator field (``kind`` or ``method``), if it has one."""
    for discriminator in ("kind", "method"):
        field = model.model_fields.get(discriminator)
        if field is not None:
            return field.default
    return None


def _as_model(annotation: Any, tag: Any) -> type[BaseModel] | None:
    """The model of ``annotation`` (of a tagged union: the member with ``tag``)."""
    models = _models(annotation)
    if tag is None:
        return models[0] if models else None
    return next((m for m in models if _tag_of(m) == tag), None)


def _container_item(annotation: Any, part: str | int) -> Any:
    """The item type of a list or tuple (``part`` an index) or a dict (``part`` a key)."""
    for member in _members(annotation):
        origin = typing.get_origin(member)
        if (origin in (list, tuple) and isinstance(part, int)) or (
            origin is dict and isinstance(part, str)
        ):
            return typing.get_args(member)[-1 if origin is dict else 0]
    return None


def _step_into(annotation: Any, part: str | int) -> Any:
    if isinstance(part, str) and _is_marker(part):
        return annotation  # pydantic's marker of a union member or a validator: same place
    item = _container_item(annotation, part)
    if item is not None:
        return item
    models = _models(annotation)
    if len(models) > 1:
        return _as_model(annotation, part)  # a tagged union: pydantic puts the tag in the loc
    if models and isinstance(part, str) and part in models[0].model_fields:
        return _field_annotation(models[0], part)
    return None


@functools.cache
def _field_annotations(model: type[BaseModel]) -> dict[str, Any]:
    """The model's field types with forward references resolved (``RepeatStep.steps`` is
    ``list[Step]``, a name defined after the class)."""
    return typing.get_type_hints(model, include_extras=True)


def _field_annotation(model: type[BaseModel], name: str) -> Any:
    annotation = model.model_fields[name].annotation
    if isinstance(annotation, typing.ForwardRef | str):
        return _field_annotations(model).get(name, annotation)
    return annotation

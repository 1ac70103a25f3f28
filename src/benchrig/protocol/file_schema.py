"""JSON Schema of protocol and rig files as people write them, for editors (`benchrig schema`).

Derived from the pydantic models the loader validates with, so it follows every field added
there, with three changes that make it describe the YAML rather than the validated data:

* a quantity is a number in SI units or a string with a unit of its dimension (``15 cm``);
  the schema names the units;
* a step is a mapping with one key, its kind (``- hold: {duration: 1 s}``), not an object with
  a ``kind`` field; a step without required parameters may be written with none
  (``- set_geometry:``);
* the tag of any other tagged union (a setup's ``method``) is required, as the loader says.

Unknown keys are refused everywhere (``additionalProperties: false``), as the loader refuses
them; what a schema cannot say (a value's relation to another, a preset's name) the loader
still checks.
"""

from __future__ import annotations

import re
from typing import Any, Literal

from pydantic import BaseModel
from pydantic.json_schema import GenerateJsonSchema, JsonSchemaMode, JsonSchemaValue
from pydantic_core import CoreSchema, core_schema

from benchrig.protocol.quantities import QuantityParser
from benchrig.protocol.rig_schema import Rig
from benchrig.protocol.schema import Protocol
from benchrig.units import SI_UNIT, UNITS

DIALECT = "https://json-schema.org/draft/2020-12/schema"
#: Discriminator of the step union: written as the one key of a step's mapping.
STEP_TAG = "kind"
_STEPS_MARK = "x-benchrig-steps"
_TAG_MARK = "x-benchrig-tag"
_NUMBER = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"

FileKind = Literal["protocol", "rig"]
MODELS: dict[str, type[BaseModel]] = {"protocol": Protocol, "rig": Rig}
TITLES = {"protocol": "benchrig protocol file", "rig": "benchrig rig file"}


def _units(dimension: str) -> tuple[list[str], str]:
    """The units a quantity may be written in, and its SI unit (of bare numbers)."""
    if dimension == "weight":
        return [*UNITS["force"], *UNITS["mass"]], "N"
    return list(UNITS[dimension]), SI_UNIT[dimension]


def quantity_schema(dimension: str, number: JsonSchemaValue) -> JsonSchemaValue:
    """A number (``number``: its schema with the model's bounds) or a string with a unit (no
    minus sign where the bounds refuse negative numbers: the other bounds are the loader's)."""
    units, si = _units(dimension)
    alternatives = "|".join(re.escape(u) for u in sorted(units, key=len, reverse=True))
    lower = number.get("minimum", number.get("exclusiveMinimum"))
    digits = _NUMBER.removeprefix("[-+]?") if lower is not None and lower >= 0 else _NUMBER
    sign = r"\+?" if digits != _NUMBER else ""
    text = {
        "type": "string",
        "pattern": rf"^\s*{sign}{digits}\s*(?:{alternatives})?\s*$",
        "description": f"a number and a unit: {', '.join(units)} (a bare number is in {si})",
    }
    return {"anyOf": [{**number, "description": f"in {si}"}, text]}


class FileSchemaGenerator(GenerateJsonSchema):
    """pydantic's generator with quantities, steps and tags as written in the files."""

    def function_before_schema(
        self, schema: core_schema.BeforeValidatorFunctionSchema
    ) -> JsonSchemaValue:
        """A quantity's parser: a number or a string with a unit; others as pydantic says."""
        parser = schema["function"]["function"]
        if isinstance(parser, QuantityParser):
            return quantity_schema(parser.dimension, self.generate_inner(schema["schema"]))
        return super().function_before_schema(schema)

    def tagged_union_schema(self, schema: core_schema.TaggedUnionSchema) -> JsonSchemaValue:
        """Steps as one-key mappings; other tagged unions marked for their tag to be required."""
        tag = schema["discriminator"]
        if tag != STEP_TAG:
            generated = super().tagged_union_schema(schema)
            generated.pop("discriminator", None)
            return {**generated, _TAG_MARK: tag}
        steps = []
        for kind, choice in schema["choices"].items():
            steps.append(
                {
                    "type": "object",
                    "properties": {str(kind): self.generate_inner(choice)},
                    "required": [str(kind)],
                    "additionalProperties": False,
                }
            )
        return {"oneOf": steps, _STEPS_MARK: True}

    def generate(self, schema: CoreSchema, mode: JsonSchemaMode = "validation") -> JsonSchemaValue:
        """The whole schema, its marked unions finished (needs the definitions)."""
        generated = super().generate(schema, mode)
        definitions = generated.get("$defs", {})
        _finish(generated, definitions)
        return generated


def _target(ref_holder: JsonSchemaValue, definitions: dict[str, Any]) -> dict[str, Any] | None:
    ref = ref_holder.get("$ref")
    if not isinstance(ref, str) or not ref.startswith("#/$defs/"):
        return None
    found = definitions.get(ref.removeprefix("#/$defs/"))
    return found if isinstance(found, dict) else None


def _finish_steps(union: dict[str, Any], definitions: dict[str, Any]) -> None:
    """Each step's model without its ``kind``; a step with nothing required may be null."""
    for step in union["oneOf"]:
        ((kind, params),) = step["properties"].items()
        model = _target(params, definitions)
        if model is None:
            continue
        step["title"] = kind
        if "description" in model:
            step["description"] = model["description"]
        model.get("properties", {}).pop(STEP_TAG, None)
        if STEP_TAG in model.get("required", []):
            model["required"].remove(STEP_TAG)
        if not model.get("required"):
            step["properties"][kind] = {"anyOf": [params, {"type": "null"}]}


def _finish_tag(union: dict[str, Any], tag: str, definitions: dict[str, Any]) -> None:
    """The tag of a tagged union is required in each of its members."""
    for member in union.get("oneOf", []):
        model = _target(member, definitions)
        if model is not None and tag not in model.setdefault("required", []):
            model["required"].append(tag)


def _finish(node: Any, definitions: dict[str, Any]) -> None:
    """Walk the schema and finish every marked union (once each: the marks are removed)."""
    if isinstance(node, list):
        for item in node:
            _finish(item, definitions)
        return
    if not isinstance(node, dict):
        return
    if node.pop(_STEPS_MARK, False):
        _finish_steps(node, definitions)
    tag = node.pop(_TAG_MARK, None)
    if tag is not None:
        _finish_tag(node, str(tag), definitions)
    for value in list(node.values()):
        _finish(value, definitions)


def file_schema(kind: FileKind) -> dict[str, Any]:
    """The JSON Schema (draft 2020-12) of a protocol or rig file as written."""
    model = MODELS[kind]
    generated = model.model_json_schema(schema_generator=FileSchemaGenerator, mode="validation")
    return {"$schema": DIALECT, **generated, "title": TITLES[kind]}

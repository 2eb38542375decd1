"""The shapes of what ocnet writes and reads back — manifests, log records, summaries — as JSON Schemas.

A run folder is ocnet's own output, but a resume reads it back as input: a record edited by hand, a
line from another command's log or a manifest field of the wrong type must be refused in one line
naming the file, the line and the field — never a ``KeyError`` half-way through a resume. Each reader
declares the shape it relies on here, and :func:`check` validates against it with ``jsonschema`` (the
reference implementation of JSON Schema: declarative schemas that read like documentation, and errors
that carry the path of the offending field).

Examples
--------
>>> from ocnet.records import check, obj, INTEGER
>>> check({"index": 3}, obj({"index": INTEGER}), "log.jsonl line 1", "--resume")
>>> check({"index": "a"}, obj({"index": INTEGER}), "log.jsonl line 1", "--resume")
Traceback (most recent call last):
ocnet.errors.OcnetInputError: --resume: log.jsonl line 1: index: 'a' is not of type 'integer'
"""

from __future__ import annotations

import dataclasses
import functools
import json
import types
import typing
from typing import Any

from .errors import OcnetInputError

Schema = dict[str, Any]

NUMBER: Schema = {"type": "number"}
INTEGER: Schema = {"type": "integer"}
COUNT: Schema = {"type": "integer", "minimum": 0}
STRING: Schema = {"type": "string"}
BOOLEAN: Schema = {"type": "boolean"}
NUMBERS: Schema = {"type": "array", "items": NUMBER}
NUMBER_MAP: Schema = {"type": "object", "additionalProperties": NUMBER}
"""A target's parameters: name → value."""
ANY_OBJECT: Schema = {"type": "object"}


def nullable(schema: Schema) -> Schema:
    """``schema`` or ``null``."""
    return {"anyOf": [schema, {"type": "null"}]}


def obj(required: dict[str, Schema], optional: dict[str, Schema] | None = None) -> Schema:
    """An object that has every key of ``required`` (and may have those of ``optional``), each of its
    shape; other keys are allowed (a newer ocnet may add fields a reader does not need)."""
    return {"type": "object", "required": sorted(required), "properties": {**(optional or {}), **required}}


def _of_type(hint: Any) -> Schema:
    origin = typing.get_origin(hint)
    if origin in (typing.Union, types.UnionType):
        options = [_of_type(a) for a in typing.get_args(hint)]
        return {"anyOf": options}
    if origin is list:
        (item,) = typing.get_args(hint) or (Any,)
        return {"type": "array", "items": _of_type(item)}
    if origin is dict or hint is dict:
        args = typing.get_args(hint)
        return {"type": "object", "additionalProperties": _of_type(args[1]) if args else {}}
    if hint is type(None):
        return {"type": "null"}
    if hint is bool:
        return BOOLEAN
    if hint is int:
        return INTEGER
    if hint is float:  # a non-finite float is written as null (Outcome.to_dict)
        return nullable(NUMBER)
    if hint is str:
        return STRING
    return {}


@functools.lru_cache(maxsize=None)
def _fields_of(cls: type) -> dict[str, str]:
    hints = typing.get_type_hints(cls)
    return {f.name: json.dumps(_of_type(hints[f.name])) for f in dataclasses.fields(cls)}


def dataclass_schema(cls: type, fields: tuple[str, ...] | None = None, skip: tuple[str, ...] = ()) -> Schema:
    """A dataclass as :func:`dataclasses.asdict` (then JSON) writes it, each field typed from the class's
    own annotations (one home for a record's shape: the class that writes it); ``fields`` narrows the
    required ones to those a log keeps, ``skip`` leaves some out."""
    every = _fields_of(cls)
    names = [n for n in (every if fields is None else fields) if n not in skip]
    return obj({n: json.loads(every[n]) for n in names})


MANIFEST_SCHEMA: Schema = obj(
    {"command": STRING, "settings": ANY_OBJECT},
    {"seed": nullable(INTEGER), "details": ANY_OBJECT, "argv": {"type": "array", "items": STRING},
     "created_utc": STRING, "git_commit": nullable(STRING), "versions": ANY_OBJECT, "platform": STRING,
     "resumes": {"type": "array", "items": ANY_OBJECT}},
)
"""A run folder's ``manifest.json`` (:class:`~ocnet.runs.RunDir`)."""


@functools.lru_cache(maxsize=64)
def _validator(text: str):
    from jsonschema import Draft202012Validator

    schema = json.loads(text)
    Draft202012Validator.check_schema(schema)
    return Draft202012Validator(schema)


def _where(error) -> str:
    path = ".".join(str(p) for p in error.absolute_path)
    return f"{path}: " if path else ""


def check(instance: Any, schema: Schema, source: str, field: str) -> None:
    """Refuse ``instance`` unless it has ``schema``'s shape: an :class:`~ocnet.errors.OcnetInputError`
    naming ``field``, then ``source`` (the file and line) and the offending key."""
    validator = _validator(json.dumps(schema, sort_keys=True))
    errors = list(validator.iter_errors(instance))
    if not errors:
        return
    # the most specific reason: the error deepest in the record (a wrong key's type, not its parent's branch)
    error = max(errors, key=lambda e: (len(e.absolute_path), e.relative_schema_path[0] not in ("then", "else")))

    message = error.message if len(error.message) <= 120 else error.message[:117] + "..."
    raise OcnetInputError(field, f"{source}: {_where(error)}{message}")

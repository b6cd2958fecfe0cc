"""The JSON Schema of the results folders' summary.json, and a small validator for it.

``results.schema.json`` (JSON Schema 2020-12): a ``run`` record shared by every command and one
part per command under ``$defs``. `validate` checks a document against it with the subset
of JSON Schema the file uses (type, const, enum, required, properties, additionalProperties,
items, allOf, anyOf, oneOf, local $ref), so no dependency is needed; any full validator (e.g. the
``jsonschema`` package) accepts the same file.
"""

from __future__ import annotations

import json
from functools import lru_cache
from pathlib import Path

SCHEMA = Path(__file__).with_name("results.schema.json")

_TYPES = {"object": dict, "array": list, "string": str, "boolean": bool, "null": type(None)}


@lru_cache(maxsize=1)
def schema() -> dict:
    """The schema, parsed."""
    return json.loads(SCHEMA.read_text(encoding="utf-8"))


def _is(kind: str, v) -> bool:
    if kind == "integer":
        return isinstance(v, int) and not isinstance(v, bool)
    if kind == "number":
        return isinstance(v, (int, float)) and not isinstance(v, bool)
    return isinstance(v, _TYPES[kind])


def _resolve(root: dict, ref: str) -> dict:
    if not ref.startswith("#/"):
        raise ValueError(f"only local references are supported, got {ref!r}")
    node = root
    for part in ref[2:].split("/"):
        node = node[part]
    return node


def _errors(s: dict, v, root: dict, where: str) -> list[str]:
    out: list[str] = []
    if "$ref" in s:
        out += _errors(_resolve(root, s["$ref"]), v, root, where)
    if "type" in s:
        kinds = s["type"] if isinstance(s["type"], list) else [s["type"]]
        if not any(_is(k, v) for k in kinds):
            return out + [f"{where}: expected {' or '.join(kinds)}, got {type(v).__name__} {v!r:.60}"]
    if "const" in s and v != s["const"]:
        out.append(f"{where}: expected {s['const']!r}, got {v!r:.60}")
    if "enum" in s and v not in s["enum"]:
        out.append(f"{where}: {v!r:.60} is not one of {s['enum']}")
    if isinstance(v, dict):
        out += [f"{where}: missing key {k!r}" for k in s.get("required", []) if k not in v]
        props = s.get("properties", {})
        for k, x in v.items():
            if k in props:
                out += _errors(props[k], x, root, f"{where}.{k}")
            elif s.get("additionalProperties") is False:
                out.append(f"{where}: unexpected key {k!r}")
            elif isinstance(s.get("additionalProperties"), dict):
                out += _errors(s["additionalProperties"], x, root, f"{where}.{k}")
    if isinstance(v, list) and "items" in s:
        for i, x in enumerate(v):
            out += _errors(s["items"], x, root, f"{where}[{i}]")
    for sub in s.get("allOf", []):
        out += _errors(sub, v, root, where)
    if "anyOf" in s and not any(not _errors(sub, v, root, where) for sub in s["anyOf"]):
        out.append(f"{where}: {v!r:.60} matches none of the allowed forms")
    if "oneOf" in s:
        matching = [sub for sub in s["oneOf"] if not _errors(sub, v, root, where)]
        if len(matching) != 1:
            # name the part the document says it is, with its own errors
            command = v.get("run", {}).get("command") if isinstance(v, dict) else None
            part = root.get("$defs", {}).get(command) if isinstance(command, str) else None
            detail = _errors(part, v, root, where) if part else []
            out += detail or [f"{where}: matches {len(matching)} of the {len(s['oneOf'])} forms, not exactly one"]
    return out


def validate(document, *, schema_: dict | None = None) -> list[str]:
    """The ways ``document`` (a parsed summary.json) breaks the schema; [] if it conforms.

    Raises nothing for a bad document: every problem is a message.

    Parameters
    ----------
    document : object
        The parsed document.
    schema_ : dict, optional
        Another schema to check against (default: the package's results schema).

    Returns
    -------
    list of str
        One message per departure.
    """
    root = schema() if schema_ is None else schema_
    return _errors(root, document, root, "summary.json")


__all__ = ["SCHEMA", "schema", "validate"]

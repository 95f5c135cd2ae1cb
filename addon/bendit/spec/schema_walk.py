"""The walk of a value through the schema (schema.py): types, bounds, names, references and
unknown fields, each problem as ``"<path>: <message>"``."""

from __future__ import annotations

import difflib
import json
from dataclasses import dataclass, field

from .errors import index_path, key_path
from .json_values import encodable, is_finite, is_integer, is_number, json_type
from .schema import (
    Array,
    Const,
    Either,
    Map,
    Name,
    Node,
    Number,
    Object,
    Ref,
    String,
    TemplateDefinition,
    Vector,
)


@dataclass
class SchemaWalk:
    """Checks a value against a schema node (schema.py), collecting ``"<path>: <message>"``
    problems and the names and references it meets (resolved by check_references)."""

    problems: list[str] = field(default_factory=list)
    names: dict[str, dict[str, str]] = field(default_factory=dict)  # kind -> name -> path
    refs: list[tuple[str, str, object]] = field(default_factory=list)  # (path, kind, name)

    def report(self, path: str, message: str) -> None:
        self.problems.append(f"{path}: {message}")

    def node(self, node: Node, value: object, path: str) -> None:
        match node:
            case Number():
                self._number(node, value, path)
            case Const():
                if not is_integer(value) or value != node.value:
                    self.report(path, f"must be {node.value}")
            case String() | Name() | Ref():
                self._string(node, value, path)
            case Vector():
                self._vector(node, value, path)
            case Array():
                self._array(node, value, path)
            case Map():
                self._map(node, value, path)
            case Object():
                self._object(node, value, path)
            case Either():
                self._either(node, value, path)
            case TemplateDefinition():
                self._template(value, path)

    def check_references(self) -> None:
        for path, kind, name in self.refs:
            if name not in self.names.get(kind, {}):
                self.report(path, f"unknown {kind} {str(name)!r}")

    def _number(self, node: Number, value: object, path: str) -> None:
        kind = "an integer" if node.integer else "a number"
        if not is_number(value):
            self.report(path, f"must be {kind}, got {json_type(value)}")
        elif not is_finite(value):
            got = value if isinstance(value, float) else "an integer beyond float range"
            self.report(path, f"must be finite, got {got}")
        elif node.integer and not isinstance(value, int):
            self.report(path, f"must be an integer, got {value!r}")
        elif not node.accepts(value):
            self.report(path, f"must be {node.bounds_text()}")

    def _string(self, node: String | Name | Ref, value: object, path: str) -> None:
        if not isinstance(value, str):
            self.report(path, f"must be a string, got {json_type(value)}")
        elif not value:
            self.report(path, "must not be empty")
        elif not encodable(value):  # a lone surrogate (JSON "\ud800"): no file can hold it
            self.report(path, "must be text UTF-8 can hold (it has a lone surrogate)")
        elif isinstance(node, String) and node.choices and value not in node.choices:
            self.report(path, "must be one of " + ", ".join(json.dumps(c) for c in node.choices))
        elif isinstance(node, Name):
            seen = self.names.setdefault(node.kind, {})
            if value in seen:
                self.report(path, f"duplicate {node.kind} name {value!r} (first at {seen[value]})")
            else:
                seen[value] = path
        elif isinstance(node, Ref):
            self.refs.append((path, node.kind, value))

    def _vector(self, node: Vector, value: object, path: str) -> None:
        if not isinstance(value, list):
            self.report(path, f"must be an array of {node.length} numbers, got {json_type(value)}")
        elif len(value) != node.length:
            self.report(path, f"must be {node.length} numbers, got {len(value)}")
        else:
            for i, item in enumerate(value):
                self._number(Number(), item, index_path(path, i))
                if node.limit is not None and is_finite(item) and abs(item) > node.limit:
                    self.report(index_path(path, i), f"must be within ±{node.limit:g} m of the origin, "
                                                     f"got {item:g}")

    def _array(self, node: Array, value: object, path: str) -> None:
        if not isinstance(value, list):
            self.report(path, f"must be an array, got {json_type(value)}")
            return
        if node.max_items == node.min_items and len(value) != node.min_items:
            self.report(path, f"needs exactly {node.min_items} {node.noun}")
        elif len(value) < node.min_items:
            self.report(path, f"needs at least {node.min_items} {node.noun}")
        elif node.max_items is not None and len(value) > node.max_items:
            self.report(path, f"needs at most {node.max_items} {node.noun}")
        for i, item in enumerate(value):
            self.node(node.item, item, index_path(path, i))

    def _map(self, node: Map, value: object, path: str) -> None:
        if not isinstance(value, dict):
            self.report(path, f"must be an object, got {json_type(value)}")
            return
        self._duplicates(value, path)
        for key, item in value.items():
            item_path = key_path(path, key)
            self.refs.append((item_path, node.key_kind, key))
            self.node(node.value, item, item_path)

    def _duplicates(self, value: dict[str, object], path: str) -> None:
        for key in getattr(value, "duplicate_keys", ()):
            self.report(key_path(path, key), "duplicate key (JSON keeps only the last value)")

    def _object(self, node: Object, value: object, path: str) -> None:
        if not isinstance(value, dict):
            self.report(path, f"must be an object, got {json_type(value)}")
            return
        self._duplicates(value, path)
        for key, member in node.fields.items():
            if key in value:
                self.node(member.node, value[key], key_path(path, key))
            elif member.required:
                self.report(key_path(path, key), "missing")
        for key in value:
            if key not in node.fields:
                self.report(key_path(path, key), "unknown field" + _did_you_mean(key, node))

    def _template(self, value: object, path: str) -> None:
        from ..templates.definition import TemplateDef

        if not isinstance(value, dict):
            self.report(path, f"must be an object (a template definition), got {json_type(value)}")
            return
        try:
            TemplateDef(value)
        except (ValueError, TypeError, KeyError, ArithmeticError) as exc:  # TemplateError is a ValueError
            self.report(path, str(exc))

    def _either(self, node: Either, value: object, path: str) -> None:
        for alternative in node.alternatives:
            if _node_json_type(alternative) == json_type(value):
                self.node(alternative, value, path)
                return
        wanted = " or ".join(_with_article(_node_json_type(a)) for a in node.alternatives)
        self.report(path, f"must be {wanted}, got {json_type(value)}")


def _node_json_type(node: Node) -> str:
    match node:
        case Number() | Const():
            return "number"
        case String() | Name() | Ref():
            return "string"
        case Vector() | Array():
            return "array"
        case _:
            return "object"


def _with_article(kind: str) -> str:
    return ("an " if kind[0] in "aeio" else "a ") + kind


def _did_you_mean(key: object, node: Object) -> str:
    close = difflib.get_close_matches(str(key), list(node.fields), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""

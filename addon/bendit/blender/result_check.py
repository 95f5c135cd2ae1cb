"""The fields of a design result that apply_result reads, checked before it makes anything: a
hand-edited, truncated or foreign result is refused with the JSON path of its bad field (a
ValueError), where Blender would raise on it half-way, or store text or NaN without a word."""

from __future__ import annotations

import json
from collections.abc import Callable
from typing import Any, TypeVar

from ..spec.json_values import is_finite, is_number

T = TypeVar("T")
_REQUIRED: Any = object()


def refusal(problem: str) -> ValueError:
    return ValueError(f"Not a usable Bend-It result: {problem}")


def _got(where: str, value: Any, wanted: str) -> ValueError:
    return refusal(f"{where} is {value!r}, not {wanted}")


def _key(where: str, key: str) -> str:
    """The path of a dict entry named by the user (a rod, a marker): quoted, it may hold dots."""
    return f"{where}[{json.dumps(key)}]"


def _field(parent: dict[str, Any], key: str, where: str, check: Callable[[Any, str], T],
           default: Any = _REQUIRED) -> T:
    """``parent[key]`` checked by ``check``; ``default`` where it is missing, else refused.
    ``where`` is the path of ``parent`` ("" for the result itself)."""
    if key not in parent:
        if default is _REQUIRED:
            raise refusal(f"{where or 'the result'} has no {key!r} field")
        return default
    return check(parent[key], f"{where}.{key}" if where else key)


def _object(value: Any, where: str) -> dict[str, Any]:
    if not isinstance(value, dict):
        raise _got(where, value, "an object")
    return value


def _list(value: Any, where: str) -> list[Any]:
    if not isinstance(value, list):
        raise _got(where, value, "a list")
    return value


def _name(value: Any, where: str) -> str:
    if not isinstance(value, str) or not value:
        raise _got(where, value, "a name")
    return value


def _flag(value: Any, where: str) -> bool:
    if not isinstance(value, bool):
        raise _got(where, value, "true or false")
    return value


def _number(value: Any, where: str) -> float:
    if not is_number(value):
        raise _got(where, value, "a number")
    return float(value)


def _finite(value: Any, where: str) -> float:
    if not is_finite(value):
        raise _got(where, value, "a finite number")
    return float(value)


def _score(value: Any, where: str) -> float | None:
    """A template's similarity score: a number, or null where it has none."""
    return None if value is None else _number(value, where)


def _radius(value: Any, where: str) -> float:
    if not is_finite(value) or value <= 0:
        raise _got(where, value, "a finite number > 0 (metres)")
    return float(value)


def _point(value: Any, where: str) -> list[float]:
    if not (isinstance(value, list) and len(value) == 3 and all(is_finite(c) for c in value)):
        raise _got(where, value, "3 finite numbers (metres)")
    return value


def _points(value: Any, where: str) -> list[list[float]]:
    return [_point(p, f"{where}[{i}]") for i, p in enumerate(_list(value, where))]


def _unique(names: dict[str, int], name: str, where: str, kind: str, i: int) -> None:
    """Record ``name`` as entry ``i`` of a list whose names must differ (two wires or two
    shape-key sets of one name: Blender would number the second and the layer mix them up)."""
    if name in names:
        raise refusal(f"{where}[{i}].name is {name!r}, as {where}[{names[name]}]'s is: {kind} names must differ")
    names[name] = i


def _check_spec(spec: dict[str, Any]) -> None:
    """What the layer reads of the embedded spec: the wire radius, which markers each pose
    targets, and the rod each marker is on."""
    material = _field(spec, "material", "spec", _object, {})
    _field(material, "radius", "spec.material", _radius, None)
    for i, pose in enumerate(_field(spec, "poses", "spec", _list, [])):
        where = f"spec.poses[{i}]"
        pose = _object(pose, where)
        _field(pose, "name", where, _name)
        _field(pose, "targets", where, _object, {})
    for i, marker in enumerate(_field(spec, "markers", "spec", _list, [])):
        where = f"spec.markers[{i}]"
        marker = _object(marker, where)
        _field(marker, "name", where, _name)
        _field(marker, "rod", where, _name)


def _check_template(template: Any, where: str) -> None:
    template = _object(template, where)
    _field(template, "type", where, _name)
    _field(template, "s_start", where, _finite)
    _field(template, "s_end", where, _finite)
    _field(template, "score", where, _score, None)
    for i, alternative in enumerate(_field(template, "alternatives", where, _list, [])):
        at = f"{where}.alternatives[{i}]"
        alternative = _object(alternative, at)
        _field(alternative, "type", at, _name)
        _field(alternative, "score", at, _score, None)


def _check_rods(rods: list[Any]) -> dict[str, int]:
    """The result's rods by name, with the number of points of each one's rest wire."""
    counts: dict[str, int] = {}
    names: dict[str, int] = {}
    for i, rod in enumerate(rods):
        where = f"rods[{i}]"
        if not isinstance(rod, dict):
            raise _got(where, rod, "a rod object")
        name = _field(rod, "name", where, _name)
        _unique(names, name, "rods", "rod", i)
        count = len(_field(rod, "rest_points", where, _points))
        if count < 2:
            raise refusal(f"{where}.rest_points: rod {name} has {count} rest point(s), a wire 2 or more")
        for j, template in enumerate(_field(rod, "templates", where, _list, [])):
            _check_template(template, f"{where}.templates[{j}]")
        counts[name] = count
    return counts


def _check_pose(pose: dict[str, Any], where: str, rods: dict[str, int]) -> None:
    name = pose["name"]
    _field(pose, "converged", where, _flag, False)
    points = _field(pose, "points", where, _object, {})
    for rod in rods.keys() & points.keys():
        at = _key(f"{where}.points", rod)
        count = len(_points(points[rod], at))
        if count != rods[rod]:
            raise refusal(f"{at}: pose {name} has {count} points of rod {rod}, its rest shape {rods[rod]}")
    for marker, place in _field(pose, "markers", where, _object, {}).items():
        _point(place, _key(f"{where}.markers", marker))
    for marker, error in _field(pose, "error", where, _object, {}).items():
        _number(error, _key(f"{where}.error", marker))


def check_result(result: dict[str, Any]) -> None:
    """Refuse a result (already known to have its "rods" list and "spec" object) with a field
    apply_result reads missing, of the wrong kind, not finite, or a name given twice."""
    _check_spec(result["spec"])
    rods = _check_rods(result["rods"])
    names: dict[str, int] = {}
    for i, pose in enumerate(_field(result, "poses", "", _list, [])):
        where = f"poses[{i}]"
        pose = _object(pose, where)
        _unique(names, _field(pose, "name", where, _name), "poses", "pose", i)
        _check_pose(pose, where, rods)

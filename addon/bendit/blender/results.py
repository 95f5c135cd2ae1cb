"""Write a design result back into the scene: wires, pose shape keys, markers, templates."""

from __future__ import annotations

import json
import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import bpy

from . import selection, targets, units
from .result_check import check_result, refusal

# Files from before results were kept per scene hold one collection of this name, shared by
# every scene that applied a result; each scene's own is now "Bend-It Results (<scene>)".
COLLECTION = "Bend-It Results"
# The scene's own results collection, by reference (custom ID property): a name can be taken,
# renamed or shared by another scene.
RESULTS_KEY = "bendit_results"
BASIS = "rest"
# Shape-key names hold 63 bytes of UTF-8 (object names, 255 since Blender 5.0, are longer).
KEY_NAME_BYTES = 63
# The number Blender appends to a name that is taken (".001").
_NUMBERED = re.compile(r"\.\d{3,}$")


@dataclass
class _Staged:
    """Objects built for a result but not yet in any scene, with the names they are meant to
    have once the previous result (which may hold those names) is gone. Each is recorded as
    soon as it exists, so that whatever fails after, discard() removes it."""

    objects: list[tuple[Any, str]] = field(default_factory=list)
    curves: list[Any] = field(default_factory=list)

    def curve(self, name: str) -> Any:
        curve = bpy.data.curves.new(name, "CURVE")
        self.curves.append(curve)
        return curve

    def add(self, ob: Any, rod: str, name: str) -> Any:
        self.objects.append((ob, name))
        ob.bendit.result_of = rod
        return ob

    def discard(self) -> None:
        _remove_objects([ob for ob, _ in self.objects], self.curves)


def _actions_of(ob: Any) -> list[Any]:
    """The actions keying a result object: its own (empties) and its wire's shape keys."""
    owners = [ob, getattr(ob.data, "shape_keys", None)]
    return [o.animation_data.action for o in owners
            if o is not None and o.animation_data is not None and o.animation_data.action]


def _remove_objects(objects: Sequence[Any], curves: Sequence[Any] = ()) -> None:
    """Remove result objects with their curves and actions, and ``curves`` (staged, perhaps
    for no object yet) where nothing else uses them: no 0-user leftovers piling up in the
    file on every re-apply."""
    actions = [a for ob in objects for a in _actions_of(ob)]
    data = [ob.data for ob in objects if ob.data is not None] + list(curves)
    for ob in objects:
        bpy.data.objects.remove(ob)
    for curve in {c.as_pointer(): c for c in data}.values():
        if curve.users == 0:
            bpy.data.curves.remove(curve)
    for action in {a.as_pointer(): a for a in actions}.values():
        if action.users == 0:
            bpy.data.actions.remove(action)


def _scenes_showing(coll: Any) -> list[Any]:
    return [s for s in bpy.data.scenes if coll in s.collection.children_recursive]


def _only_in(scene: Any, scenes: Sequence[Any]) -> bool:
    return all(s == scene for s in scenes)


def _claimed(coll: Any, scene: Any) -> bool:
    """Another scene refers to ``coll`` as its results collection."""
    return any(s.get(RESULTS_KEY) == coll for s in bpy.data.scenes if s != scene)


def _own_collection(scene: Any) -> bpy.types.Collection | None:
    """The scene's results collection: the one it refers to or, in a file from before results
    were per scene, the shared one once no other scene shows it. Never one another scene shows
    (a copied scene copies the reference too)."""
    for coll in (scene.get(RESULTS_KEY), bpy.data.collections.get(COLLECTION)):
        if (isinstance(coll, bpy.types.Collection) and not _claimed(coll, scene)
                and _only_in(scene, _scenes_showing(coll))):
            return coll
    return None


def _is_results(coll: Any) -> bool:
    return coll.name == COLLECTION or any(s.get(RESULTS_KEY) == coll for s in bpy.data.scenes)


def _results_collection(scene: Any) -> bpy.types.Collection:
    """The scene's own results collection, made and linked if needed; results collections
    other scenes show (the old shared one) are unlinked from this scene, left to them."""
    own = _own_collection(scene)
    for child in list(scene.collection.children):
        if child != own and _is_results(child) and not _only_in(scene, _scenes_showing(child)):
            scene.collection.children.unlink(child)
    if own is None:
        own = bpy.data.collections.new(f"{COLLECTION} ({scene.name})")
    if not _scenes_showing(own):
        scene.collection.children.link(own)
    scene[RESULTS_KEY] = own
    return own


def _clear_previous(scene: Any, own: Any) -> None:
    """Remove the earlier results this scene alone shows; one another scene also shows (an
    object the user linked there too) is theirs, only taken out of this scene's collection."""
    for ob in [ob for ob in scene.objects if ob.bendit.result_of]:
        if not _only_in(scene, ob.users_scene) and ob.name in own.objects:
            own.objects.unlink(ob)
    _remove_objects([ob for ob in scene.objects
                     if ob.bendit.result_of and _only_in(scene, ob.users_scene)])


def _commit(scene: Any, staged: _Staged) -> None:
    """Replace the previous result by the staged objects (nothing here depends on the result's
    data, so nothing here fails on it)."""
    own = _results_collection(scene)
    _clear_previous(scene, own)
    for ob, name in staged.objects:
        own.objects.link(ob)
        _rename(ob, name)


def _unnumbered(name: str) -> str:
    return _NUMBERED.sub("", name)


def _rename(ob: Any, name: str) -> None:
    """Give a staged object its name, and its curve, shape keys and actions the names they
    would have had if made under it, as on a first apply: they were made while the previous
    result held the names, so Blender numbered them ("wire.001Action", "Key.001")."""
    staged = ob.name
    ob.name = name
    if ob.data is not None:
        ob.data.name = name
    _rename_animation(ob, staged, ob.name, staged)
    key = getattr(ob.data, "shape_keys", None)
    if key is not None:
        was = key.name
        key.name = _unnumbered(was)  # Blender numbers it again where another key has the name
        _rename_animation(key, staged, ob.name, was)


def _rename_animation(owner: Any, staged: str, name: str, was: str) -> None:
    """Rename the action of ``owner`` (the object or its shape keys) as its object went from
    ``staged`` to ``name``: Blender names an action after the object keyed, for its shape keys
    too; and, on 4.4+, its slot after the owner (``was`` when made)."""
    anim = owner.animation_data
    if anim is None or anim.action is None:
        return
    action = _unnumbered(anim.action.name)
    anim.action.name = name + action[len(staged):] if action.startswith(staged) else action
    slot = getattr(anim, "action_slot", None)
    if slot is not None and slot.name_display == was:
        slot.name_display = owner.name


def _fit(text: str, suffix: str = "") -> str:
    """``text`` cut to a shape-key name with ``suffix``, never through a UTF-8 character."""
    room = KEY_NAME_BYTES - len(suffix.encode())
    return text.encode()[:room].decode(errors="ignore") + suffix


def _key_names(poses: Sequence[str]) -> list[str]:
    """A shape-key name per pose, in order: the pose's name where it fits and is not the
    basis's, else cut to fit and numbered (" #2", ...) apart from the basis and every other key."""
    exact = [name != BASIS and _fit(name) == name for name in poses]
    taken = {BASIS} | {name for name, ok in zip(poses, exact, strict=True) if ok}
    names = []
    for name, ok in zip(poses, exact, strict=True):
        if not ok:
            n = 2
            while _fit(name, f" #{n}") in taken:
                n += 1
            name = _fit(name, f" #{n}")
            taken.add(name)
        names.append(name)
    return names


def _wire(scene: Any, staged: _Staged, rod: dict[str, Any], radius_m: float) -> bpy.types.Object:
    name = f"{rod['name']}.wire"
    curve = staged.curve(name)
    ob = staged.add(bpy.data.objects.new(name, curve), rod["name"], name)
    curve.dimensions = "3D"
    curve.bevel_depth = radius_m / units.metres_per_unit(scene)
    curve.bevel_resolution, curve.use_fill_caps = 4, True
    spline = curve.splines.new("POLY")
    spline.points.add(len(rod["rest_points"]) - 1)
    for point, p in zip(spline.points, rod["rest_points"], strict=True):
        point.co = (*units.from_si(scene, p), 1.0)
    return ob


def _shown(keyed: Sequence[tuple[str, int]], about: Callable[[str], bool]) -> dict[int, int]:
    """Per frame, the index in ``keyed`` ((pose name, frame) pairs) of the pose shown there: the
    first one ``about`` what is shown (it targets a marker of that wire, or that marker), else
    the first. Two rigs keyed on the same frames give two poses a frame, one each."""
    shown: dict[int, int] = {}
    for i, (name, frame) in enumerate(keyed):
        if frame not in shown or (about(name) and not about(keyed[shown[frame]][0])):
            shown[frame] = i
    return shown


def _targeted(result: dict[str, Any]) -> dict[str, set[str]]:
    """Per pose of a result, the markers it has targets for."""
    return {p["name"]: set(p.get("targets", {})) for p in result["spec"].get("poses", [])}


def _about_wire(targeted: dict[str, set[str]], rod_of: dict[str, str], rod: str) -> Callable[[str], bool]:
    return lambda pose: any(rod_of.get(m) == rod for m in targeted.get(pose, ()))


def _pose_keys(scene: Any, wire: Any, rod: str, poses: Sequence[dict[str, Any]],
               frames: dict[str, int], about: Callable[[str], bool]) -> dict[int, str]:
    """One shape key per pose, keyed to 1 at its frame and 0 at the other poses' frames; returns
    the pose shown at each frame.

    Where poses share a frame, one is shown there (_shown): two keys at 1 would add their
    deformations into a shape no pose has. Keys are found by position, not by name: a pose's
    name may have been cut or numbered to make a key name.
    """
    wire.shape_key_add(name=BASIS)
    keyed = [(p, frames[p["name"]]) for p in poses
             if rod in p.get("points", {}) and p["name"] in frames]
    shown = _shown([(pose["name"], frame) for pose, frame in keyed], about)
    names = _key_names([pose["name"] for pose, _ in keyed])
    for (pose, _), name in zip(keyed, names, strict=True):
        key = wire.shape_key_add(name=name, from_mix=False)
        for item, p in zip(key.data, pose["points"][rod], strict=True):
            item.co = units.from_si(scene, p)
    for i, key in enumerate(wire.data.shape_keys.key_blocks[1:]):
        for frame, first in shown.items():
            key.value = 1.0 if first == i else 0.0
            key.keyframe_insert("value", frame=frame)
    return {frame: keyed[i][0]["name"] for frame, i in shown.items()}


def _marker_empties(scene: Any, staged: _Staged, poses: Sequence[dict[str, Any]],
                    frames: dict[str, int], shown: dict[str, dict[int, str]]) -> None:
    """Per marker a target (axes) and an achieved (sphere) empty, keyed at each pose frame; where
    poses share a frame, at the pose its wire shows there (``shown``: per rod, frame -> pose),
    else the first that has the marker there."""
    settings = scene.bendit
    for marker in settings.markers:
        for kind, shape in (("target", "PLAIN_AXES"), ("achieved", "SPHERE")):
            name = f"{marker.name}.{kind}"
            ob = staged.add(bpy.data.objects.new(name, None), marker.rod, name)
            ob.empty_display_type = shape
            ob.empty_display_size = 2.0 * settings.radius_mm * 1e-3 / units.metres_per_unit(scene)
            found = []
            for pose in poses:
                stored = settings.poses.get(pose["name"])
                if kind == "target":
                    where = targets.pose_targets(scene, stored).get(marker.name) if stored else None
                else:
                    where = pose.get("markers", {}).get(marker.name)
                if where is not None and pose["name"] in frames:
                    found.append((pose["name"], frames[pose["name"]], where))
            on_wire = set(shown.get(marker.rod, {}).values())  # a pose has one frame: shown at it
            for i in _shown([(pose, frame) for pose, frame, _ in found], on_wire.__contains__).values():
                ob.location = units.from_si(scene, found[i][2])
                ob.keyframe_insert("location", frame=found[i][1])


def _build(scene: Any, staged: _Staged, result: dict[str, Any]) -> dict[str, bpy.types.Object]:
    """The result's wires and marker empties, staged outside the scene."""
    settings = scene.bendit
    frames = {p.name: p.frame for p in settings.poses}
    radius = result["spec"].get("material", {}).get("radius", settings.radius_mm * 1e-3)
    poses = result.get("poses", [])
    targeted = _targeted(result)
    rod_of = {m["name"]: m["rod"] for m in result["spec"].get("markers", [])}
    wires, shown = {}, {}
    for rod in result.get("rods", []):
        wires[rod["name"]] = _wire(scene, staged, rod, radius)
        about = _about_wire(targeted, rod_of, rod["name"])
        shown[rod["name"]] = _pose_keys(scene, wires[rod["name"]], rod["name"], poses, frames, about)
    _marker_empties(scene, staged, poses, frames, shown)
    return wires


Values = dict[str, Any]


def _vector(value: Sequence[float]) -> tuple[float, float, float]:
    x, y, z = (float(c) for c in value)
    return x, y, z


def _pose_errors(settings: Any, poses: Sequence[dict[str, Any]]) -> list[tuple[Any, Values]]:
    """(stored pose or target, values) for each pose's convergence and errors."""
    writes: list[tuple[Any, Values]] = []
    for pose in poses:
        stored = settings.poses.get(pose["name"])
        if stored is None:
            continue
        errors = {name: float(e) for name, e in pose.get("error", {}).items()}
        markers = pose.get("markers", {})
        writes.append((stored, {"converged": bool(pose.get("converged", False)),
                                "error_max": max(errors.values(), default=-1.0)}))
        writes += [(t, {"error": errors.get(t.name, -1.0),
                        "achieved": _vector(markers.get(t.name, (0.0, 0.0, 0.0)))})
                   for t in stored.targets]
    return writes


def _score(entry: dict[str, Any]) -> float:
    """A template's similarity score; -1 where it has none (null: a generic template, a pinned one)."""
    score = entry.get("score")
    return -1.0 if score is None else float(score)


def template_label(rod: str, kind: str, s_start: float, s_end: float) -> str:
    """A template's line in the panel's list: rod, type and where it sits."""
    return f"{rod} {kind} {s_start:.2f}–{s_end:.2f}"


def _templates(rods: Sequence[dict[str, Any]]) -> list[tuple[Values, list[Values]]]:
    """(template values, alternatives' values) for each template of each rod."""
    rows = []
    for rod in rods:
        for t in rod.get("templates", []):
            s_start, s_end = float(t["s_start"]), float(t["s_end"])
            item = {"name": template_label(str(rod["name"]), str(t["type"]), s_start, s_end),
                    "rod": str(rod["name"]), "type": str(t["type"]),
                    "score": _score(t), "s_start": s_start, "s_end": s_end,
                    "params_json": json.dumps(t.get("params", {}))}
            alternatives = [{"name": str(a["type"]), "type": str(a["type"]),
                             "score": _score(a),
                             "params_json": json.dumps(a.get("params", {}))}
                            for a in t.get("alternatives", [])]
            rows.append((item, alternatives))
    return rows


def _assign(group: Any, values: Values) -> None:
    for name, value in values.items():
        setattr(group, name, value)


def _settings_writer(settings: Any, result: dict[str, Any]) -> Callable[[], None]:
    """A function writing the result into the scene settings, its values read (and so checked)
    now: called once the result's objects are in, it has nothing left to fail on."""
    errors = _pose_errors(settings, result.get("poses", []))
    templates = _templates(result.get("rods", []))
    stored = json.dumps(result)

    def write() -> None:
        for group, values in errors:
            _assign(group, values)
        settings.templates.clear()
        for item, alternatives in templates:
            added = settings.templates.add()
            _assign(added, item)
            for alternative in alternatives:
                _assign(added.alternatives.add(), alternative)
        settings.result_json = stored
    return write


def apply_result(scene: Any, result: dict[str, Any]) -> dict[str, bpy.types.Object]:
    """Replace earlier results with this one; return the wire object of each rod by rod name.

    All or nothing: the fields it reads are checked first (result_check, a ValueError naming
    the bad one), then everything is built outside the scene before the previous result is
    removed; on any error what was built is removed and the scene is as it was.
    The result is also kept as JSON in ``scene.bendit.result_json`` for the exports, which
    need the spec it embeds.
    """
    scene = selection.scene_or_context(scene)
    is_result = isinstance(result, dict) and result.get("bendit_result") == 1
    if not (is_result and isinstance(result.get("rods"), list) and isinstance(result.get("spec"), dict)):
        raise ValueError('Not a Bend-It result: it needs "bendit_result": 1, a "rods" list and the '
                         '"spec" it came from')
    check_result(result)
    staged = _Staged()
    try:  # check_result covers what is read: these are a backstop; on any failure, Ctrl+C too, nothing stays
        wires = _build(scene, staged, result)
        write = _settings_writer(scene.bendit, result)
    except KeyError as exc:
        staged.discard()
        raise refusal(f"it has no {exc} field") from exc
    except (TypeError, AttributeError, IndexError) as exc:
        staged.discard()
        raise refusal(f"a field holds the wrong kind of value ({exc})") from exc
    except BaseException:
        staged.discard()
        raise
    _commit(scene, staged)
    write()
    return wires

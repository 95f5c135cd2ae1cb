"""apply_result: a results collection per scene, shape keys for any pose name, all or nothing."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import bpy
import pytest
from bendit import blender as bb
from bendit.blender import results
from conftest import assert_close


def _setup(scene: bpy.types.Scene, rod: str, poses: dict[str, int]) -> bpy.types.Scene:
    """Poses at their frames, each with a target for marker ``<rod>.tip`` (no rig needed)."""
    for i, (name, frame) in enumerate(poses.items()):
        pose = scene.bendit.poses.add()
        pose.name, pose.frame = name, frame
        target = pose.targets.add()
        target.name, target.position = f"{rod}.tip", (0.03, 0.0, 0.001 * i)
    marker = scene.bendit.markers.add()
    marker.name, marker.rod = f"{rod}.tip", rod
    return scene


def _result(rod: str, poses: Sequence[str]) -> dict[str, Any]:
    """A result bending the rod up a millimetre more in each pose."""
    rest = [[0.01 * i, 0.0, 0.0] for i in range(4)]
    return {"bendit_result": 1, "status": "converged",
            "poses": [{"name": pose, "converged": True, "error": {f"{rod}.tip": 0.0},
                       "points": {rod: [[x, y, 0.001 * (i + 1)] for x, y, _ in rest]},
                       "markers": {f"{rod}.tip": [0.03, 0.0, 0.001 * (i + 1)]}}
                      for i, pose in enumerate(poses)],
            "rods": [{"name": rod, "rest_points": rest, "templates": []}],
            "spec": {"bendit_spec": 1, "rods": [{"name": rod, "points": rest}]}}


def _shown(scene: bpy.types.Scene) -> set[str]:
    return {ob.name for ob in scene.objects if ob.bendit.result_of}


def _expected(rod: str) -> set[str]:
    return {f"{rod}.wire", f"{rod}.tip.target", f"{rod}.tip.achieved"}


@pytest.fixture
def two_scenes(scene: bpy.types.Scene) -> tuple[bpy.types.Scene, bpy.types.Scene]:
    """Scenes A (rod "ra") and B (rod "rb") of one file, each with poses p, q."""
    scene.name = "A"
    return (_setup(scene, "ra", {"p": 1, "q": 10}),
            _setup(bpy.data.scenes.new("B"), "rb", {"p": 1, "q": 10}))


# ---- A results collection per scene.

def test_each_scene_shows_only_its_own_results(two_scenes):
    a, b = two_scenes
    bb.apply_result(a, _result("ra", ["p", "q"]))
    bb.apply_result(b, _result("rb", ["p", "q"]))
    bb.apply_result(a, _result("ra", ["p", "q"]))  # a second Design in A
    assert _shown(a) == _expected("ra") and _shown(b) == _expected("rb")
    own_a, own_b = a[results.RESULTS_KEY], b[results.RESULTS_KEY]
    assert own_a != own_b
    assert results._scenes_showing(own_a) == [a] and results._scenes_showing(own_b) == [b]


def test_the_results_collection_is_found_by_reference_after_a_rename_and_a_reload(
        scene, tmp_path: Path):
    _setup(scene, "ra", {"p": 1})
    bb.apply_result(scene, _result("ra", ["p"]))
    scene[results.RESULTS_KEY].name = "My results"
    path = tmp_path / "results.blend"
    bpy.ops.wm.save_as_mainfile(filepath=str(path))
    bpy.ops.wm.open_mainfile(filepath=str(path))
    scene = bpy.context.scene
    bb.apply_result(scene, _result("ra", ["p"]))
    assert [c.name for c in bpy.data.collections] == ["My results"]
    assert {ob.name for ob in bpy.data.collections["My results"].objects} == _expected("ra")


def _old_shared_collection(a: bpy.types.Scene, b: bpy.types.Scene) -> bpy.types.Collection:
    """What a file from before per-scene results holds: one collection, in both scenes, with
    the results of both."""
    coll = bpy.data.collections.new(results.COLLECTION)
    for scene, rod in ((a, "ra"), (b, "rb")):
        scene.collection.children.link(coll)
        for name in _expected(rod):
            ob = bpy.data.objects.new(f"old {name}", None)
            ob.bendit.result_of = rod
            coll.objects.link(ob)
    return coll


def test_a_file_with_the_old_shared_collection_is_cleaned_up_scene_by_scene(two_scenes):
    a, b = two_scenes
    old = _old_shared_collection(a, b)
    old_names = {f"old {n}" for n in _expected("ra") | _expected("rb")}
    bb.apply_result(a, _result("ra", ["p", "q"]))
    assert _shown(a) == _expected("ra")  # the shared collection left A's view
    assert _shown(b) == old_names  # B still shows what it showed, until it applies
    bb.apply_result(b, _result("rb", ["p", "q"]))
    assert b[results.RESULTS_KEY] == old  # B, the last to show it, takes it over
    assert _shown(a) == _expected("ra") and _shown(b) == _expected("rb")
    assert {ob.name for ob in bpy.data.objects} == _expected("ra") | _expected("rb")


# ---- Shape keys for any pose name.

LONG = "a_rather_long_armature_object_name_from_a_studio_pipeline_rig"  # 61 bytes


@pytest.mark.parametrize("poses", [
    {f"{LONG}.f1": 1, f"{LONG}.f120": 120},  # both cut to the same 63 bytes
    {"é" * 40: 1, "é" * 40 + "x": 5, "é" * 31: 9},  # 80 bytes: a cut through a character
], ids=["long", "multibyte"])
def test_poses_with_names_longer_than_a_shape_key_name_get_their_own_keys(scene, poses):
    _setup(scene, "ra", poses)
    result = _result("ra", list(poses))
    wire = bb.apply_result(scene, result)["ra"]
    keys = wire.data.shape_keys.key_blocks
    assert len({k.name for k in keys}) == len(keys) == len(poses) + 1
    for key, pose in zip(keys[1:], poses, strict=True):
        assert len(key.name.encode()) <= 63
        assert pose.startswith(key.name.split(" #")[0])
    _assert_one_key_per_frame(scene, wire, result)


def _assert_one_key_per_frame(scene: bpy.types.Scene, wire: bpy.types.Object,
                              result: dict[str, Any]) -> None:
    """At each pose's frame its own key, holding its points, is the only one at 1."""
    keys = wire.data.shape_keys.key_blocks
    for i, (pose, stored) in enumerate(zip(result["poses"], scene.bendit.poses, strict=True)):
        scene.frame_set(stored.frame)
        assert [k.value for k in keys[1:]] == [1.0 if j == i else 0.0 for j in range(len(keys) - 1)]
        assert_close([d.co for d in keys[i + 1].data], pose["points"]["ra"], 1e-7)


@pytest.mark.parametrize("basis", ["rest", "rest #2"])
def test_a_pose_named_like_the_basis_key_gets_its_own_key(scene, basis):
    poses = {"rest": 1, "up": 10, "rest #2": 20} if basis == "rest #2" else {"rest": 1, "up": 10}
    _setup(scene, "ra", poses)
    result = _result("ra", list(poses))
    wire = bb.apply_result(scene, result)["ra"]
    names = [k.name for k in wire.data.shape_keys.key_blocks]
    assert names[0] == results.BASIS and len(set(names)) == len(names)
    assert names[2:] == list(poses)[1:]  # names that fit and are free are kept as they are
    _assert_one_key_per_frame(scene, wire, result)


# ---- All or nothing.

def _state(scene: bpy.types.Scene) -> list[Any]:
    settings = scene.bendit
    data = (bpy.data.objects, bpy.data.curves, bpy.data.actions, bpy.data.shape_keys,
            bpy.data.collections)
    return [[sorted(d.keys()) for d in data], sorted(_shown(scene)), settings.result_json,
            [t.name for t in settings.templates],
            [(p.converged, p.error_max, [tuple(t.achieved) for t in p.targets])
             for p in settings.poses],
            [tuple(p.co) for p in bpy.data.objects["ra.wire"].data.splines[0].points],
            _played(scene)]


def _played(scene: bpy.types.Scene) -> list[Any]:
    """What the result objects show at each pose's frame."""
    shown = []
    for pose in scene.bendit.poses:
        scene.frame_set(pose.frame)
        keys = bpy.data.objects["ra.wire"].data.shape_keys.key_blocks
        shown.append(([k.value for k in keys], sorted((ob.name, tuple(ob.location))
                                                      for ob in scene.objects if ob.bendit.result_of)))
    return shown


def _bad_points(result: dict[str, Any]) -> None:
    result["poses"][1]["points"]["ra"].pop()


def _bad_template(result: dict[str, Any]) -> None:
    result["rods"][0]["templates"] = [{"type": "T3", "s_start": 0.2}]


def _bad_marker(result: dict[str, Any]) -> None:
    result["poses"][1]["markers"]["ra.tip"] = [0.0, 0.0]


def _no_rest_points(result: dict[str, Any]) -> None:
    del result["rods"][0]["rest_points"]


@pytest.mark.parametrize("breaks", [_bad_points, _bad_template, _bad_marker, _no_rest_points],
                         ids=["pose points", "template", "achieved marker", "no rest points"])
def test_a_result_that_fails_to_apply_leaves_the_previous_one(scene, breaks):
    _setup(scene, "ra", {"p": 1, "q": 10})
    bb.apply_result(scene, _result("ra", ["p", "q"]))
    before = _state(scene)
    broken = _result("ra", ["p", "q"])
    for pose in broken["poses"]:
        pose["error"]["ra.tip"], pose["converged"] = 0.5, False
    breaks(broken)
    with pytest.raises(ValueError):  # what a caller catches: never a bare KeyError
        bb.apply_result(scene, broken)
    assert _state(scene) == before


def test_two_rigs_keyed_on_the_same_frames_each_show_their_own_pose(scene):
    # Poses a.* target ra's tip, b.* rb's, on the same frames. Each wire showed the first pose of
    # the frame (b10: ra's pose a10, where rb's cable is slack), while its achieved empty showed
    # the last: wire and marker disagreed.
    scene.bendit.rods.add().name, scene.bendit.rods.add().name = "ra", "rb"
    for rod, prefix in (("ra", "a"), ("rb", "b")):
        _setup(scene, rod, {f"{prefix}1": 1, f"{prefix}10": 10})
    order = ["b1", "b10", "a1", "a10"]  # the other rig's poses first: each frame's first is not ra's
    rest = [[0.01 * i, 0.0, 0.0] for i in range(4)]
    bend = {name: 0.001 * (i + 1) for i, name in enumerate(order)}  # each pose its own shape
    result = {"bendit_result": 1, "status": "converged",
              "poses": [{"name": p, "converged": True,
                         "points": {r: [[x, y, bend[p]] for x, y, _ in rest] for r in ("ra", "rb")},
                         "markers": {f"{r}.tip": [0.03, 0.0, bend[p]] for r in ("ra", "rb")}} for p in order],
              "rods": [{"name": r, "rest_points": rest, "templates": []} for r in ("ra", "rb")],
              "spec": {"bendit_spec": 1, "rods": [{"name": r, "points": rest} for r in ("ra", "rb")],
                       "markers": [{"name": f"{r}.tip", "rod": r, "s": 1.0} for r in ("ra", "rb")],
                       "poses": [{"name": p, "targets": {f"r{p[0]}.tip": [0.03, 0, 0]}} for p in order]}}
    mid = scene.bendit.markers.add()  # a marker no pose targets follows its wire too (review)
    mid.name, mid.rod = "ra.mid", "ra"
    result["spec"]["markers"].append({"name": "ra.mid", "rod": "ra", "s": 0.5})
    for pose in result["poses"]:
        pose["markers"]["ra.mid"] = [0.015, 0.0, bend[pose["name"]]]
    wires = bb.apply_result(scene, result)
    for frame in (1, 10):
        scene.frame_set(frame)
        for rod, prefix in (("ra", "a"), ("rb", "b")):
            own = f"{prefix}{frame}"
            keys = wires[rod].data.shape_keys.key_blocks
            assert [k.name for k in keys[1:] if k.value == 1.0] == [own]
            assert scene.objects[f"{rod}.tip.achieved"].matrix_world.translation.z == pytest.approx(bend[own])
        assert scene.objects["ra.mid.achieved"].matrix_world.translation.z == pytest.approx(bend[f"a{frame}"])


@pytest.mark.parametrize("breaks, message", [
    (_bad_points, r'poses\[1\]\.points\["ra"\]: pose q has 3 points of rod ra, its rest shape 4'),
    (lambda r: r["rods"][0].update(rest_points=[[0.0, 0.0, 0.0]]),
     r"rods\[0\]\.rest_points: rod ra has 1 rest point\(s\), a wire 2 or more"),
], ids=["pose points", "one rest point"])
def test_a_result_of_the_wrong_shape_is_named(scene, breaks, message):
    # Both had read "zip() argument 2 is shorter than argument 1".
    _setup(scene, "ra", {"p": 1, "q": 10})
    broken = _result("ra", ["p", "q"])
    breaks(broken)
    with pytest.raises(ValueError, match=f"Not a usable Bend-It result: {message}"):
        bb.apply_result(scene, broken)


def _set(path: str, value: Any) -> Callable[[dict[str, Any]], None]:
    """A change of the result: ``value`` at ``path`` (keys and indices, dot-separated)."""
    *parents, last = [int(k) if k.isdigit() else k for k in path.split(".")]

    def change(result: dict[str, Any]) -> None:
        for key in parents:
            result = result[key]
        result[last] = value
    return change


def _twin_rod(result: dict[str, Any]) -> None:
    result["rods"].append(dict(result["rods"][0]))


# Each had failed half-way (an orphan object and curve left in the file, a SystemError) or
# been taken (two wires of one name, a NaN in the wire, "no" stored as converged).
@pytest.mark.parametrize("breaks, message", [
    (_set("rods.0.name", 5), r"rods\[0\]\.name is 5, not a name"),
    (_set("poses.0.name", None), r"poses\[0\]\.name is None, not a name"),
    (_twin_rod, r"rods\[1\]\.name is 'ra', as rods\[0\]'s is: rod names must differ"),
    (_set("rods.0.rest_points.2", [float("nan"), 0.0, 0.0]),
     r"rods\[0\]\.rest_points\[2\] is \[nan, 0\.0, 0\.0\], not 3 finite numbers"),
    (_set("poses.0.converged", "no"), r"poses\[0\]\.converged is 'no', not true or false"),
    (_set("poses.1.error", {"ra.tip": "x"}), r'poses\[1\]\.error\["ra.tip"\] is \'x\', not a number'),
    (_set("spec.material", {"radius": -1}), r"spec\.material\.radius is -1, not a finite number > 0"),
    (_set("rods.0.templates", [{"type": "T3", "s_start": 0.2, "s_end": 0.4, "alternatives": [{}]}]),
     r"rods\[0\]\.templates\[0\]\.alternatives\[0\] has no 'type' field"),
], ids=["rod name", "pose name", "twin rods", "nan rest point", "converged", "error", "radius", "alternative"])
def test_a_result_with_a_bad_field_is_refused_by_its_path_and_changes_nothing(scene, breaks, message):
    _setup(scene, "ra", {"p": 1, "q": 10})
    bb.apply_result(scene, _result("ra", ["p", "q"]))
    before = _state(scene)
    broken = _result("ra", ["p", "q"])
    breaks(broken)
    with pytest.raises(ValueError, match=f"^Not a usable Bend-It result: {message}"):
        bb.apply_result(scene, broken)
    assert _state(scene) == before


def test_a_result_failing_while_its_objects_are_made_leaves_nothing(scene, monkeypatch):
    # A field the checks let through and Blender refuses (a rod name of 5, were it not checked)
    # failed between making the wire and recording it: its object and curve stayed in the file.
    monkeypatch.setattr(results, "check_result", lambda _result: None, raising=False)
    _setup(scene, "ra", {"p": 1, "q": 10})
    bb.apply_result(scene, _result("ra", ["p", "q"]))
    before = _state(scene)
    broken = _result("ra", ["p", "q"])
    broken["rods"][0]["name"] = 5
    with pytest.raises(ValueError, match="wrong kind of value"):
        bb.apply_result(scene, broken)
    assert _state(scene) == before


def test_reapplying_a_result_keeps_the_names_of_its_actions_and_shape_keys(scene):
    # They had drifted ("ra.wireAction" -> "ra.wire.001Action", "Key" -> "Key.001"): made while
    # the previous result still held the names, and only the objects were renamed back.
    _setup(scene, "ra", {"p": 1, "q": 10})
    result = _result("ra", ["p", "q"])
    result["rods"].append({**result["rods"][0], "name": "rb"})  # two wires: two shape-key sets
    for pose in result["poses"]:
        pose["points"]["rb"] = pose["points"]["ra"]

    def names() -> list[list[str]]:
        slots = [f"{a.name}/{s.identifier}" for a in bpy.data.actions for s in getattr(a, "slots", ())]
        return [sorted(bpy.data.actions.keys()), sorted(bpy.data.shape_keys.keys()), sorted(slots)]

    bb.apply_result(scene, result)
    applied = names()
    assert applied[:2] == [["ra.tip.achievedAction", "ra.tip.targetAction", "ra.wireAction", "rb.wireAction"],
                           ["Key", "Key.001"]]
    bb.apply_result(scene, result)
    bb.apply_result(scene, result)
    assert names() == applied
    scene.frame_set(10)  # the renamed actions still play
    assert [k.value for k in bpy.data.objects["rb.wire"].data.shape_keys.key_blocks] == [1.0, 0.0, 1.0]

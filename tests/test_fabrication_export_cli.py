"""``python -m bendit export``: one file per rod, overview sheet, exit 2 on unmakeable pieces."""

from __future__ import annotations

import json

import numpy as np
import pytest
from bendit.cli import main
from emulators.bender import kabsch_rms_max, read_rows, rebuild
from emulators.results import SPATIAL, ZIGZAG, result_with, sampled


def _write(tmp_path, result):
    path = tmp_path / "result.json"
    path.write_text(json.dumps(result))
    return str(path)


LINE = [[0, 0, 0], [0.1, 0, 0]]


def _two_rods():
    return result_with([{"name": "zig", "rest_points": sampled(ZIGZAG), "templates": []},
                        {"name": "twist", "rest_points": sampled(SPATIAL), "templates": []}])


def test_lra_export_to_a_directory_writes_one_program_per_rod(tmp_path, capsys):
    out = tmp_path / "programs"
    assert main(["export", _write(tmp_path, _two_rods()), "--format", "lra",
                 "-o", f"{out}/"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["twist.csv", "zig.csv"]
    rebuilt = rebuild(read_rows((out / "twist.csv").read_text()))
    assert kabsch_rms_max(rebuilt, np.array(SPATIAL)) < 1e-4
    summary = capsys.readouterr().err
    assert "zig: cut" in summary and "3 bends" in summary


def test_ybc_export_with_a_prefix(tmp_path):
    prefix = tmp_path / "lamp"
    assert main(["export", _write(tmp_path, _two_rods()), "--format", "ybc", "-o", str(prefix),
                 "--quiet"]) == 0
    text = (tmp_path / "lamp_zig.ybc.csv").read_text()
    assert text.startswith("y_mm,b_deg,c_deg,command_deg,kind")
    # The shipped spring-steel table applies to r = 0.5 mm: commands exceed the angles.
    row = text.splitlines()[1].split(",")
    assert float(row[3]) > float(row[2]) > 0


def test_svg_export_draws_planar_pieces_and_the_overview(tmp_path):
    out = tmp_path / "drawings"
    out.mkdir()
    assert main(["export", _write(tmp_path, _two_rods()), "--format", "svg", "-o", str(out),
                 "--quiet"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["overview.svg", "zig.svg"]


def test_svg_named_as_a_file_is_the_prefix_of_several_rods_even_where_one_is_drawn(tmp_path):
    # Only the planar "zig" gets a drawing; "lamp.svg" had been taken as its own file name,
    # where lra made lamp_zig.csv and lamp_<other>.csv (audit).
    assert main(["export", _write(tmp_path, _two_rods()), "--format", "svg", "-o", str(tmp_path / "lamp.svg"),
                 "--quiet"]) == 0
    assert sorted(p.name for p in tmp_path.glob("lamp*")) == ["lamp_overview.svg", "lamp_zig.svg"]


@pytest.mark.parametrize(("rods", "problem"), [
    ([{"name": "a", "rest_points": LINE, "templates": None}], "rods[0].templates: not a list"),
    ([{"name": "a", "rest_points": LINE, "templates": [7]}], "rods[0].templates[0]: not an object"),
    ([{"name": "a", "rest_points": LINE, "templates": [{"type": "T9", "s_start": "a", "s_end": 0.5}]}],
     "rods[0].templates[0].s_start: not a number"),
], ids=["templates", "template", "s_start"])
def test_a_malformed_result_is_invalid_input_naming_the_path(tmp_path, capsys, rods, problem):
    # Each had crashed export with a traceback and exit 1 (audit).
    path = _write(tmp_path, result_with(rods))
    assert main(["export", path, "--format", "lra", "-o", str(tmp_path / "o")]) == 2
    assert problem in capsys.readouterr().err


def test_a_rod_that_is_not_an_object_is_invalid_input(tmp_path, capsys):
    result = result_with([{"name": "a", "rest_points": LINE}])
    result["rods"] = [3]
    assert main(["export", _write(tmp_path, result), "--format", "lra", "-o", str(tmp_path / "o")]) == 2
    assert "rods[0]: not an object" in capsys.readouterr().err


def test_a_result_with_a_byte_order_mark_is_read_as_servo_and_validate_read_it(tmp_path):
    path = tmp_path / "result.json"
    path.write_bytes(b"\xef\xbb\xbf" + json.dumps(_two_rods()).encode())
    assert main(["export", str(path), "--format", "lra", "-o", str(tmp_path / "o"), "--quiet"]) == 0


@pytest.mark.parametrize("content", [b"\x80", b"[" * 100_000], ids=["not utf-8", "deep"])
def test_an_unreadable_result_file_is_invalid_input(tmp_path, capsys, content):
    path = tmp_path / "result.json"
    path.write_bytes(content)
    assert main(["export", str(path), "--format", "lra", "-o", str(tmp_path / "o")]) == 2
    assert "result.json: not" in capsys.readouterr().err


def test_gcode_and_diwire_exports(tmp_path):
    path = _write(tmp_path, _two_rods())
    assert main(["export", path, "--format", "gcode", "-o", str(tmp_path / "g"), "--quiet"]) == 0
    assert "G91" in (tmp_path / "g_zig.gcode").read_text()
    assert main(["export", path, "--format", "diwire", "-o", str(tmp_path / "d"), "--quiet"]) == 0
    assert (tmp_path / "d_zig.diwire").read_bytes()[-1] == 127


def test_unmakeable_piece_exits_2_naming_rod_bend_and_length(tmp_path, capsys):
    short = [[0, 0, 0], [0.02, 0, 0], [0.025, 0.003, 0], [0.05, 0.003, 0]]
    result = result_with([{"name": "bad", "rest_points": short}])
    out = tmp_path / "out"
    assert main(["export", _write(tmp_path, result), "--format", "lra", "-o", f"{out}/"]) == 2
    err = capsys.readouterr().err
    assert "rod 'bad': bend 2: the straight before it is 5.83 mm" in err
    assert not out.exists() or not any(out.iterdir())


def test_machine_limits_default_from_the_wire_radius(tmp_path):
    result = _two_rods()
    del result["spec"]["machine"]
    result["spec"]["machine"] = {"pin_radius": 0.0025, "alpha_max_deg": 100.0}
    assert main(["export", _write(tmp_path, result), "--format", "lra", "-o",
                 str(tmp_path / "p"), "--quiet"]) == 0
    lines = (tmp_path / "p_zig.csv").read_text().splitlines()[1:]
    angles = [float(line.split(",")[2]) for line in lines]
    assert max(angles) <= 100.0 + 1e-6  # the 115° corner was rounded to fit alpha_max
    assert len(angles) == 5  # 4 bends and the end: the corner became two
    assert sum(angles) == pytest.approx(56.3099 + 115.3462 + 80.8377, abs=1e-3)


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_a_non_finite_rest_point_is_refused_naming_it(tmp_path, capsys, bad):
    # A NaN on a straight was dropped silently; an infinite corner raised from the SVD.
    points = sampled(ZIGZAG)
    points[3] = [bad, 0.0, 0.0]
    result = result_with([{"name": "zig", "rest_points": points, "templates": []}])
    assert main(["export", _write(tmp_path, result), "--format", "lra", "-o", str(tmp_path / "o"), "--quiet"]) == 2
    assert "rods[0].rest_points: point 3 is not finite" in capsys.readouterr().err
    assert not list(tmp_path.glob("o*"))


def test_machine_limits_of_the_embedded_spec_are_checked(tmp_path, capsys):
    result = result_with([{"name": "zig", "rest_points": sampled(ZIGZAG), "templates": []}],
                         machine={"d_min": -0.001})
    assert main(["export", _write(tmp_path, result), "--format", "lra", "-o", str(tmp_path / "o"), "--quiet"]) == 2
    assert "spec.machine.d_min: must be > 0" in capsys.readouterr().err


def test_a_spec_given_for_a_result_says_what_to_run(tmp_path, capsys):
    spec = tmp_path / "spec.json"
    spec.write_text(json.dumps({"bendit_spec": 1, "rods": []}))
    assert main(["export", str(spec), "--format", "lra", "-o", str(tmp_path / "out")]) == 2
    assert "this is a design spec, not a result: run simulate or design" in capsys.readouterr().err


def test_every_unmakeable_bend_of_every_rod_is_one_line(tmp_path, capsys):
    short = [[0, 0, 0], [0.02, 0, 0], [0.025, 0.003, 0], [0.05, 0.003, 0], [0.053, 0.0, 0], [0.08, 0.0, 0]]
    result = result_with([{"name": "bad", "rest_points": short}, {"name": "worse", "rest_points": short}])
    assert main(["export", _write(tmp_path, result), "--format", "lra", "-o", str(tmp_path / "out")]) == 2
    lines = capsys.readouterr().err.splitlines()
    # Each names the JSON path (spec-v1: a problem line names it), then the rod and the bend.
    assert [line.split(": ")[0:3] for line in lines] == [
        ["rods[0].rest_points", "rod 'bad'", "bend 2"], ["rods[0].rest_points", "rod 'bad'", "bend 4"],
        ["rods[1].rest_points", "rod 'worse'", "bend 2"], ["rods[1].rest_points", "rod 'worse'", "bend 4"]], lines
    assert all("shorter than d_min" in line for line in lines)


def test_a_rest_point_that_is_not_three_numbers_is_named(tmp_path, capsys):
    points = sampled(ZIGZAG)
    points[3] = ["0.01", 0.0, 0.0]
    result = result_with([{"name": "zig", "rest_points": points, "templates": []}])
    assert main(["export", _write(tmp_path, result), "--format", "lra", "-o", str(tmp_path / "o")]) == 2
    assert "rods[0].rest_points: point 3 is not 3 numbers" in capsys.readouterr().err


@pytest.mark.parametrize("version", [2, "1", True, None])
def test_a_result_of_another_version_is_refused(tmp_path, capsys, version):
    result = _two_rods()
    result["bendit_result"] = version
    assert main(["export", _write(tmp_path, result), "--format", "lra", "-o", str(tmp_path / "o")]) == 2
    assert "bendit_result: must be 1" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["export", "validate"])
def test_every_command_takes_threads(tmp_path, command):
    # spec-v1: --threads N sets parallelism; a script may pass it to every command.
    if command == "export":
        argv = ["export", _write(tmp_path, _two_rods()), "--format", "lra", "-o", str(tmp_path / "o")]
    else:
        spec = tmp_path / "spec.json"
        spec.write_text(json.dumps(_two_rods()["spec"] | {"supports": [{"rod": "zig", "s": 0, "type": "clamp"},
                                                                        {"rod": "twist", "s": 0, "type": "clamp"}],
                                                           "poses": [{"name": "p"}]}))
        argv = ["validate", str(spec)]
    assert main([*argv, "--threads", "2", "--quiet"]) == 0


def test_a_failed_result_and_rounded_corners_are_said_even_when_quiet(tmp_path, capsys):
    result = result_with([{"name": "sharp", "rest_points": [[0, 0, 0], [0.03, 0, 0], [0.0, 0.01, 0]],
                           "templates": []}])
    result["status"] = "failed"
    assert main(["export", _write(tmp_path, result), "--format", "lra", "-o", str(tmp_path / "o"), "--quiet"]) == 0
    err = capsys.readouterr().err
    assert "status: the result is 'failed'" in err
    assert "sharp: rounded 1 corners sharper than alpha_max" in err


def test_svg_of_a_rod_named_with_control_characters_is_well_formed_xml(tmp_path):
    import xml.etree.ElementTree as ET

    result = result_with([{"name": "vt\x0bx\uffff", "rest_points": sampled(ZIGZAG), "templates": []}])
    out = tmp_path / "svg"
    assert main(["export", _write(tmp_path, result), "--format", "svg", "-o", f"{out}/", "--quiet"]) == 0
    for sheet in out.iterdir():
        ET.parse(sheet)  # raised "not well-formed (invalid token)"


def test_a_bend_beyond_the_springback_table_is_named_by_rod_and_bend(tmp_path, capsys):
    result = result_with([{"name": "hook", "rest_points": [[0, 0, 0], [0.03, 0, 0], [0.0, 0.0015, 0]],
                           "templates": []}], machine={"d_min": 0.007, "alpha_max_deg": 179.0})
    assert main(["export", _write(tmp_path, result), "--format", "lra", "-o", str(tmp_path / "o")]) == 2
    (line,) = capsys.readouterr().err.splitlines()
    assert line.startswith("rod 'hook': bend 1: springback table: a 177.14° bend is outside")
    assert line.endswith("(spec.machine.springback_table)")


@pytest.mark.parametrize("far", [1e300, 10**400], ids=["1e300", "401 digits"])
def test_a_rest_point_beyond_a_kilometre_is_refused(tmp_path, capsys, far):
    # 1e300 had written G1 Xinf (and a traceback from diwire); a 401-digit integer an OverflowError.
    points = sampled(ZIGZAG)
    points[1] = [far, 0, 0]
    result = result_with([{"name": "zig", "rest_points": points, "templates": []}])
    for fmt in ("lra", "diwire"):
        assert main(["export", _write(tmp_path, result), "--format", fmt, "-o", str(tmp_path / "o")]) == 2
        assert "rods[0].rest_points: point 1 is beyond ±1000 m of the origin" in capsys.readouterr().err


def test_a_springback_table_that_is_not_a_regular_file_is_refused(tmp_path, capsys):
    result = result_with([{"name": "zig", "rest_points": sampled(ZIGZAG), "templates": []}],
                         machine={"d_min": 0.007, "alpha_max_deg": 120.0, "springback_table": "/dev/zero"})
    # It had hung, reading /dev/zero for ever.
    assert main(["export", _write(tmp_path, result), "--format", "lra", "-o", str(tmp_path / "o")]) == 2
    assert "springback table /dev/zero: not a regular file" in capsys.readouterr().err


def test_every_bend_the_diwire_cannot_take_of_every_rod_is_one_line(tmp_path, capsys):
    # 125° bends: within alpha_max = 130°, beyond the DIWire's 123° a move
    arm = [[0, 0, 0], [0.03, 0, 0], [0.03, 0.02, 0], [0.05, 0.02, 0], [0.032793, 0.044575, 0]]
    leg = [[0, 0, 0], [0.03, 0, 0], [0.012793, 0.024575, 0]]
    result = result_with([{"name": "arm", "rest_points": arm}, {"name": "leg", "rest_points": leg}],
                         machine={"d_min": 0.007, "alpha_max_deg": 130.0})
    out = tmp_path / "out"
    assert main(["export", _write(tmp_path, result), "--format", "diwire", "-o", f"{out}/", "--quiet"]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert [line.split(": ")[0:2] for line in lines] == [["rod 'arm'", "bend 3"], ["rod 'leg'", "bend 1"]], lines
    assert all("more than the DIWire's 123°" in line for line in lines)
    assert not out.exists() or not any(out.iterdir())


def test_a_bad_machine_setting_is_said_once_not_once_per_rod(tmp_path, capsys):
    rods = [{"name": f"zig{k}", "rest_points": sampled(ZIGZAG)} for k in range(3)]
    result = result_with(rods, machine={"d_min": 0.007, "alpha_max_deg": 120.0, "gcode": {"pin_up": "M8\nG1 X5"}})
    path = _write(tmp_path, result)
    assert main(["export", path, "--format", "gcode", "-o", str(tmp_path / "g"), "--quiet"]) == 2
    assert capsys.readouterr().err.splitlines() == [
        "spec.machine.gcode.pin_up: must be one line (it holds a line break or a control character): 'M8\\nG1 X5'"]

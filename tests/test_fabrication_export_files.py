"""``export`` writes all of its files or none, checks where they go before writing, and never
lets two of its own files share a name."""

from __future__ import annotations

import json
import os

import pytest
from bendit.cli import main
from emulators.results import ZIGZAG, result_with, sampled


def _result(tmp_path, *names):
    rods = [{"name": name, "rest_points": sampled(ZIGZAG), "templates": []} for name in names]
    path = tmp_path / "result.json"
    path.write_text(json.dumps(result_with(rods)))
    return str(path)


def test_rods_whose_names_clean_to_the_same_file_get_numbered_files(tmp_path, capsys):
    out = tmp_path / "col"
    assert main(["export", _result(tmp_path, "leg 1", "leg/1", "Leg_1"), "--format", "lra",
                 "-o", f"{out}/"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["Leg_1_3.csv", "leg_1.csv", "leg_1_2.csv"]
    assert "leg/1: leg_1.csv is taken by another file of this export, so this one is " \
           "leg_1_2.csv" in capsys.readouterr().err


def test_rods_with_names_too_long_for_a_file_name_get_distinct_shortened_files(tmp_path):
    out = tmp_path / "long"
    out.mkdir()  # an existing directory: its files were once checked with a name too long
    names = ["a" * 300, "a" * 299 + "b"]
    assert main(["export", _result(tmp_path, *names), "--format", "gcode", "-o", f"{out}/",
                 "--quiet"]) == 0
    files = sorted(p.name for p in out.iterdir())
    assert len(files) == 2 and all(len(name) <= 160 for name in files)
    assert files[0][:141] == files[1][:141] == "a" * 141 and files[0] != files[1]


def test_a_prefix_too_long_for_a_file_name_is_one_line_and_exit_2(tmp_path, capsys):
    out = tmp_path / "pre"
    out.mkdir()
    assert main(["export", _result(tmp_path, "zig"), "--format", "lra", "-o", str(out / ("p" * 300)),
                 "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot write it (File name too long)" in err
    assert list(out.iterdir()) == []


def test_a_rod_named_overview_does_not_replace_the_overview_sheet(tmp_path):
    out = tmp_path / "svg"
    assert main(["export", _result(tmp_path, "overview"), "--format", "svg", "-o", f"{out}/",
                 "--quiet"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["overview.svg", "overview_2.svg"]
    assert 'id="piece-overview"' in (out / "overview.svg").read_text()  # the sheet
    assert 'id="scale-bar"' in (out / "overview_2.svg").read_text()  # the rod's drawing


def test_lra_and_ybc_of_the_same_rods_live_side_by_side(tmp_path):
    path, out = _result(tmp_path, "zig"), f"{tmp_path / 'p'}/"
    assert main(["export", path, "--format", "lra", "-o", out, "--quiet"]) == 0
    assert main(["export", path, "--format", "ybc", "-o", out, "--quiet"]) == 0
    assert (tmp_path / "p" / "zig.csv").read_text().startswith("length_mm,")
    assert (tmp_path / "p" / "zig.ybc.csv").read_text().startswith("y_mm,")


def test_an_output_below_a_file_is_one_line_and_exit_2(tmp_path, capsys):
    blocker = tmp_path / "afile"
    blocker.write_text("mine\n")
    assert main(["export", _result(tmp_path, "zig"), "--format", "lra",
                 "-o", str(blocker / "sub" / "x"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{blocker} is a file, not a directory" in err
    assert blocker.read_text() == "mine\n"


def test_a_directory_in_place_of_a_file_stops_the_export_before_any_file(tmp_path, capsys):
    out = tmp_path / "part"
    (out / "overview.svg").mkdir(parents=True)
    assert main(["export", _result(tmp_path, "zig"), "--format", "svg", "-o", f"{out}/",
                 "--quiet"]) == 2
    assert f"{out / 'overview.svg'}: is a directory" in capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["overview.svg"]


def test_an_unwritable_directory_is_one_line_and_exit_2(tmp_path, capsys, monkeypatch):
    real_access = os.access
    monkeypatch.setattr(os, "access", lambda path, mode: False if mode == os.W_OK
                        else real_access(path, mode))  # chmod means nothing to root
    assert main(["export", _result(tmp_path, "zig"), "--format", "lra",
                 "-o", f"{tmp_path / 'ro'}/", "--quiet"]) == 2
    assert "its directory is not writable" in capsys.readouterr().err


def test_a_failure_while_writing_leaves_no_file_and_the_old_files_as_they_were(
        tmp_path, capsys, monkeypatch):
    out = tmp_path / "set"
    out.mkdir()
    (out / "a.csv").write_text("old a\n")
    real_replace = os.replace
    renamed = []

    def replace(source, target):
        if str(target).endswith("c.csv"):
            raise PermissionError(1, "Operation not permitted", str(target))
        renamed.append(target)
        real_replace(source, target)

    monkeypatch.setattr(os, "replace", replace)
    assert main(["export", _result(tmp_path, "a", "b", "c"), "--format", "lra",
                 "-o", f"{out}/", "--quiet"]) == 2
    assert [path.name for path in renamed[:2]] == ["a.csv", "b.csv"]  # in place before c failed
    assert f"{out / 'c.csv'}: cannot write it (Operation not permitted)" in \
        capsys.readouterr().err
    assert sorted(p.name for p in out.iterdir()) == ["a.csv"]  # no temporary files either
    assert (out / "a.csv").read_text() == "old a\n"


def test_a_file_that_cannot_be_created_is_named_and_nothing_is_left(tmp_path, capsys,
                                                                   monkeypatch):
    out = tmp_path / "set"
    real_open = os.open

    def failing_open(path, flags, mode=0o777):
        if "b.csv" in str(path):
            raise OSError(28, "No space left on device", str(path))
        return real_open(path, flags, mode)

    monkeypatch.setattr(os, "open", failing_open)
    assert main(["export", _result(tmp_path, "a", "b"), "--format", "lra", "-o", f"{out}/",
                 "--quiet"]) == 2
    assert f"{out / 'b.csv'}: cannot write it (No space left on device)" in \
        capsys.readouterr().err
    assert list(out.iterdir()) == []


@pytest.mark.parametrize("output, names", [
    ("out/", ["out/a.csv", "out/A_2.csv"]),
    ("out/lamp", ["out/lamp_a.csv", "out/lamp_A_2.csv"]),
    ("out/lamp-", ["out/lamp-a.csv", "out/lamp-A_2.csv"]),
])
def test_file_names_are_unique_and_the_same_every_time(output, names, tmp_path, monkeypatch):
    from bendit.fabrication import output_files

    monkeypatch.chdir(tmp_path)
    planned = output_files.plan_files(output, ["a", "A"], "csv")
    assert [str(item.path) for item in planned] == names
    assert planned == output_files.plan_files(output, ["a", "A"], "csv")


@pytest.mark.parametrize("output, names, reserved, paths", [
    # A file of the format: that file for one rod, else its stem is the prefix ("out.csv_a.csv" before).
    ("out/lamp.csv", ["a"], [], ["out/lamp.csv"]),
    ("out/lamp.CSV", ["a", "b"], [], ["out/lamp_a.csv", "out/lamp_b.csv"]),
    ("out/lamp.svg", ["a"], ["overview"], ["out/lamp_overview.svg", "out/lamp.svg"]),
    ("out/lamp.svg", ["overview"], ["overview"], ["out/lamp_overview.svg", "out/lamp.svg"]),
    ("out/.csv", ["a"], [], ["out/.csv_a.csv"]),  # no stem: a prefix as before
    ("out/lamp.txt", ["a"], [], ["out/lamp.txt_a.csv"]),
])
def test_an_output_named_as_a_file_of_the_format_is_that_file(output, names, reserved, paths, tmp_path,
                                                                monkeypatch):
    from bendit.fabrication import output_files

    monkeypatch.chdir(tmp_path)
    extension = output.rsplit(".", 1)[-1].lower() if output.endswith((".csv", ".CSV", ".svg")) else "csv"
    planned = output_files.plan_files(output, names, extension, reserved)
    assert [str(item.path) for item in planned] == paths


def test_a_file_of_the_format_is_a_prefix_for_several_rods_even_if_one_gets_a_drawing(tmp_path, monkeypatch):
    # rods a (planar) and b (spatial): -o out/lamp.svg had written lamp.svg for a, as for a one-rod result.
    from bendit.fabrication import output_files

    monkeypatch.chdir(tmp_path)
    planned = output_files.plan_files("out/lamp.svg", ["a"], "svg", ["overview"], rods=2)
    assert [str(item.path) for item in planned] == ["out/lamp_overview.svg", "out/lamp_a.svg"]
    one = output_files.plan_files("out/lamp.svg", ["a"], "svg", ["overview"], rods=1)
    assert [str(item.path) for item in one] == ["out/lamp_overview.svg", "out/lamp.svg"]


def test_export_of_one_rod_to_a_file_name_writes_that_file(tmp_path):
    out = tmp_path / "made" / "program.csv"
    assert main(["export", _result(tmp_path, "zig"), "--format", "lra", "-o", str(out), "--quiet"]) == 0
    assert sorted(p.name for p in out.parent.iterdir()) == ["program.csv"]
    assert out.read_text().startswith("length_mm,rotation_deg,angle_deg,command_deg,kind")

"""Exit status of the job commands (spec-v1): 0 on success, 1 on a failure to converge with the
result still written and marked, 2 on invalid input with nothing written."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest
from bendit.cli import main

SPEC = Path(__file__).parent / "data" / "minimal_finger.json"


def _spec_file(tmp_path: Path, **changes: object) -> Path:
    spec = json.loads(SPEC.read_text())
    spec.update(changes)
    path = tmp_path / "spec.json"
    path.write_text(json.dumps(spec))
    return path


def test_a_design_out_of_iterations_exits_1_with_its_result_written(tmp_path):
    spec = _spec_file(tmp_path, options={"stages": [], "max_iterations": 2})
    out = tmp_path / "r.json"
    assert main(["design", str(spec), "-o", str(out), "--quiet"]) == 1
    assert json.loads(out.read_text())["status"] == "max_iterations"


def test_a_converged_design_exits_0(tmp_path):
    out = tmp_path / "r.json"
    assert main(["design", str(_spec_file(tmp_path, options={"stages": []})), "-o", str(out), "--quiet"]) == 0
    assert json.loads(out.read_text())["status"] == "converged"


def test_loads_beyond_double_range_exit_1_with_the_poses_marked(tmp_path):
    out = tmp_path / "r.json"
    assert main(["simulate", str(_spec_file(tmp_path, gravity=[0, 0, -1e300])), "-o", str(out), "--quiet"]) == 1
    result = json.loads(out.read_text())
    assert result["status"] == "failed" and not any(p["converged"] for p in result["poses"])


def test_a_target_too_far_to_hold_its_error_is_invalid_input(tmp_path, capsys):
    # Its marker error overflowed to inf: the result could not be written, with a traceback.
    spec = json.loads(SPEC.read_text())
    spec["poses"][0]["targets"]["tip"] = [1e308, 1e308, 0]
    path = tmp_path / "spec.json"
    path.write_text(json.dumps(spec))
    out = tmp_path / "r.json"
    assert main(["simulate", str(path), "-o", str(out), "--quiet"]) == 2
    assert "poses[0].targets.tip[0]: must be within" in capsys.readouterr().err
    assert not out.exists()


def test_ctrl_c_during_a_design_writes_its_best_result_as_cancelled(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "r.json"
    finger = Path(__file__).parent / "data" / "finger.json"
    job = subprocess.Popen([sys.executable, "-m", "bendit", "design", str(finger), "-o", str(out)],
                           stderr=subprocess.PIPE, text=True)  # the bendit under test
    assert job.stderr is not None
    for line in job.stderr:  # progress: the material stage is running
        if line.startswith("[material]"):
            break
    time.sleep(0.3)
    job.send_signal(signal.SIGINT)
    _, err = job.communicate(timeout=60)
    assert job.returncode == 130, err
    assert "cancelling" in err
    result = json.loads(out.read_text())
    assert result["status"] == "cancelled"
    assert result["stages"][-1]["name"] == "material" and result["poses"]


def test_progress_before_the_first_evaluation_shows_no_error(tmp_path, capsys):
    out = tmp_path / "r.json"
    assert main(["simulate", str(_spec_file(tmp_path)), "-o", str(out)]) == 0
    err = capsys.readouterr().err
    assert "[simulate] started" in err and "max error 0.00 mm" not in err
    # each pose as it is solved: a large wire's take seconds each (19,808 edges: 17 s silent)
    assert err.splitlines()[1:3] == ["[simulate] 1/2 poses solved", "[simulate] 2/2 poses solved"]


def test_a_template_database_build_shows_its_progress(tmp_path, monkeypatch, capsys):
    from bendit.commands.common import progress_printer

    report = progress_printer(quiet=False)
    for done in range(0, 101):
        report({"stage": "templates", "iteration": done, "total": 100, "objective": 0.0,
                "error_max": 0.0, "stress_ratio": 0.0})
    lines = capsys.readouterr().err.splitlines()
    assert lines[-1] == "[templates] building the similarity database: 100/100 samples"
    assert 10 <= len(lines) <= 12 and not any("max error" in line for line in lines)


def test_ctrl_c_while_the_commands_import_exits_130_without_a_traceback(monkeypatch, capsys):
    import runpy
    import sys
    import types

    import pytest

    class Importing(types.ModuleType):
        def __getattr__(self, name: str) -> object:
            raise KeyboardInterrupt  # as if Ctrl-C came while bendit.cli imported its commands

    monkeypatch.setitem(sys.modules, "bendit.cli", Importing("bendit.cli"))
    with pytest.raises(SystemExit) as stop:
        runpy.run_module("bendit", run_name="__main__")
    assert stop.value.code == 130 and capsys.readouterr().err == "interrupted\n"


def test_a_design_without_an_equilibrium_at_its_start_writes_a_failed_result(tmp_path, capsys):
    # A tension guess of 1e308 (no max_tension) leaves no equilibrium for the input stage to
    # start from: design had ended in a traceback, exit 1 and no file; spec-v1 wants the result
    # written and marked.
    spec = {"bendit_spec": 1, "material": {"youngs_modulus": 2.09e11, "shear_modulus": 8e10,
                                           "yield_strength": 1.6e9, "density": 7850, "radius": 0.0005},
            "rods": [{"name": "w", "points": [[0, 0, 0], [0.1, 0, 0]]}],
            "supports": [{"rod": "w", "s": 0, "type": "clamp"}],
            "cables": [{"name": "c", "attach": {"rod": "w", "s": 1, "offset": [0, 0, -0.003]},
                        "guides": [{"rod": "w", "s": 0.5, "offset": [0, 0, -0.003]}],
                        "anchor": [-0.01, 0, -0.003]}],
            "markers": [{"name": "tip", "rod": "w", "s": 1}],
            "poses": [{"name": "p", "targets": {"tip": [0.09, 0, -0.03]}, "tensions": {"c": 1e308}}],
            "options": {"max_iterations": 5, "stages": ["material"]}}
    path = tmp_path / "spec.json"
    path.write_text(json.dumps(spec))
    out = tmp_path / "r.json"
    assert main(["design", str(path), "-o", str(out), "--quiet"]) == 1
    result = json.loads(out.read_text())
    assert result["status"] == "failed" and "no stage ran" in result["notes"][-1]
    assert "Traceback" not in capsys.readouterr().err


def test_version_names_the_package_and_the_spec_it_speaks(capsys):
    import bendit

    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out == f"bendit {bendit.__version__} (spec v1: bendit_spec and bendit_result 1)\n"


def test_quiet_and_threads_may_come_before_the_command(tmp_path, capsys):
    # spec-v1 gives every command both; before the command they had been "unrecognized arguments".
    out = tmp_path / "result.json"
    assert main(["--quiet", "--threads", "1", "simulate", str(SPEC), "-o", str(out)]) == 0
    assert capsys.readouterr().err == "" and json.loads(out.read_text())["poses"]
    assert main(["--quiet", "validate", str(SPEC)]) == 0
    assert capsys.readouterr() == ("", "")
    with pytest.raises(SystemExit) as refused:
        main(["--threads", "0", "validate", str(SPEC)])
    assert refused.value.code == 2


def test_a_reader_that_goes_away_gets_no_traceback(tmp_path):
    # `templates info | head -3` had ended in a BrokenPipeError traceback.
    import subprocess
    import sys

    job = subprocess.Popen([sys.executable, "-m", "bendit", "validate", str(SPEC)],
                           stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    assert job.stdout is not None and job.stderr is not None
    job.stdout.close()  # before the command prints its "ok"
    err = job.stderr.read()
    assert job.wait(timeout=60) == 141 and "Traceback" not in err, err


def test_a_stage_tried_again_says_so_when_it_starts(capsys):
    # Stage 3's second try had printed "[fabricable] started" a second time, its count reset.
    from bendit.commands.common import progress_printer
    from bendit.core.fabricable_tries import _again

    seen = []
    why = "with the matches that meet their junction bends first"
    wrapped = _again({"progress": seen.append, "threads": 1}, why)
    wrapped["progress"]({"stage": "fabricable", "iteration": 0, "objective": 0.0, "error_max": 0.0,
                         "stress_ratio": 0.0})
    progress_printer(quiet=False)(seen[0])
    assert capsys.readouterr().err == f"[fabricable] started again, {why}\n"
    assert _again({"progress": None}, "why") == {"progress": None}


def test_simulate_says_where_a_pose_passes_yield_and_when_nothing_has_a_target(tmp_path, capsys):
    # A 1e9 N tip load had come back "converged" with a stress 8e5 times yield and no word, and a
    # spec without targets was summed up as "max error 0.00 mm".
    poses = [{"name": "easy", "tensions": {"flexor": 1.0}},
             {"name": "crushed", "tensions": {"flexor": 0.0},
              "loads": [{"rod": "finger", "s": 1.0, "force": [0, 0, -30.0]}]}]
    out = tmp_path / "r.json"
    main(["simulate", str(_spec_file(tmp_path, poses=poses)), "-o", str(out)])
    err = capsys.readouterr().err
    result = json.loads(out.read_text())
    ratio = result["poses"][1]["max_stress_ratio"]
    assert ratio > 1 and result["poses"][0]["max_stress_ratio"] < 1
    assert (f"note: pose 'crushed': the stress reaches {ratio:.3g} times the yield strength (on rod 'finger'): "
            "the wire would bend for good there") in err
    assert "'easy'" not in err
    assert ": no targets, max stress ratio" in err


@pytest.mark.parametrize("option", ["max_iterations", "stall_evaluations", "threads"])
def test_a_count_beyond_the_native_core_is_invalid_input_naming_it(tmp_path, capsys, option):
    # 2^31 had passed validate and crashed design with a TypeError from the native options.
    path = _spec_file(tmp_path, options={option: 2**31})
    assert main(["validate", str(path)]) == 2
    assert main(["design", str(path), "-o", str(tmp_path / "r.json"), "--quiet"]) == 2
    assert f"options.{option}: must be in" in capsys.readouterr().err
    assert not (tmp_path / "r.json").exists()


@pytest.mark.parametrize("command", ["design", "servo"])
def test_threads_beyond_any_machine_are_a_usage_error(command, capsys):
    with pytest.raises(SystemExit) as exit_info:
        frames = ["--frames", "f.json"] if command == "servo" else []
        main([command, "x.json", "-o", "y.json", "--threads", str(2**31), *frames])
    assert exit_info.value.code == 2
    assert "more than 1024 threads" in capsys.readouterr().err


def test_without_pyserial_the_other_commands_run_and_the_serial_ones_say_what_they_need(
        tmp_path, monkeypatch, capsys):
    """Blender's Python may lack pyserial: main() imported every command, stream's `import
    serial` raised, and the add-on's bend-program and servo exports failed with a traceback
    (the UI audit)."""
    monkeypatch.setitem(sys.modules, "serial", None)  # `import serial` raises ModuleNotFoundError
    for name in [m for m in sys.modules if m.startswith(("bendit.commands.", "bendit.hardware"))]:
        monkeypatch.delitem(sys.modules, name)
    out = tmp_path / "r.json"
    assert main(["simulate", str(_spec_file(tmp_path)), "-o", str(out), "--quiet"]) == 0
    assert main(["export", str(out), "--format", "svg", "-o", str(tmp_path / "w.svg")]) == 0
    capsys.readouterr()
    assert main(["stream", "t.csv", "--port", "/dev/null"]) == 1
    assert capsys.readouterr().err.strip() == (
        "python -m bendit stream: needs the Python package pyserial (pip install pyserial)")
    assert main(["send-gcode", "x.gcode"]) == 1

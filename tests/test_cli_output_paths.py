"""The job commands (simulate, design) check where their result goes before the run, so a long
design is not lost at the end: a directory, or a path through a file, is refused with exit
status 2 and nothing runs; missing directories are made (as ``export`` does)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from bendit import pipeline
from bendit.cli import main

SPEC = Path(__file__).parent / "data" / "minimal_finger.json"


@pytest.fixture
def no_run(monkeypatch):
    """The jobs, replaced by one that fails the test if called."""
    def job(*_args, **_kwargs):
        raise AssertionError("the job ran although its output cannot be written")

    for name in ("simulate_spec", "design_spec"):
        monkeypatch.setattr(pipeline, name, job)


@pytest.mark.parametrize("command", ["simulate", "design"])
def test_an_output_that_is_a_directory_is_refused_before_the_run(command, tmp_path, capsys, no_run):
    assert main([command, str(SPEC), "-o", str(tmp_path), "--quiet"]) == 2
    assert "is a directory" in capsys.readouterr().err


@pytest.mark.parametrize("command", ["simulate", "design"])
def test_an_output_below_a_file_is_refused_before_the_run(command, tmp_path, capsys, no_run):
    blocker = tmp_path / "notes.txt"
    blocker.write_text("mine\n")
    assert main([command, str(SPEC), "-o", str(blocker / "out" / "r.json"), "--quiet"]) == 2
    assert f"{blocker} is a file" in capsys.readouterr().err
    assert blocker.read_text() == "mine\n"


def test_missing_directories_of_the_output_are_made(tmp_path):
    out = tmp_path / "runs" / "today" / "finger.json"
    assert main(["simulate", str(SPEC), "-o", str(out), "--quiet"]) == 0
    assert json.loads(out.read_text())["status"] == "converged"


@pytest.mark.parametrize("threads", ["0", "-5", "two"])
def test_threads_below_one_are_a_usage_error(threads, tmp_path, capsys, no_run):
    with pytest.raises(SystemExit) as exit_:
        main(["simulate", str(SPEC), "-o", str(tmp_path / "r.json"), "--threads", threads])
    assert exit_.value.code == 2
    assert "--threads" in capsys.readouterr().err


def test_without_threads_a_job_takes_the_specs_then_all_cores(monkeypatch):
    import os

    spec = json.loads(SPEC.read_text())
    monkeypatch.setattr(os, "cpu_count", lambda: 7)
    assert pipeline.job_threads(spec, None) == 7
    spec["options"] = {"threads": 3}
    assert pipeline.job_threads(spec, None) == 3
    assert pipeline.job_threads(spec, 1) == 1


def test_a_rest_shape_the_model_cannot_hold_is_one_line_not_a_traceback(tmp_path, capsys, monkeypatch):
    def job(*_args, **_kwargs):
        raise ValueError("rest shape folds back on itself")

    monkeypatch.setattr(pipeline, "simulate_spec", job)
    assert main(["simulate", str(SPEC), "-o", str(tmp_path / "r.json"), "--quiet"]) == 2
    assert capsys.readouterr().err.strip() == f"{SPEC}: rest shape folds back on itself"

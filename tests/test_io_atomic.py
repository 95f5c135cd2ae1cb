"""Atomic writes: the old file survives any failure, and no temporary file is left behind."""

from __future__ import annotations

import json
import math
import os
import re
import stat
from pathlib import Path

import bendit.io_atomic
import pytest
from bendit.io_atomic import write_bytes_atomic, write_json_atomic, write_text_atomic

OLD = '{"old": true}\n'


@pytest.fixture
def old_file(tmp_path: Path) -> Path:
    path = tmp_path / "result.json"
    path.write_text(OLD)
    return path


def test_json_is_written_and_reads_back(tmp_path: Path) -> None:
    path = tmp_path / "out.json"
    write_json_atomic(path, {"a": [1, 2.5, "x"], "b": None})
    assert json.loads(path.read_text()) == {"a": [1, 2.5, "x"], "b": None}
    assert os.listdir(tmp_path) == ["out.json"]


@pytest.mark.parametrize(("obj", "key_path"), [
    ({"poses": [{"error": {"tip": math.nan}}]}, "poses[0].error.tip"),
    ({"summary": {"error_max": math.inf}}, "summary.error_max"),
    ([1.0, (2.0, -math.inf)], "[1][1]"),
    (math.nan, "(root)"),
])
def test_nan_raises_naming_the_key_and_keeps_the_old_file(old_file: Path, obj: object,
                                                          key_path: str) -> None:
    with pytest.raises(ValueError, match=f"^{re.escape(key_path)}: "):
        write_json_atomic(old_file, obj)
    assert old_file.read_text() == OLD
    assert os.listdir(old_file.parent) == [old_file.name]


def test_unserializable_object_keeps_the_old_file(old_file: Path) -> None:
    with pytest.raises(TypeError):
        write_json_atomic(old_file, {"a": object()})
    assert old_file.read_text() == OLD
    assert os.listdir(old_file.parent) == [old_file.name]


def test_failed_rename_keeps_the_old_file_and_removes_the_temp(
        old_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(src: object, dst: object) -> None:
        raise OSError("disk on fire")

    monkeypatch.setattr(bendit.io_atomic.os, "replace", refuse)
    with pytest.raises(OSError, match="disk on fire"):
        write_text_atomic(old_file, "new")
    assert old_file.read_text() == OLD
    assert os.listdir(old_file.parent) == [old_file.name]


def test_failed_fsync_keeps_the_old_file_and_removes_the_temp(
        old_file: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def refuse(fd: int) -> None:
        raise OSError("no space left")

    monkeypatch.setattr(bendit.io_atomic.os, "fsync", refuse)
    with pytest.raises(OSError, match="no space left"):
        write_bytes_atomic(old_file, b"new")
    assert old_file.read_text() == OLD
    assert os.listdir(old_file.parent) == [old_file.name]


def test_text_is_written_verbatim(tmp_path: Path) -> None:
    path = tmp_path / "program.csv"
    write_text_atomic(path, "a,b\r\nç,1\n")
    assert path.read_bytes() == "a,b\r\nç,1\n".encode()


def test_bytes_replace_the_old_file(old_file: Path) -> None:
    write_bytes_atomic(old_file, b"\x00\x01")
    assert old_file.read_bytes() == b"\x00\x01"
    assert os.listdir(old_file.parent) == [old_file.name]


@pytest.mark.skipif(os.name != "posix", reason="POSIX permissions")
def test_existing_file_keeps_its_mode(old_file: Path) -> None:
    old_file.chmod(0o640)
    write_text_atomic(old_file, "new")
    assert stat.S_IMODE(old_file.stat().st_mode) == 0o640


@pytest.mark.skipif(os.name != "posix", reason="POSIX permissions")
def test_new_file_mode_follows_the_umask(tmp_path: Path) -> None:
    previous = os.umask(0o022)
    try:
        write_text_atomic(tmp_path / "new.txt", "x")
    finally:
        os.umask(previous)
    assert stat.S_IMODE((tmp_path / "new.txt").stat().st_mode) == 0o644


def test_a_fifo_is_written_through_not_replaced(tmp_path: Path) -> None:
    # os.replace had put a plain file in its place (as root, -o /dev/null replaced the system's).
    fifo = tmp_path / "pipe.json"
    os.mkfifo(fifo)
    reader = os.open(fifo, os.O_RDONLY | os.O_NONBLOCK)  # open first, so the writer never waits
    try:
        write_json_atomic(fifo, {"a": 1})
        assert stat.S_ISFIFO(os.stat(fifo).st_mode)
        assert json.loads(os.read(reader, 1 << 16)) == {"a": 1}
    finally:
        os.close(reader)


def test_sigterm_while_a_result_is_written_leaves_no_temporary_file(tmp_path):
    # SIGTERM had killed the process in the write: a 4 MB piece of a 40 MB result stayed beside it.
    import signal
    import subprocess
    import sys

    out = tmp_path / "result.json"
    spec = Path(__file__).parent / "data" / "minimal_finger.json"
    code = (
        "import os, runpy, signal, sys\n"
        "real = os.fsync\n"
        "def fsync_then_term(fd):\n"
        "    real(fd)\n"
        "    os.kill(os.getpid(), signal.SIGTERM)\n"
        "os.fsync = fsync_then_term\n"
        f"sys.argv = ['bendit', 'simulate', {str(spec)!r}, '-o', {str(out)!r}, '--quiet']\n"
        "runpy.run_module('bendit', run_name='__main__')\n")
    job = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert job.returncode == 128 + signal.SIGTERM, job.stderr
    assert job.stderr.strip().endswith("terminated") and "Traceback" not in job.stderr
    assert list(tmp_path.iterdir()) == []

"""GRBL send-response streaming against an emulated GRBL on a pseudo-terminal."""

from __future__ import annotations

import time

import pytest
from bendit.cli import main
from bendit.hardware.errors import HardwareError
from bendit.hardware.grbl import GrblStreamer, program_lines
from emulators.grbl import GrblEmulator

PROGRAM = """; Bend-It bend program
G21
G91
G1 X20 F1200 ; feed
G1 Z62.5 F5400 ; bend
(a parenthesised comment)

G1 Z-62.5 F5400
M2
"""


def _run(device: GrblEmulator, program: str = PROGRAM, timeout_s: float = 1.0, **kwargs):
    port = device.open_serial()
    device.start()
    streamer = GrblStreamer(port, timeout_s=timeout_s, poll_interval_s=0.05, **kwargs)
    try:
        streamer.connect()
        streamer.stream(program_lines(program))
    finally:
        port.close()
        device.stop()
    return streamer


def test_program_lines_strip_comments_and_keep_file_line_numbers():
    lines = program_lines(PROGRAM)
    assert [(line.number, line.text) for line in lines] == [
        (2, "G21"), (3, "G91"), (4, "G1 X20 F1200"), (5, "G1 Z62.5 F5400"),
        (8, "G1 Z-62.5 F5400"), (9, "M2")]
    with pytest.raises(HardwareError, match="line 1: 85 characters"):
        program_lines("G1 X" + "1" * 81)


def test_whole_program_streams_line_by_line_and_waits_for_idle():
    device = GrblEmulator()
    streamer = _run(device)
    assert device.lines == ["G21", "G91", "G1 X20 F1200", "G1 Z62.5 F5400", "G1 Z-62.5 F5400",
                            "M2"]
    assert streamer.banner.startswith("Grbl 1.1")
    assert streamer.last_status.startswith("<Idle")
    assert device.status_queries >= 3  # "Run" twice after the last move, then "Idle"


def test_error_stops_the_stream_and_names_the_failing_line():
    device = GrblEmulator(bad_line="G1 Z62.5 F5400", error_code=20)
    with pytest.raises(HardwareError, match=r"line 5 \('G1 Z62.5 F5400'\): error:20 "
                                            r"\(unsupported command\)"):
        _run(device)
    assert device.lines[-1] == "G1 Z62.5 F5400"  # nothing sent after the rejected line


def test_silent_grbl_gets_a_soft_reset_and_then_streams():
    device = GrblEmulator(banner_on_start=False)
    _run(device, banner_timeout_s=0.2)
    assert device.soft_resets == 1 and device.lines[-1] == "M2"


def test_no_banner_at_all_is_a_clear_error():
    device = GrblEmulator(silent=True)
    start = time.monotonic()
    with pytest.raises(HardwareError, match="no 'Grbl ...' banner"):
        _run(device, banner_timeout_s=0.2)
    assert time.monotonic() - start < 2.0


def test_device_vanishing_mid_stream_is_a_clear_error_without_hanging():
    device = GrblEmulator(vanish_after=3)
    start = time.monotonic()
    with pytest.raises(HardwareError, match=r"GRBL on \S+ vanished (sending|waiting for) line 4"):
        _run(device, timeout_s=5.0)
    assert time.monotonic() - start < 2.0  # the hang-up is noticed, not waited out
    assert device.lines == ["G21", "G91", "G1 X20 F1200"]


def test_device_going_silent_times_out():
    device = GrblEmulator()
    port = device.open_serial()
    device.start()
    streamer = GrblStreamer(port, timeout_s=0.3, poll_interval_s=0.05)
    try:
        streamer.connect()
        device.silent = True
        start = time.monotonic()
        with pytest.raises(HardwareError, match=r"silent for 0.3 s waiting for line 2"):
            streamer.stream(program_lines(PROGRAM))
        assert time.monotonic() - start < 1.0
    finally:
        port.close()
        device.stop()


def test_send_gcode_command_streams_a_file(tmp_path, capsys):
    program = tmp_path / "piece.gcode"
    program.write_text(PROGRAM)
    device = GrblEmulator(banner_delay_s=0.3).start()
    try:
        assert main(["send-gcode", str(program), "--port", device.path, "--quiet"]) == 0
    finally:
        device.stop()
    assert device.lines[-1] == "M2"
    bad = GrblEmulator(bad_line="G91", error_code=2, banner_delay_s=0.3).start()
    try:
        assert main(["send-gcode", str(program), "--port", bad.path, "--quiet"]) == 1
    finally:
        bad.stop()
    assert "line 3 ('G91'): error:2 (bad number format)" in capsys.readouterr().err

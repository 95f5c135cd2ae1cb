"""GRBL send-response streaming against an emulated GRBL on a pseudo-terminal."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time

import pytest
from bendit.cli import main
from bendit.hardware.errors import HardwareError
from bendit.hardware.grbl import GrblStreamer, program_lines
from emulators.grbl import BANNER, GrblEmulator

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
    """Stream ``program``; the device vanishes after 20 s, so a wait that never ends fails the test."""
    port = device.open_serial()
    device.start()
    watchdog = threading.Timer(20.0, device.vanish)
    watchdog.start()
    streamer = GrblStreamer(port, timeout_s=timeout_s, poll_interval_s=0.05, **kwargs)
    try:
        streamer.connect()
        streamer.stream(program_lines(program))
    finally:
        watchdog.cancel()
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


def test_send_gcode_reads_utf8_comments_but_refuses_non_ascii_commands(tmp_path, capsys):
    program = tmp_path / "piece.gcode"
    program.write_text("; Bend-It bend program, rod Fingér°\nG21\n", encoding="utf-8")
    device = GrblEmulator(banner_delay_s=0.3).start()
    try:
        assert main(["send-gcode", str(program), "--port", device.path, "--quiet"]) == 0
    finally:
        device.stop()
    assert device.lines == ["G21"]
    program.write_text("G21\nG1 X1 F1200 ; ok\nG1 Z5° F10\n", encoding="utf-8")
    assert main(["send-gcode", str(program), "--port", "loop://", "--quiet"]) == 2
    assert "line 3: non-ASCII character '°' in a command" in capsys.readouterr().err
    program.write_bytes(b"G21\n\xff\n")
    assert main(["send-gcode", str(program), "--port", "loop://", "--quiet"]) == 2
    assert "cannot read (not UTF-8 text: byte 0xff)" in capsys.readouterr().err


def test_a_line_break_only_python_knows_does_not_end_a_comment():
    lines = program_lines("; rod a\u2028G1 X500\nG21\x0c\n")
    assert [line.text for line in lines] == ["G21"]


class HoldingGrbl(GrblEmulator):
    """Answers feed hold ``!`` like GRBL: the status reads Hold:0 once the hold is done."""

    def __init__(self, **kwargs) -> None:
        super().__init__(**kwargs)
        self.received = b""
        self.held = False

    def on_bytes(self, data: bytes, t: float) -> None:
        self.received += data
        if self.silent:
            return
        if b"!" in data:
            self.held = True
            data = data.replace(b"!", b"")
        if self.held and b"?" in data:
            self.reply(b"<Hold:0|MPos:0.000,0.000,0.000|FS:0,0>\r\n")
            data = data.replace(b"?", b"")
        super().on_bytes(data, t)


def test_ctrl_c_sends_a_feed_hold_then_a_soft_reset_and_exits_130(tmp_path, capsys,
                                                                   monkeypatch):
    from bendit.commands import send_gcode

    def interrupt_after_two(_self, done, _total):
        if done == 2:
            raise KeyboardInterrupt

    monkeypatch.setattr(send_gcode.ProgressLine, "__call__", interrupt_after_two)
    program = tmp_path / "piece.gcode"
    program.write_text(PROGRAM)
    device = HoldingGrbl(banner_delay_s=0.3).start()
    try:
        assert main(["send-gcode", str(program), "--port", device.path]) == 130
        time.sleep(0.1)
    finally:
        device.stop()
    assert device.lines == ["G21", "G91"]
    after_line_2 = device.received.split(b"G91\n", 1)[1]
    assert after_line_2.startswith(b"!") and after_line_2.endswith(b"\x18")
    assert device.soft_resets == 1
    assert "a feed hold (!) and a soft reset (0x18); position kept" in capsys.readouterr().err


def test_halt_resets_even_when_the_hold_is_not_confirmed():
    device = HoldingGrbl()
    port = device.open_serial()
    device.start()
    try:
        streamer = GrblStreamer(port, poll_interval_s=0.05)
        streamer.connect()
        device.silent = True
        assert streamer.halt(hold_timeout_s=0.2) is False
        time.sleep(0.1)
    finally:
        port.close()
        device.stop()
    assert device.received.startswith(b"!") and device.received.endswith(b"\x18")


@pytest.mark.parametrize("option, value, message", [
    ("--baud", "0", "argument --baud: 0 is not >= 1"),
    ("--baud", "-1", "argument --baud: -1 is not >= 1"),
    ("--baud", "9600.5", "argument --baud: '9600.5' is not an integer"),
    ("--timeout", "-1", "argument --timeout: '-1': must be a finite number of seconds > 0"),
    ("--timeout", "0", "argument --timeout: '0': must be a finite number of seconds > 0"),
    ("--timeout", "nan", "argument --timeout: 'nan': must be a finite number of seconds > 0"),
    ("--timeout", "inf", "argument --timeout: 'inf': must be a finite number of seconds > 0"),
])
def test_send_gcode_refuses_a_bad_option_before_opening_the_port(tmp_path, capsys, monkeypatch,
                                                                 option, value, message):
    from bendit.commands import send_gcode

    def refuse(*_args, **_kwargs):
        raise AssertionError("the port was opened although an option is bad")

    monkeypatch.setattr(send_gcode.serial, "serial_for_url", refuse)
    program = tmp_path / "piece.gcode"
    program.write_text(PROGRAM)
    with pytest.raises(SystemExit) as caught:
        main(["send-gcode", str(program), "--port", "loop://", option, value])
    assert caught.value.code == 2
    assert message in capsys.readouterr().err


@pytest.mark.parametrize("fault, timeout_s, message, sent", [
    # It reboots and answers "?" with Idle: every reply had renewed the silence timeout.
    ({"reset_on_line": "G1 Z62.5 F5400"}, 5.0, r"was reset while waiting for line 5 .* the job lost", 4),
    ({"lose_ok_on_line": "G91"}, 0.5, r"stands idle but has not acknowledged line 3 \('G91'\) for 0.5 s", 2),
])
def test_a_grbl_that_will_never_acknowledge_is_an_error_not_an_endless_wait(fault, timeout_s, message, sent):
    device = GrblEmulator(**fault)
    start = time.monotonic()
    with pytest.raises(HardwareError, match=message):
        _run(device, timeout_s=timeout_s)
    assert time.monotonic() - start < 2.0
    assert len(device.lines) == sent  # nothing after the line left waiting


def test_a_dwell_gets_its_time_before_a_missing_ok_counts_as_lost():
    device = GrblEmulator(lose_ok_on_line="G4 P0.6")
    start = time.monotonic()
    with pytest.raises(HardwareError, match=r"not acknowledged line 1 \('G4 P0.6'\) for 0.9 s"):
        _run(device, program="G4 P0.6\nM2\n", timeout_s=0.3)
    assert time.monotonic() - start >= 0.9


@pytest.mark.parametrize("command", ["G1 X1 ! F100", "G1 X1?", "G1 ~X1", "G1 X1\x18", "G1\x07 X1"])
def test_real_time_and_control_characters_in_a_command_are_refused(command):
    with pytest.raises(HardwareError, match="line 2: character .* real-time command or a control character"):
        program_lines(f"G21\n{command}\n")
    assert [line.text for line in program_lines("G1 X1 (why? stop!)\n")] == ["G1 X1"]


def test_a_limit_alarm_asks_for_a_reset_and_homing():
    from bendit.hardware.grbl import _alarm_message

    assert "reset GRBL (Ctrl-X), then home ($H)" in _alarm_message("ALARM:1", "line 4")
    assert "send $X or $H" in _alarm_message("ALARM:9", "line 4")


def test_a_rejected_line_halts_the_moves_queued_before_it(tmp_path, capsys):
    # ok only means queued: after error:N GRBL would run the lines before it to their end.
    program = tmp_path / "piece.gcode"
    program.write_text(PROGRAM)
    device = HoldingGrbl(bad_line="G1 Z62.5 F5400", error_code=33, banner_delay_s=0.3).start()
    try:
        assert main(["send-gcode", str(program), "--port", device.path]) == 1
        time.sleep(0.1)
    finally:
        device.stop()
    after_error = device.received.split(b"G1 Z62.5 F5400\n", 1)[1]
    assert after_error.lstrip(b"?").startswith(b"!") and after_error.endswith(b"\x18")
    err = capsys.readouterr().err
    assert "line 5 ('G1 Z62.5 F5400'): error:33" in err
    assert "stopped: sent GRBL" in err and "a feed hold (!) and a soft reset (0x18)" in err
    assert "\rline 3/6\n" in err  # the progress line ends before the message


class LateBannerGrbl(GrblEmulator):
    """Boots slowly: its banner crosses the streamer's soft reset, whose banner follows."""

    def on_bytes(self, data: bytes, t: float) -> None:
        if data == b"\x18" and not self.lines:
            self.soft_resets += 1
            self.reply(BANNER)  # the boot's, then the reset's
            threading.Timer(0.1, self.reply, [BANNER]).start()
            return
        super().on_bytes(data, t)


def test_a_boot_banner_crossing_the_soft_reset_is_not_taken_for_a_reset_mid_job():
    streamer = _run(LateBannerGrbl(banner_on_start=False), banner_timeout_s=0.2)
    assert streamer.banner.startswith("Grbl 1.1")


def test_an_alarm_after_the_last_line_names_it():
    device = AlarmAtEndGrbl()
    with pytest.raises(HardwareError, match=r"GRBL raised ALARM:1 \(hard limit\) while line 9 \('M2'\) was "
                                            r"the last line sent"):
        _run(device)


class AlarmAtEndGrbl(GrblEmulator):
    def on_bytes(self, data: bytes, t: float) -> None:
        if data == b"?" and self.lines and self.lines[-1] == "M2":
            self.reply(b"ALARM:1\r\n")
            return
        super().on_bytes(data, t)


PAUSED = """G91
G1 X20 F1200
M0 ; turn the wire +90.00 deg by hand, then resume
G1 X5 F1200
M2
"""


def test_a_program_pause_tells_the_operator_and_resumes_when_asked():
    # An M0 had held GRBL for good: nothing said what to do, and nothing could send the cycle start.
    device = GrblEmulator()
    told: list[tuple[int, str]] = []
    asked = []

    def resume() -> bool:
        asked.append(device.held)
        return len(asked) >= 3  # the operator takes a moment

    streamer = _run(device, PAUSED, on_pause=lambda line: told.append((line.number, line.note)), resume=resume)
    assert told == [(3, "turn the wire +90.00 deg by hand, then resume")]
    assert device.cycle_starts == 1 and not device.held and all(asked)
    assert device.lines == ["G91", "G1 X20 F1200", "M0", "G1 X5 F1200", "M2"]
    assert streamer.last_status.startswith("<Idle")


def test_the_machines_own_cycle_start_resumes_a_pause_too():
    device = GrblEmulator()
    told = []

    def press(line) -> None:
        told.append(line.number)
        threading.Timer(0.2, device.press_cycle_start).start()

    _run(device, PAUSED, on_pause=press, resume=lambda: False)
    assert told == [3] and device.cycle_starts == 0 and device.lines[-1] == "M2"


def _send_paused(tmp_path, monkeypatch, typed_ahead: bytes, after_prompt: bytes, device: GrblEmulator) -> int:
    """send-gcode of PAUSED with stdin a pipe: ``typed_ahead`` written before the run,
    ``after_prompt`` once the pause is announced."""
    from bendit.commands import send_gcode

    program = tmp_path / "piece.gcode"
    program.write_text(PAUSED)
    read, write = os.pipe()
    os.write(write, typed_ahead)
    monkeypatch.setattr("sys.stdin", os.fdopen(read))
    announce = send_gcode._Operator.announce

    def announce_then_answer(self, line) -> None:
        announce(self, line)
        os.write(write, after_prompt)

    monkeypatch.setattr(send_gcode._Operator, "announce", announce_then_answer)
    device.start()
    try:
        return main(["send-gcode", str(program), "--port", device.path, "--quiet"])
    finally:
        device.stop()
        os.close(write)


def test_send_gcode_prints_the_pause_and_takes_enter_on_stdin(tmp_path, capfd, monkeypatch):
    device = GrblEmulator(banner_delay_s=0.3)
    assert _send_paused(tmp_path, monkeypatch, b"", b"\n", device) == 0
    assert device.cycle_starts == 1 and device.lines[-1] == "M2"
    err = capfd.readouterr().err
    assert ("line 3: paused (M0): turn the wire +90.00 deg by hand, then resume; press Enter here or "
            "the machine's cycle start to go on") in err


def test_an_enter_typed_before_the_pause_does_not_resume_it(tmp_path, monkeypatch):
    # It had: the machine moved the moment the pause was announced, the operator's hands on the wire.
    device = GrblEmulator(banner_delay_s=0.3)
    threading.Timer(1.5, device.press_cycle_start).start()  # the machine's own button, later
    start = time.monotonic()
    assert _send_paused(tmp_path, monkeypatch, b"\n\n", b"", device) == 0
    assert device.cycle_starts == 0 and time.monotonic() - start > 1.4 and device.lines[-1] == "M2"


def test_a_pause_written_without_spaces_is_one():
    assert [line.pauses for line in program_lines("G1X5M0\nM00\nM01\nM30\nG1 X1 (M0 in a comment)")] == [
        True, True, False, False, False]


def _locked_at(tmp_path, capsys, line: str) -> tuple[GrblEmulator, str]:
    """send-gcode of PROGRAM to a GRBL answering error:9 to ``line``; the device and stderr."""
    program = tmp_path / "piece.gcode"
    program.write_text(PROGRAM)
    device = GrblEmulator(bad_line=line, error_code=9, banner_delay_s=0.3).start()
    try:
        assert main(["send-gcode", str(program), "--port", device.path, "--quiet"]) == 1
    finally:
        device.stop()
    return device, capsys.readouterr().err


def test_a_grbl_locked_in_alarm_is_told_to_home_not_that_its_position_was_kept(tmp_path, capsys):
    # After error:9 at an alarm boot it had been sent a hold and a reset, "position kept": a
    # machine never homed has no position to keep.
    device, err = _locked_at(tmp_path, capsys, "G21")
    assert err.splitlines()[-1] == (f"nothing was run: GRBL on {device.path} is locked in alarm; home it ($H) "
                                    "or unlock it ($X), then send the program again")
    assert device.soft_resets == 0 and device.lines == ["G21"]


def test_a_lock_after_lines_ran_halts_them_as_any_rejected_line(tmp_path, capsys):
    _, err = _locked_at(tmp_path, capsys, "G1 X20 F1200")
    assert "nothing was run" not in err and "a feed hold (!) and a soft reset (0x18)" in err


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_and_sighup_halt_grbl_like_ctrl_c(tmp_path, signum):
    # SIGTERM had ended send-gcode at once (exit 143) with GRBL running on through its queue.
    program = tmp_path / "piece.gcode"
    program.write_text(PROGRAM)
    device = HoldingGrbl(lose_ok_on_line="G1 Z62.5 F5400", banner_delay_s=0.3).start()
    job = subprocess.Popen([sys.executable, "-m", "bendit", "send-gcode", str(program), "--port", device.path,
                            "--timeout", "30"], stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 10.0
        while "G1 Z62.5 F5400" not in device.lines and time.monotonic() < deadline:
            time.sleep(0.02)
        job.send_signal(signum)
        _, err = job.communicate(timeout=10.0)
        time.sleep(0.1)
    finally:
        job.kill()
        device.stop()
    assert job.returncode == 128 + signum, err
    after_line = device.received.split(b"G1 Z62.5 F5400\n", 1)[1]
    assert after_line.lstrip(b"?").startswith(b"!") and after_line.endswith(b"\x18")
    assert "terminated: sent GRBL" in err and "position kept" in err


@pytest.mark.parametrize("program, state", [("$C\nG21\nG91\nG1 X5 F600\nM2\n", "<Check"),
                                            ("G21\nG1 X5 F600\n$SLP\n", "<Sleep")])
def test_check_mode_and_sleep_end_the_job_as_idle_does(program, state):
    # With $C the status never reads Idle: send-gcode had polled '?' for ever.
    start = time.monotonic()
    streamer = _run(GrblEmulator(), program, timeout_s=5.0)
    assert streamer.last_status.startswith(state) and time.monotonic() - start < 2.0


def test_a_lost_ok_in_check_mode_is_an_error_not_an_endless_wait():
    with pytest.raises(HardwareError, match=r"stands idle but has not acknowledged line 3 \('G1 X5 F600'\)"):
        _run(GrblEmulator(lose_ok_on_line="G1 X5 F600"), "$C\nG21\nG1 X5 F600\nM2\n", timeout_s=0.3)


class StuckGrbl(GrblEmulator):
    """After the last line its status stays in a state that neither moves nor ends the job."""

    def _line(self, line: str) -> None:
        super()._line(line)
        if line == "M2":
            self.state = "Jog"


def test_the_wait_for_the_jobs_end_is_bounded_when_nothing_moves():
    start = time.monotonic()
    with pytest.raises(HardwareError, match=r"has read 'Jog' for 0.5 s after line 9 \('M2'\) was acknowledged, "
                                            r"neither moving nor ending the job"):
        _run(StuckGrbl(), timeout_s=0.5)
    assert time.monotonic() - start < 2.0


def test_a_long_move_and_a_hold_at_the_end_are_waited_for():
    device = GrblEmulator(busy_polls=30)  # 1.5 s of Run, the position changing, with a 0.5 s bound
    threading.Timer(0.3, setattr, [device, "held", True]).start()  # the machine's feed hold button
    threading.Timer(1.5, device.press_cycle_start).start()
    start = time.monotonic()
    streamer = _run(device, "G1 X100 F600\n", timeout_s=0.5)
    assert streamer.last_status.startswith("<Idle") and time.monotonic() - start > 1.5


def test_homing_gets_its_own_timeout_while_grbl_answers_nothing():
    # GRBL serves no '?' while homing: a $H line had timed out as "silent" after --timeout.
    device = GrblEmulator(homing_s=1.0)
    streamer = _run(device, "$H\nG21\nG1 X5 F600\nM2\n", timeout_s=0.3, homing_timeout_s=3.0)
    assert device.lines == ["$H", "G21", "G1 X5 F600", "M2"] and streamer.last_status.startswith("<Idle")
    start = time.monotonic()
    with pytest.raises(HardwareError, match=r"silent for 0.5 s waiting for line 1 while homing; a longer "
                                            r"homing cycle needs a longer --homing-timeout"):
        _run(GrblEmulator(homing_s=3.0), "$h\nM2\n", timeout_s=0.2, homing_timeout_s=0.5)
    assert time.monotonic() - start < 2.0


def test_send_gcode_takes_a_homing_timeout(tmp_path):
    program = tmp_path / "piece.gcode"
    program.write_text("$H\nG21\nM2\n")
    device = GrblEmulator(homing_s=1.0, banner_delay_s=0.3).start()
    try:
        assert main(["send-gcode", str(program), "--port", device.path, "--quiet", "--timeout", "0.3",
                     "--homing-timeout", "5"]) == 0
    finally:
        device.stop()
    assert device.lines == ["$H", "G21", "M2"]


def test_send_gcode_reads_a_file_with_a_byte_order_mark(tmp_path):
    # It had been refused: the mark stayed on 'G21' as a non-ASCII character in a command.
    program = tmp_path / "piece.gcode"
    program.write_bytes(b"\xef\xbb\xbfG21\nG91\nG1 X5 F600\nM2\n")
    device = GrblEmulator(banner_delay_s=0.3).start()
    try:
        assert main(["send-gcode", str(program), "--port", device.path, "--quiet"]) == 0
    finally:
        device.stop()
    assert device.lines == ["G21", "G91", "G1 X5 F600", "M2"]

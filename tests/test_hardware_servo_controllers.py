"""Maestro and SSC-32: exact bytes, and real-time playback decoded by emulators on a pty."""

from __future__ import annotations

import time

import pytest
from bendit.hardware.errors import HardwareError
from bendit.hardware.maestro import (
    MaestroLink,
    set_acceleration,
    set_multiple_targets,
    set_speed,
    set_target,
)
from bendit.hardware.ssc32 import Ssc32Link, group_move
from bendit.hardware.trajectory_player import play, player_frames
from bendit.servo.mapping import ServoSample
from emulators.servo_controllers import MaestroEmulator, Ssc32Emulator

FPS = 24


def _assert_frame_timing(arrivals: list[float]) -> None:
    """Arrivals on the 24 fps grid within 15 ms. The host's scheduler alone (a plain
    ``time.sleep`` on this shared machine) now and then overshoots by 30-130 ms, so up to a
    quarter of the frames may be late here; that lateness must not accumulate (checked
    exactly with a fake clock below)."""
    errors = sorted(abs(t - arrivals[0] - k / FPS) for k, t in enumerate(arrivals))
    assert errors[int(0.75 * len(errors))] < 0.015, errors


def test_maestro_bytes_match_the_pololu_examples():
    assert set_target(2, 1500) == bytes([0x84, 0x02, 0x70, 0x2E])
    assert set_multiple_targets(3, [0, 1500]) == bytes([0x9F, 0x02, 0x03, 0x00, 0x00, 0x70, 0x2E])
    assert set_speed(1, 3500) == bytes([0x87, 0x01, 0x0C, 0x01])  # 140 units = 3.5 µs/ms
    assert set_acceleration(0, 255) == bytes([0x89, 0x00, 0x7F, 0x01])
    assert set_target(0, 1234.75) == bytes([0x84, 0x00, 4939 & 0x7F, 4939 >> 7])
    with pytest.raises(ValueError):
        set_target(24, 1500)


def test_ssc32_group_move_text():
    assert group_move({1: 1600.4, 0: 1500}, 42) == b"#0P1500#1P1600T42\r"
    with pytest.raises(ValueError, match="not in 500..2500"):
        group_move({0: 2600})


def _samples(frames: int, pulses_us, low=1000.0, high=2000.0) -> list[ServoSample]:
    samples = []
    for k in range(frames):
        for channel, pulse in enumerate(pulses_us(k)):
            samples.append(ServoSample(k + 1, k / FPS, f"c{channel}", 1.0, 0.1, pulse,
                                       channel, low, high))
    return samples


def _pulses(k):
    return [1000.0 + 40.0 * k, 2100.0 if k == 3 else 1500.0]  # frame 3 beyond max_us


@pytest.mark.parametrize("multi_target", [False, True])
def test_maestro_playback_exact_targets_timing_and_clamping(multi_target):
    device = MaestroEmulator()
    port = device.open_serial()
    device.start()
    try:
        link = MaestroLink(port, multi_target=multi_target)
        link.set_limits([0, 1], 1000.0, 20)
        frames = player_frames(_samples(24, _pulses))
        play(frames, link)
        time.sleep(0.1)
    finally:
        port.close()
        device.stop()
    assert device.speeds == {0: 40, 1: 40} and device.accelerations == {0: 20, 1: 20}
    by_channel = {ch: [r for r in device.targets if r.channel == ch] for ch in (0, 1)}
    assert [r.pulse_us for r in by_channel[0]] == [1000.0 + 40.0 * k for k in range(24)]
    assert by_channel[1][3].pulse_us == 2000.0  # clamped to max_us
    _assert_frame_timing([r.t for r in by_channel[0]])


def test_ssc32_playback_group_moves_last_one_frame():
    device = Ssc32Emulator()
    port = device.open_serial()
    device.start()
    try:
        play(player_frames(_samples(16, lambda k: [1200.0 + 10 * k, 900.0], low=1000)),
             Ssc32Link(port))
        time.sleep(0.1)
    finally:
        port.close()
        device.stop()
    channel0 = [r for r in device.targets if r.channel == 0]
    assert [r.pulse_us for r in channel0] == [1200.0 + 10 * k for k in range(16)]
    assert {r.pulse_us for r in device.targets if r.channel == 1} == {1000.0}  # min_us clamp
    assert {r.time_ms for r in device.targets} == {42}  # 1/24 s
    _assert_frame_timing([r.t for r in channel0])


def test_rows_without_channel_limits_cannot_be_played():
    with pytest.raises(HardwareError, match="no channel/min_us/max_us"):
        player_frames([ServoSample(1, 0.0, "c", 1.0, 0.1, 1500.0)])


class _FakeClock:
    def __init__(self) -> None:
        self.now = 100.0
        self.late_once = 0.03  # the third wait overshoots by 30 ms
        self.sent: list[tuple[float, dict[int, float], float]] = []

    def clock(self) -> float:
        return self.now

    def sleep(self, seconds: float) -> None:
        self.now += seconds
        if len(self.sent) == 2:
            self.now += self.late_once


def test_player_times_frames_from_the_first_so_lateness_does_not_accumulate():
    clock = _FakeClock()

    class Recorder:
        def send_frame(self, targets, duration_s):
            clock.sent.append((clock.now, dict(targets), duration_s))

    play(player_frames(_samples(5, lambda k: [1500.0])), Recorder(), clock=clock.clock,
         sleep=clock.sleep)
    times = [t - 100.0 for t, _, _ in clock.sent]
    assert times == pytest.approx([0, 1 / FPS, 2 / FPS + 0.03, 3 / FPS, 4 / FPS])
    assert all(d == pytest.approx(1 / FPS) for _, _, d in clock.sent)


def test_a_host_stall_skips_the_frames_it_made_stale_and_sends_the_one_due():
    # After a stall every overdue frame had gone out back to back: 50 stale SSC-32 moves within
    # a millisecond, a second of wire time at 9600 baud behind the frame that mattered.
    clock = _FakeClock()
    clock.late_once = 3.5 / FPS  # the third wait overshoots into the sixth frame's time

    class Recorder:
        def send_frame(self, targets, duration_s):
            clock.sent.append((clock.now, dict(targets), duration_s))

    skipped = play(player_frames(_samples(8, lambda k: [1000.0 + 10 * k])), Recorder(), clock=clock.clock,
                   sleep=clock.sleep)
    assert skipped == 3
    assert [targets[0] for _, targets, _ in clock.sent] == [1000.0, 1010.0, 1050.0, 1060.0, 1070.0]


def test_a_check_between_frames_stops_the_stream_when_it_raises():
    clock = _FakeClock()
    clock.late_once = 0.0
    checks = []

    class Recorder:
        def send_frame(self, targets, duration_s):
            clock.sent.append((clock.now, dict(targets), duration_s))

    def check() -> None:
        checks.append(clock.now)
        if len(checks) == 2:
            raise HardwareError("servo error")

    with pytest.raises(HardwareError, match="servo error"):
        play(player_frames(_samples(48, lambda k: [1500.0])), Recorder(), clock=clock.clock,
             sleep=clock.sleep, check=check)
    assert 0.5 <= checks[1] - checks[0] < 0.5 + 2 / FPS  # about every half second
    assert len(clock.sent) < 48 // 2 + 2  # stopped after about a second of 2


def test_at_sixty_frames_a_second_the_check_still_runs():
    # No frame's wait leaves 30 ms at 40 fps or more: the errors had been read only at the end.
    clock = _FakeClock()
    clock.late_once = 0.0
    checks = []

    class Recorder:
        def send_frame(self, targets, duration_s):
            clock.now += 1e-3  # a write takes a millisecond

    samples = [ServoSample(k, k / 60, "c", 1.0, 0.1, 1500.0, 0, 1000.0, 2000.0) for k in range(600)]
    play(player_frames(samples), Recorder(), clock=clock.clock, sleep=clock.sleep,
         check=lambda: checks.append(clock.now))
    assert 5 <= len(checks) <= 8  # 10 s at one every 1.5 s


def test_two_frames_at_one_time_are_refused():
    times = ((1, 0.0), (2, 0.5), (3, 0.5))
    samples = [ServoSample(k, t, "c", 1.0, 0.1, 1500.0, 0, 1000.0, 2000.0) for k, t in times]
    with pytest.raises(HardwareError, match="frames 2 and 3 are both at 0.5 s"):
        player_frames(samples)


@pytest.mark.parametrize("silent", [False, True])
def test_stream_command_plays_a_trajectory_file(tmp_path, capsys, silent):
    # A board that was not there, or at another baud rate, had been streamed to without a word.
    from bendit.cli import main
    from bendit.servo.trajectory_csv import trajectory_csv_text

    path = tmp_path / "traj.csv"
    path.write_text(trajectory_csv_text(_samples(6, lambda k: [1500.0 + 5 * k])))
    device = Ssc32Emulator(silent=silent).start()
    try:
        assert main(["stream", str(path), "--port", device.path, "--protocol", "ssc32",
                     "--quiet"]) == 0
        time.sleep(0.1)
    finally:
        device.stop()
    assert [r.pulse_us for r in device.targets] == [1500.0 + 5 * k for k in range(6)]
    assert device.queries == 1
    note = f"note: the SSC-32 on {device.path} did not answer Q"
    assert (note in capsys.readouterr().err) == silent


def test_a_device_gone_mid_stream_is_reported_on_its_own_line(tmp_path, capsys, monkeypatch):
    import re

    from bendit.cli import main
    from bendit.commands import stream
    from bendit.servo.trajectory_csv import trajectory_csv_text

    path = tmp_path / "traj.csv"
    path.write_text(trajectory_csv_text(_samples(120, lambda k: [1500.0 + k])))
    device = Ssc32Emulator().start()
    shown = stream.ProgressLine.__call__

    def unplug_after_three(self, done, total):
        shown(self, done, total)
        if done == 3:
            device.stop()

    monkeypatch.setattr(stream.ProgressLine, "__call__", unplug_after_three)
    assert main(["stream", str(path), "--port", device.path, "--protocol", "ssc32"]) == 1
    lines = capsys.readouterr().err.split("\n")
    progress = [line for line in lines if "frame " in line]
    assert progress and all(re.fullmatch(r"(\rframe \d+/120)+", line) for line in progress), lines
    assert any(line.startswith(f"SSC-32 on {device.path}: write failed") for line in lines), lines


def test_ctrl_c_mid_stream_says_interrupted_on_its_own_line(tmp_path, capsys, monkeypatch):
    from bendit.cli import main
    from bendit.commands import stream
    from bendit.servo.trajectory_csv import trajectory_csv_text

    shown = stream.ProgressLine.__call__

    def interrupt_after_three(self, done, total):
        shown(self, done, total)
        if done == 3:
            raise KeyboardInterrupt

    monkeypatch.setattr(stream.ProgressLine, "__call__", interrupt_after_three)
    path = tmp_path / "traj.csv"
    path.write_text(trajectory_csv_text(_samples(24, lambda k: [1500.0 + k])))
    device = Ssc32Emulator().start()
    try:
        assert main(["stream", str(path), "--port", device.path, "--protocol", "ssc32"]) == 130
    finally:
        device.stop()
    assert capsys.readouterr().err.endswith("frame 3/24\ninterrupted\n")


def _stream_maestro(tmp_path, device, *extra, frames: int = 12):
    from bendit.cli import main
    from bendit.servo.trajectory_csv import trajectory_csv_text

    path = tmp_path / "traj.csv"
    path.write_text(trajectory_csv_text(_samples(frames, lambda k: [1500.0 + k])))
    device.start()
    try:
        return main(["stream", str(path), "--port", device.path, "--protocol", "maestro", "--quiet", *extra])
    finally:
        time.sleep(0.05)
        device.stop()


def test_an_error_the_maestro_reports_during_the_stream_exits_1_naming_it(tmp_path, capsys):
    # Every Maestro error sends its servos home: the motion was not the one streamed.
    device = MaestroEmulator(error_after=(5, 1 << 4))
    assert _stream_maestro(tmp_path, device) == 1
    assert device.error_queries == 2  # before (clearing) and after
    assert capsys.readouterr().err.splitlines()[-1] == (
        f"Maestro on {device.path}: serial protocol error during the stream; on each error the "
        "Maestro sent its servos to their home positions")


def test_an_error_during_a_long_stream_stops_it_within_a_second(tmp_path, capsys):
    # It had been found only after the whole trajectory played, servos home since frame 5.
    device = MaestroEmulator(error_after=(5, 1 << 4))
    start = time.monotonic()
    assert _stream_maestro(tmp_path, device, frames=240) == 1  # 10 s at 24 fps
    assert time.monotonic() - start < 2.0 and len(device.targets) < 30
    assert "serial protocol error during the stream" in capsys.readouterr().err


def test_errors_from_before_the_stream_are_said_and_cleared(tmp_path, capsys):
    device = MaestroEmulator(errors=1)
    assert _stream_maestro(tmp_path, device) == 0
    assert capsys.readouterr().err == (
        f"note: the Maestro on {device.path} had serial signal error (a baud rate other than the "
        "Maestro's) from before this stream (now cleared)\n")
    assert len(device.targets) == 12


def test_with_detect_baud_the_baud_indications_own_reply_says_the_errors_from_before(tmp_path, capsys):
    # Its reply had been dropped and a second Get Errors read the cleared register: 14 of 15
    # runs lost the stale error.
    device = MaestroEmulator(errors=1 << 4)
    assert _stream_maestro(tmp_path, device, "--detect-baud") == 0
    assert "had serial protocol error from before this stream (now cleared)" in capsys.readouterr().err
    assert device.error_queries == 2  # the baud indication's, and the one after the stream


def test_a_maestro_that_does_not_answer_is_streamed_to_with_a_note(tmp_path, capsys):
    device = MaestroEmulator(silent=True, error_after=(5, 1 << 4))
    assert _stream_maestro(tmp_path, device) == 0
    assert "did not answer Get Errors" in capsys.readouterr().err
    assert device.error_queries == 1 and len(device.targets) == 12


def test_sigterm_mid_stream_ends_the_progress_line_and_closes_the_port(tmp_path):
    import re
    import signal
    import subprocess
    import sys

    from bendit.servo.trajectory_csv import trajectory_csv_text

    path = tmp_path / "traj.csv"
    path.write_text(trajectory_csv_text(_samples(240, lambda k: [1500.0 + k])))
    device = Ssc32Emulator().start()
    job = subprocess.Popen([sys.executable, "-m", "bendit", "stream", str(path), "--port", device.path,
                            "--protocol", "ssc32"], stderr=subprocess.PIPE)  # bytes: text mode turns \r into \n
    try:
        deadline = time.monotonic() + 10.0
        while len(device.targets) < 3 and time.monotonic() < deadline:
            time.sleep(0.01)
        job.send_signal(signal.SIGTERM)
        err = job.communicate(timeout=10.0)[1].decode()
    finally:
        job.kill()
        device.stop()
    assert job.returncode == 128 + signal.SIGTERM, err
    assert re.search(r"\rframe \d+/240\nterminated\n$", err), err  # not glued onto the progress line

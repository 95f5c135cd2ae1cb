"""``stream`` checks the whole trajectory, its options and the link before it opens the port:
bad input is one line on stderr and exit 2, and not a byte reaches the controller."""

from __future__ import annotations

import time

import pytest
from bendit.cli import main
from bendit.commands import stream
from bendit.hardware import maestro
from bendit.hardware.trajectory_player import player_frames
from bendit.servo.mapping import ServoSample
from bendit.servo.trajectory_csv import trajectory_csv_text
from emulators.pty_device import PtyDevice
from emulators.servo_controllers import MaestroEmulator

FPS = 24


class RawDevice(PtyDevice):
    """Keeps every byte it receives."""

    def __init__(self) -> None:
        super().__init__()
        self.received = b""

    def on_bytes(self, data: bytes, t: float) -> None:
        self.received += data


def _samples(pulses: list[list[float]], low=1000.0, high=2000.0, fps=FPS, channels=None):
    """Rows for frames of pulses, one column per cable (channels 0, 1, ... unless given)."""
    samples = []
    for k, frame in enumerate(pulses):
        for index, pulse in enumerate(frame):
            channel = channels[index] if channels else index
            samples.append(ServoSample(k + 1, k / fps, f"c{index}", 1.0, 0.1, pulse, channel,
                                       low, high))
    return samples


def _file(tmp_path, samples) -> str:
    path = tmp_path / "traj.csv"
    path.write_text(trajectory_csv_text(samples))
    return str(path)


@pytest.fixture
def no_port(monkeypatch):
    """Opening a port fails the test: the checks must come first."""
    def refuse(*_args, **_kwargs):
        raise AssertionError("the port was opened although the input is bad")

    monkeypatch.setattr(stream.serial, "serial_for_url", refuse)


@pytest.mark.parametrize("protocol, samples, message", [
    ("ssc32", _samples([[1500.0], [4500.0]], high=5000.0),
     "frame 2, cable c0: pulse 4500 us is outside the SSC-32's 500..2500 us (the row's "
     "min_us..max_us is 1000..5000)"),
    ("ssc32", _samples([[450.0]], low=400.0),
     "frame 1, cable c0: pulse 450 us is outside the SSC-32's 500..2500 us"),
    ("maestro", _samples([[1500.0], [4500.0]], high=5000.0),
     "frame 2, cable c0: pulse 4500 us is outside the Maestro's 0..4095.75 us"),
    ("maestro", _samples([[1500.0]], channels=[30]),
     "frame 1, cable c0: channel 30 is outside the Maestro's 0..23"),
    ("ssc32", _samples([[1500.0]], channels=[32]),
     "frame 1, cable c0: channel 32 is outside the SSC-32's 0..31"),
    ("ssc32", _samples([[1500.0], [1600.0]], fps=1 / 70),
     "frame 1: its move lasts 70 s (until the next frame), longer than the SSC-32's longest "
     "move time of 65535 ms (and 1 more problem)"),
])
def test_a_trajectory_outside_the_controllers_range_is_refused_before_opening_the_port(
        tmp_path, capsys, no_port, protocol, samples, message):
    path = _file(tmp_path, samples)
    assert main(["stream", path, "--port", "loop://", "--protocol", protocol, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"{path}: {message}") and err.count("\n") == 1


def test_the_maestro_plays_a_long_gap_that_the_ssc32_cannot_time():
    from bendit.hardware.trajectory_player import playback_problem

    samples = _samples([[1500.0], [1600.0]], fps=1 / 70)
    assert playback_problem(samples, player_frames(samples), maestro.LIMITS) is None


def test_pulses_are_checked_after_the_rows_clamp():
    from bendit.hardware.trajectory_player import playback_problem

    samples = _samples([[9000.0]], high=2000.0)  # sent as 2000: fine
    assert playback_problem(samples, player_frames(samples), stream.LIMITS["ssc32"]) is None


@pytest.mark.parametrize("content, message", [
    (b"frame,time_s,cable,tension_n,length_m,pulse_us,channel,min_us,max_us,flags\n"
     b"1,0,a,1,0.1,nan,0,1000,2000,\n", "line 2: pulse_us: 'nan' is not a finite number"),
    (b"\x7fELF\x02\x01\x01\x03\x00\xfa\x00", "not UTF-8 text (byte 0xfa)"),
])
def test_an_unreadable_trajectory_file_is_one_line_and_exit_2(tmp_path, capsys, no_port,
                                                               content, message):
    path = tmp_path / "traj.csv"
    path.write_bytes(content)
    assert main(["stream", str(path), "--port", "loop://", "--protocol", "ssc32"]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1


@pytest.mark.parametrize("protocol", ["ssc32", "maestro"])
def test_a_trajectory_of_a_header_alone_is_refused(tmp_path, capsys, no_port, protocol):
    # It had opened the port, streamed nothing and exited 0 without a word.
    path = _file(tmp_path, [])
    assert main(["stream", path, "--port", "loop://", "--protocol", protocol]) == 2
    assert capsys.readouterr().err == f"{path}: no frames to play (the file has no rows after its header)\n"


@pytest.mark.parametrize("option, value, message", [
    ("--accel", "300", "argument --accel: '300': must be a whole number 0..255 (0: unlimited)"),
    ("--accel", "-1", "argument --accel"),
    ("--speed-us-s", "1e7", "argument --speed-us-s: '1e7': must be 0 (unlimited) to 409575 us/s"),
    ("--speed-us-s", "-5", "argument --speed-us-s"),
    ("--speed-us-s", "nan", "argument --speed-us-s"),
    ("--baud", "0", "argument --baud: 0 is not >= 1"),
])
def test_an_option_out_of_range_is_an_argparse_error(tmp_path, capsys, no_port, option, value,
                                                     message):
    path = _file(tmp_path, _samples([[1500.0]]))
    with pytest.raises(SystemExit) as caught:
        main(["stream", path, "--port", "loop://", "--protocol", "maestro", option, value])
    assert caught.value.code == 2
    assert message in capsys.readouterr().err


def test_a_small_speed_limit_is_one_unit_not_unlimited():
    assert maestro.speed_units(12.0) == 1  # round(0.48) would be 0: unlimited
    assert maestro.speed_units(0.0) == 0
    assert maestro.speed_units(1000.0) == 40
    assert maestro.set_speed(2, 12.0) == bytes([0x87, 0x02, 0x01, 0x00])
    with pytest.raises(ValueError, match="not in 0..409575"):
        maestro.set_speed(2, -5.0)


def test_stream_sends_the_rounded_up_speed_limit(tmp_path, capsys):
    path = _file(tmp_path, _samples([[1500.0], [1510.0]]))
    device = MaestroEmulator().start()
    try:
        assert main(["stream", path, "--port", device.path, "--protocol", "maestro",
                     "--speed-us-s", "12"]) == 0
        time.sleep(0.1)
    finally:
        device.stop()
    assert device.speeds == {0: 1}
    assert "--speed-us-s 12 is sent as 1 Maestro speed unit (25 us/s)" in capsys.readouterr().err


def test_an_ssc32_link_too_slow_for_the_frame_rate_is_refused_with_a_hint(tmp_path, capsys,
                                                                        no_port):
    path = _file(tmp_path, _samples([[1500.0] * 6] * 3))  # 46 bytes a frame, 24 fps
    assert main(["stream", path, "--port", "loop://", "--protocol", "ssc32"]) == 2
    err = capsys.readouterr().err
    assert "frame 1 is 46 bytes, 47.9 ms at 9600 baud, but the next frame is due 41.7 ms" in err
    assert "raise --baud" in err and err.count("\n") == 1


def test_link_rate_counts_ten_bits_a_byte_and_leaves_slack():
    from bendit.hardware.trajectory_player import link_problem

    frames = player_frames(_samples([[1500.0] * 6] * 2))

    def encode(frame, duration):
        return stream.ssc32.frame_command(frame.targets, duration)

    assert link_problem(frames, encode, 38400) is None  # 12 ms of 41.7
    frames = player_frames(_samples([[1500.0] * 4] * 2))  # 32 bytes: 33.3 ms, 80 % of 41.7
    assert link_problem(frames, encode, 9600) is None
    frames = player_frames(_samples([[1500.0] * 5] * 2))  # 39 bytes: 40.6 ms, 97 % of 41.7
    assert link_problem(frames, encode, 9600) is not None


def test_a_slow_maestro_link_is_only_a_warning(tmp_path, capsys):
    path = _file(tmp_path, _samples([[1500.0] * 12] * 2))  # 48 bytes a frame
    device = MaestroEmulator().start()
    try:
        assert main(["stream", path, "--port", device.path, "--protocol", "maestro"]) == 0
        time.sleep(0.1)
    finally:
        device.stop()
    assert "warning: frame 1 is 48 bytes" in capsys.readouterr().err
    assert len(device.targets) == 24


def test_detect_baud_sends_a_whole_pololu_get_errors_first(tmp_path):
    path = _file(tmp_path, _samples([[1500.0]]))
    device = RawDevice().start()
    try:
        assert main(["stream", path, "--port", device.path, "--protocol", "maestro",
                     "--detect-baud", "--quiet"]) == 0
        time.sleep(0.1)
    finally:
        device.stop()
    # the baud indication (itself a Get Errors: the errors from before), then the limits
    assert device.received.startswith(bytes([0xAA, 0x0C, 0x21, 0x87, 0x00]))


def test_a_cable_without_a_servo_is_refused_by_name_before_opening_the_port(tmp_path, capsys,
                                                                         no_port):
    samples = _samples([[1500.0, 1500.0]])
    samples[1] = ServoSample(1, 0.0, "thumb", 1.0, 0.1, None)  # as `servo` writes it: no servo
    path = _file(tmp_path, samples)
    assert main(["stream", path, "--port", "loop://", "--protocol", "maestro"]) == 2
    assert capsys.readouterr().err == (
        f"{path}: line 3: cable 'thumb' has no pulse_us: the spec gives it no servo (add "
        "servos.thumb and run servo again)\n")


def test_two_cables_on_one_channel_are_refused_not_merged(tmp_path, capsys, no_port):
    # Grouped by channel, the last row of a frame had silently replaced the other cable's.
    path = _file(tmp_path, _samples([[1200.0, 1800.0]], channels=[0, 0]))
    assert main(["stream", path, "--port", "loop://", "--protocol", "ssc32", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err == "frame 1: cables c0 and c1 are both on channel 0 (give each cable its own servo)\n"


def test_limits_the_wrong_way_round_are_refused_not_clamped(tmp_path, capsys, no_port):
    path = _file(tmp_path, _samples([[1500.0]], low=2100.0, high=2000.0))
    assert main(["stream", path, "--port", "loop://", "--protocol", "ssc32", "--quiet"]) == 2
    assert capsys.readouterr().err == "frame 1, cable c0: min_us 2100 is above max_us 2000\n"


def test_rows_of_one_frame_at_two_times_are_refused(tmp_path, capsys, no_port):
    samples = _samples([[1500.0, 1600.0]])
    first = samples[1]
    samples[1] = ServoSample(first.frame, 0.5, first.cable, first.tension_n, first.length_m, first.pulse_us,
                             first.channel, first.min_us, first.max_us)
    assert main(["stream", _file(tmp_path, samples), "--port", "loop://", "--protocol", "maestro",
                 "--quiet"]) == 2
    assert capsys.readouterr().err == "frame 1: its rows give two times, 0 s and 0.5 s (cable c1)\n"


@pytest.mark.parametrize("option", [["--multi-target"], ["--accel", "5"], ["--detect-baud"],
                                    ["--speed-us-s", "100"]])
def test_a_maestro_option_for_the_ssc32_is_refused_not_ignored(tmp_path, capsys, no_port, option):
    path = _file(tmp_path, _samples([[1500.0]]))
    assert main(["stream", path, "--port", "loop://", "--protocol", "ssc32", *option]) == 2
    assert "is a Maestro option; --protocol ssc32 has none of it" in capsys.readouterr().err


def test_a_trajectory_saved_with_a_byte_order_mark_is_read(tmp_path):
    from bendit.servo.trajectory_csv import read_trajectory_csv

    path = tmp_path / "traj.csv"
    path.write_bytes(b"\xef\xbb\xbf" + trajectory_csv_text(_samples([[1500.0]])).encode())
    assert [s.pulse_us for s in read_trajectory_csv(path)] == [1500.0]

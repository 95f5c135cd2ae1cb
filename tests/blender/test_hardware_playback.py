"""Play on hardware: timeline frames streamed to emulated Maestro / SSC-32 controllers.

The emulators (tests/emulators) sit on real pseudo-terminals and decode what arrives; every
test checks the decoded targets and the raw bytes against the encoders' documented output.
"""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

import bpy
import pytest
from bendit import blender as bb
from bendit.blender import exports, hardware_ops, hardware_playback, hardware_props
from bendit.hardware import maestro, ports
from bendit.hardware.ports import PortInfo
from bendit.servo.mapping import ServoSample
from bendit.servo.trajectory_csv import trajectory_csv_text
from conftest import ROOT

sys.path.insert(0, str(ROOT / "tests"))
from emulators.servo_controllers import MaestroEmulator, Ssc32Emulator  # noqa: E402

LOW, HIGH = 1000.0, 2000.0
GET_ERRORS = bytes([maestro.GET_ERRORS])


class RawMaestro(MaestroEmulator):
    def __init__(self) -> None:
        super().__init__()
        self.raw = b""

    def on_bytes(self, data: bytes, t: float) -> None:
        self.raw += data
        super().on_bytes(data, t)


class RawSsc32(Ssc32Emulator):
    def __init__(self) -> None:
        super().__init__()
        self.raw = b""

    def on_bytes(self, data: bytes, t: float) -> None:
        self.raw += data
        super().on_bytes(data, t)


def pulses(frame: int) -> list[float]:
    """Channel 0 ramps; channel 1 leaves its limits at frames 3 (above) and 5 (below)."""
    return [1000.0 + 100.0 * frame, {3: 2300.0, 5: 800.0}.get(frame, 1500.0)]


def clamped(frame: int) -> list[float]:
    return [min(max(p, LOW), HIGH) for p in pulses(frame)]


def samples(frames=range(1, 7), pulse_of=pulses) -> list[ServoSample]:
    return [ServoSample(f, (f - 1) / 24, f"c{ch}", 1.0, 0.1, p, ch, LOW, HIGH)
            for f in frames for ch, p in enumerate(pulse_of(f))]


@pytest.fixture
def timeline(scene):
    scene.render.fps, scene.render.fps_base = 24, 1.0
    scene.frame_start, scene.frame_end = 1, 6
    scene.frame_set(1)
    yield scene
    hardware_playback.stop_all()
    assert hardware_playback._on_frame_change not in bpy.app.handlers.frame_change_post


@pytest.fixture
def device(request):
    emulator = request.param()
    emulator.start()
    yield emulator
    hardware_playback.stop_all()
    emulator.stop()


def received(device, count: int, timeout: float = 2.0) -> list[tuple[int, float]]:
    deadline = time.monotonic() + timeout
    while len(device.targets) < count and time.monotonic() < deadline:
        time.sleep(0.005)
    time.sleep(0.05)  # nothing more may arrive
    return [(r.channel, r.pulse_us) for r in device.targets]


def expected(frames) -> list[tuple[int, float]]:
    return [(ch, p) for f in frames for ch, p in enumerate(clamped(f))]


@pytest.mark.parametrize("device", [RawMaestro], indirect=True)
@pytest.mark.parametrize("multi_target", [False, True])
def test_maestro_gets_each_timeline_frame_clamped(timeline, device, multi_target):
    session = bb.play_on_hardware(timeline, device.path, "maestro", samples(),
                                  multi_target=multi_target, speed_us_s=1000.0, acceleration=20)
    assert hardware_playback._on_frame_change in bpy.app.handlers.frame_change_post
    for frame in (2, 3, 4, 5):
        timeline.frame_set(frame)
        time.sleep(1 / 24)
    timeline.frame_set(9)  # outside the trajectory: nothing is sent
    assert session.wait_sent()
    got = received(device, 10)
    session.stop()
    timeline.frame_set(6)  # stopped: the handler is gone
    assert received(device, 10, timeout=0.1) == got
    assert got == expected([1, 2, 3, 4, 5])  # frame 1 at once, then one per frame change
    assert device.speeds == {0: 40, 1: 40} and device.accelerations == {0: 20, 1: 20}
    limits = maestro.set_speed(0, 1000.0) + maestro.set_acceleration(0, 20) + \
        maestro.set_speed(1, 1000.0) + maestro.set_acceleration(1, 20)
    if multi_target:
        frames = b"".join(maestro.set_multiple_targets(0, clamped(f)) for f in range(1, 6))
        assert frames[:3] == bytes([0x9F, 2, 0])
    else:
        frames = b"".join(maestro.set_target(ch, p) for f in range(1, 6)
                          for ch, p in enumerate(clamped(f)))
        assert frames[4:8] == bytes([0x84, 0x01, 0x70, 0x2E])  # 1500 µs on channel 1
    assert device.raw == GET_ERRORS + limits + frames + GET_ERRORS  # errors read before and after
    assert not session.port.is_open


@pytest.mark.parametrize("device", [RawSsc32], indirect=True)
def test_ssc32_group_moves_last_one_scene_frame(timeline, device):
    timeline.render.fps = 25  # the scene's frame duration times the moves: T = 40 ms
    session = bb.play_on_hardware(timeline, device.path, "ssc32", samples())
    for frame in (2, 3, 5):
        timeline.frame_set(frame)
        time.sleep(1 / 25)
    assert session.wait_sent()
    assert received(device, 8) == expected([1, 2, 3, 5])
    assert device.raw == (b"#0P1100#1P1500T40\r#0P1200#1P1500T40\r"
                          b"#0P1300#1P2000T40\r#0P1500#1P1000T40\r")
    assert {r.time_ms for r in device.targets} == {40}


@pytest.mark.parametrize("device", [RawSsc32], indirect=True)
def test_frames_between_pose_frames_are_blended(timeline, device):
    sparse = samples(frames=(1, 5), pulse_of=lambda f: [1000.0 + 100 * f, 1500.0])
    session = bb.play_on_hardware(timeline, device.path, "ssc32", sparse, send_current=False)
    assert session.step(3) == {0: 1300.0, 1: 1500.0}
    assert session.step(0) is None
    timeline.frame_set(4)
    assert session.wait_sent()
    assert received(device, 4) == [(0, 1300.0), (1, 1500.0), (0, 1400.0), (1, 1500.0)]
    assert device.raw == b"#0P1300#1P1500T42\r#0P1400#1P1500T42\r"


@pytest.mark.parametrize("device", [RawMaestro], indirect=True)
def test_vanished_device_is_reported_without_hang(timeline, device):
    session = bb.play_on_hardware(timeline, device.path, "maestro", samples())
    timeline.frame_set(2)
    assert session.wait_sent()
    device.vanish()
    started = time.monotonic()
    frame = 2
    while session.error is None and time.monotonic() - started < 3.0:
        frame = frame % 6 + 1
        timeline.frame_set(frame)  # the handler never raises
        time.sleep(0.01)
    assert time.monotonic() - started < 3.0, "no error within 3 s"
    assert "Maestro on " in session.error and "write failed" in session.error
    state, message = hardware_ops.tick(session, playing=True)
    assert state == hardware_ops.FAILED and session.error in message
    timeline.frame_set(frame % 6 + 1)  # the next frame change ends the failed session
    assert session not in hardware_playback.SESSIONS and not session.port.is_open
    assert hardware_playback._on_frame_change not in bpy.app.handlers.frame_change_post
    with pytest.raises(bb.PlaybackError, match="write failed"):
        session.step(3)


@pytest.mark.parametrize("device", [RawSsc32], indirect=True)
def test_operator_plays_the_csv_range_and_leaves_the_scene(timeline, device, tmp_path):
    path = tmp_path / "traj.csv"
    path.write_text(trajectory_csv_text(samples()))
    settings = timeline.bendit.hardware
    settings.custom_port, settings.protocol, settings.trajectory_path = \
        device.path, "ssc32", str(path)
    timeline.frame_set(4)
    started = time.monotonic()
    assert bpy.ops.bendit.play_on_hardware() == {"FINISHED"}
    assert 5 / 24 - 0.02 < time.monotonic() - started < 2.0  # frames 1..6 in real time
    assert received(device, 12) == expected(range(1, 7))
    assert timeline.frame_current == 4 and not hardware_playback.SESSIONS


@pytest.mark.parametrize("device", [RawMaestro], indirect=True)
def test_operator_reports_a_vanished_device_and_changes_nothing(timeline, device, tmp_path):
    path = tmp_path / "traj.csv"
    path.write_text(trajectory_csv_text(samples(frames=range(1, 49))))  # 2 s at 24 fps
    settings = timeline.bendit.hardware
    settings.custom_port, settings.trajectory_path = device.path, str(path)
    threading.Timer(0.3, device.vanish).start()  # unplugged mid-stream
    started = time.monotonic()
    with pytest.raises(RuntimeError, match="Play on hardware stopped: Maestro on .*write failed"):
        bpy.ops.bendit.play_on_hardware()
    assert 0.3 < time.monotonic() - started < 1.0  # stopped at once, not at the end
    assert 0 < len(device.targets) < 2 * 48
    assert timeline.frame_current == 1 and not hardware_playback.SESSIONS
    assert hardware_playback._on_frame_change not in bpy.app.handlers.frame_change_post
    # Unplugged before playing: the port is gone (or dead) and that is what the user reads.
    with pytest.raises(RuntimeError, match="cannot open|write failed"):
        bpy.ops.bendit.play_on_hardware()


@pytest.mark.parametrize("device", [RawMaestro], indirect=True)
def test_design_result_path_and_the_modal_steps(timeline, device, monkeypatch):
    def fake_export(scene, filepath):  # what File > Export > Servo Trajectory would write
        with open(filepath, "w", encoding="utf-8") as f:
            f.write(trajectory_csv_text(samples()))
        return filepath

    monkeypatch.setattr(exports, "export_servo", fake_export)
    session = bb.play_on_hardware(timeline, device.path, "maestro")
    # The modal operator's timer (the bpy module has no event loop to run it: its steps).
    assert hardware_ops.tick(session, playing=True)[0] == hardware_ops.RUNNING
    assert hardware_ops.tick(session, playing=False)[0] == hardware_ops.STOPPED
    timeline.frame_set(2)
    assert session.wait_sent()
    assert received(device, 4) == expected([1, 2])
    assert bpy.ops.bendit.stop_hardware() == {"FINISHED"}
    state, message = hardware_ops.tick(session, playing=True)
    assert state == hardware_ops.STOPPED and "port closed" in message
    assert not session.port.is_open and not hardware_playback.SESSIONS


def _stale_errors() -> MaestroEmulator:
    return MaestroEmulator(errors=0b10)  # a serial overrun left from before


def _error_on_the_fifth_target() -> MaestroEmulator:
    return MaestroEmulator(error_after=(5, 0b10000))


def _no_answer() -> MaestroEmulator:
    return MaestroEmulator(silent=True)


@pytest.mark.parametrize("device", [_stale_errors], indirect=True)
def test_maestro_errors_from_before_are_noted_and_cleared(timeline, device):
    session = bb.play_on_hardware(timeline, device.path, "maestro", samples())
    assert session.notes == [f"The Maestro on {device.path} had serial overrun error from before this "
                             "playback (now cleared)"]
    timeline.frame_set(2)
    assert session.wait_sent()
    session.stop()
    assert device.error_queries == 2 and session.device_errors is None


@pytest.mark.parametrize("device", [_error_on_the_fifth_target], indirect=True)
def test_a_maestro_error_during_playback_is_reported(timeline, device, tmp_path):
    # The Maestro sends its servos home on an error: the motion was not what was played.
    path = tmp_path / "traj.csv"
    path.write_text(trajectory_csv_text(samples()))
    settings = timeline.bendit.hardware
    settings.custom_port, settings.trajectory_path = device.path, str(path)
    with pytest.raises(RuntimeError, match=f"Play on hardware: Maestro on {device.path}: serial protocol "
                                           "error during playback; on each error the Maestro sent its servos"):
        bpy.ops.bendit.play_on_hardware()
    assert len(device.targets) == 12 and device.error_queries == 2 and not hardware_playback.SESSIONS


@pytest.mark.parametrize("device", [_error_on_the_fifth_target], indirect=True)
def test_the_stop_button_reports_a_maestro_error(timeline, device):
    session = bb.play_on_hardware(timeline, device.path, "maestro", samples())
    for frame in (2, 3):
        timeline.frame_set(frame)
    assert session.wait_sent()
    with pytest.raises(RuntimeError, match="serial protocol error during playback"):
        bpy.ops.bendit.stop_hardware()
    assert session.device_errors is not None and not session.port.is_open


@pytest.mark.parametrize("device", [_error_on_the_fifth_target], indirect=True)
def test_a_maestro_error_ends_a_long_playback_when_it_happens(timeline, device, monkeypatch):
    # Its errors had been read only when playback ended, however long after the servos went home.
    from bendit.blender import hardware_stream

    monkeypatch.setattr(hardware_stream, "CHECK_EVERY_S", 0.2)
    session = bb.play_on_hardware(timeline, device.path, "maestro", samples())
    for frame in (2, 3, 4):  # two targets a frame: the error comes with the fifth, at frame 4
        timeline.frame_set(frame)
        assert session.wait_sent()
        time.sleep(0.25)
    timeline.frame_set(5)  # sent, then the check finds the error and ends the stream
    assert session.wait_sent() and session.error is not None
    with pytest.raises(bb.PlaybackError, match="serial protocol error during playback"):
        session.step(6)
    assert not session.port.is_open and len(device.targets) <= 10


@pytest.mark.parametrize("device", [_no_answer], indirect=True)
def test_a_maestro_that_does_not_answer_is_played_to_with_a_note(timeline, device):
    session = bb.play_on_hardware(timeline, device.path, "maestro", samples())
    assert "did not answer Get Errors" in session.notes[0]
    timeline.frame_set(2)
    assert session.wait_sent()
    session.stop()
    assert received(device, 4) == expected([1, 2])
    assert device.error_queries == 1 and session.device_errors is None  # not asked again


@pytest.mark.parametrize("trajectory", [None, ""], ids=["none", "an empty path"])
def test_design_result_is_needed_without_a_csv(timeline, trajectory):
    # An empty path had been read as a file name: the result of the design, as None, is meant.
    with pytest.raises(bb.PlaybackError, match="No design result yet"):
        bb.play_on_hardware(timeline, "/dev/null", "maestro", trajectory)


def test_pulses_the_ssc32_cannot_take_are_refused_before_opening(timeline):
    wide = [ServoSample(1, 0.0, "c", 1.0, 0.1, 2600.0, 0, 400.0, 2600.0)]
    with pytest.raises(bb.PlaybackError, match="frame 1: SSC-32 pulse 2600 us"):
        bb.play_on_hardware(timeline, "/nonexistent/port", "ssc32", wide)
    with pytest.raises(bb.PlaybackError, match="/nonexistent/port: cannot open"):
        bb.play_on_hardware(timeline, "/nonexistent/port", "maestro", wide)


def test_a_network_port_is_refused_while_online_access_is_off(timeline, monkeypatch):
    sample = [ServoSample(1, 0.0, "c", 1.0, 0.1, 1500.0, 0, 1000.0, 2000.0)]
    monkeypatch.setattr(hardware_playback, "online_access", lambda: False)
    with pytest.raises(bb.PlaybackError, match="a network port, and Blender's online access is off"):
        bb.play_on_hardware(timeline, "socket://localhost:9", "maestro", sample)
    with pytest.raises(bb.PlaybackError, match="/nonexistent/port: cannot open"):  # a device: not asked
        bb.play_on_hardware(timeline, "/nonexistent/port", "maestro", sample)


@pytest.mark.parametrize("device", [MaestroEmulator], indirect=True)
def test_port_menu_lists_the_controller(timeline, device, monkeypatch):
    settings = timeline.bendit.hardware
    monkeypatch.setattr(ports, "available_ports",
                        lambda: [PortInfo(device.path, "Pololu Maestro (emulated)", "PTY")])
    assert bpy.ops.bendit.refresh_ports() == {"FINISHED"}
    items = hardware_props.port_items(settings, bpy.context)
    assert items == [(device.path, device.path, "Pololu Maestro (emulated)")]
    settings.port = device.path
    assert settings.port == device.path and hardware_props.chosen_port(settings) == device.path
    monkeypatch.setattr(ports, "available_ports", lambda: [])
    bpy.ops.bendit.refresh_ports()
    assert hardware_props.chosen_port(settings) == ""
    with pytest.raises(RuntimeError, match="Choose a serial port"):
        bpy.ops.bendit.play_on_hardware()
    monkeypatch.undo()
    hardware_props.refresh_ports()


def test_panel_and_operators_are_registered():
    panel = bpy.types.BENDIT_PT_hardware
    assert (panel.bl_category, panel.bl_parent_id) == ("Bend-It", "BENDIT_PT_main")
    for op in ("play_on_hardware", "stop_hardware", "refresh_ports"):
        assert hasattr(bpy.ops.bendit, op)


def test_modal_operator_in_a_real_window_follows_the_timeline(tmp_path):
    """Debian's Blender under Xvfb: timeline playback, Esc, and an unplugged device."""
    import serial
    from test_window_panel import needs_window, run_in_window

    if needs_window.args[0]:
        pytest.skip(needs_window.kwargs["reason"])
    serial_dir = tmp_path / "serial_pkg"
    serial_dir.mkdir()
    (serial_dir / "serial").symlink_to(Path(serial.__file__).resolve().parent, True)
    report = run_in_window("hardware_playback.py", tmp_path, str(serial_dir), timeout=120,
                           blender_args=("--enable-event-simulate",))
    assert "error" not in report, report.get("error")
    # The shortcut started a session and the timeline.
    assert report["started"]["sessions"] == 1 and report["started"]["playing"]
    playing = report["playing"]
    assert playing["sessions"] == 1 and playing["frame"] > 2  # the timeline advanced (slowly, under Xvfb)
    pulses = [p for _, p in playing["received"]]
    assert len(pulses) >= 2 and pulses == sorted(pulses)  # one per frame, in order
    assert all(p in {min(1000.0 + 5.0 * f, 1600.0) for f in range(1, 241)} for p in pulses)
    # Esc: session over, port closed, the playback it started cancelled, frame restored.
    assert report["after_esc"] == {**report["after_esc"], "sessions": 0, "playing": False,
                                   "frame": 1}
    assert report["started_again"]["sessions"] == 1 and report["started_again"]["playing"]
    # Unplugged mid-play: reported (no traceback), session ended, scene back at its frame.
    assert report["after_unplug"]["sessions"] == 0 and not report["after_unplug"]["playing"]
    assert report["after_unplug"]["frame"] == 1

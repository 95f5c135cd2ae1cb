"""Run inside a real Blender window: ``bendit.play_on_hardware`` (modal) follows the playing
timeline, sends to an emulated Maestro on a pty, stops on Esc and on a vanished device.

``blender --factory-startup --enable-event-simulate --python-exit-code 1 --python
hardware_playback.py -- ROOT PKGS REPORT SERIAL_DIR`` (SERIAL_DIR holds pyserial, which
Blender's own Python may lack). Writes REPORT (JSON).
"""

import json
import sys
import time

import bpy

root, pkgs, report_path, serial_dir = sys.argv[sys.argv.index("--") + 1:][:4]
sys.path[:0] = [pkgs, serial_dir, f"{root}/tests", f"{root}/tests/blender/window"]

import bendit  # noqa: E402
from emulators.servo_controllers import MaestroEmulator  # noqa: E402
from harness import guarded, invoke_by_shortcut, press_esc, window_context  # noqa: E402

bpy.context.preferences.view.show_splash = False
bendit.register()

report: dict = {"bendit": bendit.__file__, "version": bpy.app.version_string}
PLAY_SECONDS = 20.0  # at most, before Esc
INVOKE_SECONDS = 5.0  # at most, for a pressed shortcut to start a session
device = MaestroEmulator().start()


def _guarded(step):
    return guarded(step, report, _finish)


def _finish():
    from bendit.blender import hardware_playback

    with open(report_path, "w") as f:
        json.dump(report, f)
    # No thread may be left running when Blender quits (its Python finalises under them):
    # end the sessions and the emulator, then quit from a fresh timer, after the modal
    # operator has seen its session end.
    hardware_playback.stop_all()
    device.stop()
    bpy.app.timers.register(_quit, first_interval=0.3)


def _quit():
    bendit.unregister()
    bpy.ops.wm.quit_blender()


def _state(key):
    from bendit.blender import hardware_playback

    window, _ = window_context()
    report[key] = {"sessions": len(hardware_playback.SESSIONS),
                   "playing": bool(window.screen.is_animation_playing),
                   "frame": bpy.context.scene.frame_current,
                   "received": [[r.channel, r.pulse_us] for r in device.targets]}


def _invoke_then(key, then):
    """Press Play on Hardware's shortcut; once a session runs (or after INVOKE_SECONDS),
    record state ``key`` and go on with ``then`` half a second later."""
    from bendit.blender import hardware_playback

    invoke_by_shortcut("bendit.play_on_hardware")
    deadline = time.monotonic() + INVOKE_SECONDS

    def poll():
        if not hardware_playback.SESSIONS and time.monotonic() < deadline:
            return 0.05
        _state(key)
        bpy.app.timers.register(_guarded(then), first_interval=0.5)
        return None
    bpy.app.timers.register(_guarded(poll), first_interval=0.05)


def _start():
    from bendit.servo.mapping import ServoSample
    from bendit.servo.trajectory_csv import trajectory_csv_text

    scene = bpy.context.scene
    window, _ = window_context()
    max(window.screen.areas, key=lambda a: a.width * a.height).type = "VIEW_3D"
    scene.render.fps, scene.frame_start, scene.frame_end = 24, 1, 240
    scene.frame_set(1)
    rows = [ServoSample(f, (f - 1) / 24, "c0", 1.0, 0.1, 1000.0 + 5.0 * f, 0, 1000.0, 1600.0)
            for f in range(1, 241)]
    path = f"{report_path}.traj.csv"
    with open(path, "w") as f:
        f.write(trajectory_csv_text(rows))
    settings = scene.bendit.hardware
    settings.custom_port, settings.trajectory_path = device.path, path
    _invoke_then("started", _play)


def _play():
    deadline = time.monotonic() + PLAY_SECONDS
    bpy.app.timers.register(_guarded(lambda: _press_esc(deadline)), first_interval=0.5)


def _press_esc(deadline):
    """Esc once the timeline has played a few frames (slowly under Xvfb on a busy machine:
    after a fixed second it had once shown frame 2 only), or at the deadline."""
    if bpy.context.scene.frame_current <= 3 and time.monotonic() < deadline:
        return 0.2  # poll again
    _state("playing")
    press_esc()
    bpy.app.timers.register(_guarded(_after_esc), first_interval=0.5)
    return None


def _after_esc():
    _state("after_esc")
    device.targets.clear()
    _invoke_then("started_again", _unplug)


def _unplug():
    device.vanish()
    bpy.app.timers.register(_guarded(_after_unplug), first_interval=1.0)


def _after_unplug():
    _state("after_unplug")
    _finish()


bpy.app.timers.register(_guarded(_start), first_interval=1.0)

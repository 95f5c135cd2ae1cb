"""Cable length → spool angle → pulse, limit flags, the trajectory CSV and the servo command."""

from __future__ import annotations

import json
import sys
import types
from dataclasses import dataclass

import pytest
from bendit.cli import main
from bendit.servo.mapping import ServoConfig, ServoConfigError, map_frames, servos_from_spec
from bendit.servo.trajectory_csv import HEADER, read_trajectory_csv, trajectory_csv_text


@dataclass
class Solution:
    frame: int
    tensions: dict[str, float]
    cable_lengths: dict[str, float]
    converged: bool = True
    error_max: float = 0.0


SERVO = ServoConfig(channel=3, spool_radius=0.008, neutral_us=1500, us_per_rad=636.6,
                    min_us=1000, max_us=2000, direction=-1, max_speed_rad_s=6.0)


def test_pulse_follows_the_length_change_over_the_spool_radius():
    solutions = [Solution(1, {"flexor": 0.5}, {"flexor": 0.100}),
                 Solution(2, {"flexor": 1.5}, {"flexor": 0.096})]
    samples = map_frames(solutions, {"flexor": SERVO}, fps=24)
    assert samples[0].pulse_us == pytest.approx(1500.0)
    # Δℓ = −4 mm, Δθ = −1 · (−0.004) / 0.008 = 0.5 rad → 1500 + 318.3 µs.
    assert samples[1].pulse_us == pytest.approx(1500 + 636.6 * 0.5)
    assert samples[1].time_s == pytest.approx(1 / 24)
    assert (samples[1].tension_n, samples[1].channel) == (1.5, 3)
    assert samples[1].flags == ("speed",)  # 0.5 rad in 1/24 s = 12 rad/s > 6 rad/s


def test_pulses_beyond_the_limits_are_clamped_and_flagged():
    lengths = [0.100, 0.099, 0.110, 0.085]
    solutions = [Solution(k + 1, {}, {"c": length}, converged=k != 3)
                 for k, length in enumerate(lengths)]
    slow = ServoConfig(channel=0, spool_radius=0.008, max_speed_rad_s=100.0)
    samples = map_frames(solutions, {"c": slow}, fps=10)
    assert [s.pulse_us for s in samples] == pytest.approx([1500, 1420.425, 2000, 1000])
    assert samples[2].flags == ("clamped_max",)
    assert samples[3].flags == ("clamped_min", "not_converged")


def test_trajectory_csv_round_trips_with_its_extra_columns(tmp_path):
    solutions = [Solution(k, {"a": 1.0, "b": 2.0}, {"a": 0.1 - 0.001 * k, "b": 0.2})
                 for k in range(1, 4)]
    servos = {"a": SERVO, "b": ServoConfig(channel=4, spool_radius=0.01)}
    samples = map_frames(solutions, servos, fps=24)
    path = tmp_path / "traj.csv"
    path.write_text(trajectory_csv_text(samples))
    assert path.read_text().splitlines()[0] == ",".join(HEADER) + ",channel,min_us,max_us,flags"
    back = read_trajectory_csv(path)
    assert [(s.frame, s.cable, s.channel, s.flags) for s in back] == [
        (s.frame, s.cable, s.channel, s.flags) for s in samples]
    assert [s.pulse_us for s in back] == pytest.approx([s.pulse_us for s in samples], abs=0.01)


def test_servo_config_errors_name_the_path():
    with pytest.raises(ServoConfigError, match=r"servos\.flexor: no servo"):
        servos_from_spec({"servos": {}}, ["flexor"])
    with pytest.raises(ServoConfigError, match=r"servos\.flexor\.spool_radius: missing"):
        servos_from_spec({"servos": {"flexor": {"channel": 0}}}, ["flexor"])
    with pytest.raises(ServoConfigError, match="share a channel"):
        servos_from_spec({"servos": {"a": {"channel": 0, "spool_radius": 0.01},
                                     "b": {"channel": 0, "spool_radius": 0.01}}}, ["a", "b"])


@pytest.mark.parametrize("field, value, message", [
    ("min_us", "abc", "must be a number"),
    ("max_us", float("nan"), "must be a number"),
    ("neutral_us", None, "must be a number"),
    ("us_per_rad", 0, "must be > 0"),
    ("spool_radius", -0.01, "must be > 0"),
    ("max_speed_rad_s", True, "must be a number"),
    ("channel", 1.5, "must be a whole number >= 0"),
    ("channel", -1, "must be a whole number >= 0"),
    ("direction", 2, "must be 1 or -1"),
])
def test_a_servo_field_of_the_wrong_type_or_range_is_named(field, value, message):
    entry = {"channel": 0, "spool_radius": 0.01, field: value}
    with pytest.raises(ServoConfigError, match=rf"^servos\.flexor\.{field}: {message}$"):
        servos_from_spec({"servos": {"flexor": entry}}, ["flexor"])


def test_servos_that_are_not_objects_are_named():
    with pytest.raises(ServoConfigError, match=r"^servos: must be an object"):
        servos_from_spec({"servos": ["flexor"]}, ["flexor"])
    with pytest.raises(ServoConfigError, match=r"^servos\.flexor: must be an object"):
        servos_from_spec({"servos": {"flexor": 3}}, ["flexor"])


def _files(tmp_path):
    result = {"spec": {"cables": [{"name": "flexor"}],
                       "servos": {"flexor": {"channel": 1, "spool_radius": 0.008}}}}
    frames = {"fps": 24, "frames": [{"frame": 1, "targets": {}}, {"frame": 2, "targets": {}}]}
    (tmp_path / "r.json").write_text(json.dumps(result))
    (tmp_path / "f.json").write_text(json.dumps(frames))
    return [str(tmp_path / "r.json"), "--frames", str(tmp_path / "f.json"),
            "-o", str(tmp_path / "t.csv"), "--quiet"]


def test_servo_command_writes_the_trajectory_from_fit_frames(tmp_path, monkeypatch):
    calls = []

    def fit_frames(result, frames, progress=None):
        calls.append(len(frames))
        return [Solution(1, {"flexor": 1.0}, {"flexor": 0.1}),
                Solution(2, {"flexor": 2.0}, {"flexor": 0.099}, converged=False)]

    monkeypatch.setitem(sys.modules, "bendit.tracking",
                        types.SimpleNamespace(fit_frames=fit_frames))
    assert main(["servo", *_files(tmp_path)]) == 1  # frame 2 did not converge
    samples = read_trajectory_csv(tmp_path / "t.csv")
    assert calls == [2] and [s.frame for s in samples] == [1, 2]
    assert samples[1].pulse_us == pytest.approx(1500 - 636.6 * 0.125, abs=0.01)
    assert samples[1].flags == ("not_converged",)


def test_servo_command_without_the_solver_fails_clearly(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "bendit.tracking", None)  # import raises ImportError
    assert main(["servo", *_files(tmp_path)]) == 1
    assert "bendit.tracking.fit_frames" in capsys.readouterr().err
    assert not (tmp_path / "t.csv").exists()


def test_servo_command_refuses_an_output_directory_before_fitting(tmp_path, monkeypatch, capsys):
    def fit_frames(*_args, **_kwargs):
        raise AssertionError("fitted although the trajectory cannot be written")

    monkeypatch.setitem(sys.modules, "bendit.tracking", types.SimpleNamespace(fit_frames=fit_frames))
    args = _files(tmp_path)
    args[args.index("-o") + 1] = str(tmp_path)
    assert main(["servo", *args]) == 2
    assert "is a directory" in capsys.readouterr().err


def test_servo_command_with_a_non_numeric_servo_field_exits_2_naming_it(tmp_path, capsys):
    args = _files(tmp_path)
    result = json.loads((tmp_path / "r.json").read_text())
    result["spec"]["servos"]["flexor"]["min_us"] = "abc"
    (tmp_path / "r.json").write_text(json.dumps(result))
    assert main(["servo", *args]) == 2
    assert capsys.readouterr().err == "servos.flexor.min_us: must be a number\n"


@pytest.mark.parametrize(("document", "message"), [
    ({"fps": 24, "fsp": 30, "frames": [{"frame": 1, "targets": {}}]}, "fsp: unknown field (expected fps, frames)"),
    ({"fps": 24, "frames": {}}, "frames: must be an array of {frame, targets}"),
])
def test_a_frames_file_with_an_unknown_field_or_no_frame_array_exits_2_naming_it(tmp_path, capsys, document,
                                                                                  message):
    args = _files(tmp_path)
    (tmp_path / "f.json").write_text(json.dumps(document))
    assert main(["servo", *args]) == 2
    assert capsys.readouterr().err == message + "\n"

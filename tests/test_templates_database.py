"""Template database: build, round trip, cache, rebuild on damage or changed settings; retrieval."""

import hashlib
import json
import math
import struct
from pathlib import Path

import numpy as np
import pytest
from bendit.templates import TemplateError, best_matches, database
from bendit.templates.retrieval import estimated_scores, interpolation_weights

MATERIAL = {"youngs_modulus": 209e9, "shear_modulus": 80e9, "yield_strength": 1.6e9, "density": 7850.0,
            "radius": 0.0005}
# A small database: low h_max keeps the generic spikes short, few samples keep the build fast.
MACHINE = {"template_length": 0.020, "h_max": 0.010, "d_min": 0.007, "alpha_max_deg": 120.0}
SMALL = {"generic_levels": (3, 3, 3), "max_per_template": 1, "templates": ["T0", "T1", "T6", "T11"]}


@pytest.fixture(scope="module")
def cache(tmp_path_factory):
    path = tmp_path_factory.mktemp("cache")
    mp = pytest.MonkeyPatch()
    mp.setenv("BENDIT_CACHE_DIR", str(path))
    yield path
    mp.undo()


@pytest.fixture(scope="module")
def db(cache):
    calls = []
    built = database.load_database(MATERIAL, MACHINE, progress=lambda d, t: calls.append((d, t)), **SMALL)
    assert calls and calls[-1][0] == calls[-1][1]
    return built


def test_database_is_built_in_the_cache_dir_with_all_samples_and_scores(db, cache):
    assert db.path == database.database_path(MATERIAL, MACHINE) and db.path.exists()
    assert db.path.parent == cache and db.path.name.startswith("templates_r500um_")
    assert db.num_generic == 27 and db.generic_response.shape == (27, 20, 3)
    types = db.counts_by_type()
    assert types["T0"] == 1 and types["T1"] == 2 and types["T6"] == 1  # θ ∈ {0, π}; T0, T6 only θ = 0
    assert db.scores.shape == (27, db.num_fabricable) and db.scores.dtype == np.float32
    assert np.all(np.isfinite(db.scores)) and db.unconverged == 0
    straight = [i for i, p in enumerate(db.generic_params) if p[1] == 0 and p[2] == 0]
    t0 = [i for i, f in enumerate(db.fabricable) if f[0] == "T0"][0]
    assert db.scores[straight, t0].max() < 1e-3


def test_round_trip_reads_back_identical_arrays_and_samples(db):
    again = database.read_database(db.path)
    assert again.settings == db.settings and again.fabricable == db.fabricable
    assert np.array_equal(again.scores, db.scores)
    assert np.array_equal(again.generic_response, db.generic_response)
    assert np.array_equal(again.generic_params, db.generic_params)


def test_cached_database_is_reused_without_building(db, monkeypatch):
    monkeypatch.setattr(database, "build_database", lambda *a, **k: pytest.fail("rebuilt a valid cache"))
    again = database.load_database(MATERIAL, MACHINE, **SMALL)
    assert np.array_equal(again.scores, db.scores)


def test_damaged_file_fails_its_checksum_and_is_rebuilt(db):
    data = bytearray(db.path.read_bytes())
    data[len(data) // 2] ^= 0xFF
    db.path.write_bytes(bytes(data))
    with pytest.raises(database.DatabaseError, match="checksum"):
        database.read_database(db.path)
    rebuilt = database.load_database(MATERIAL, MACHINE, **SMALL)
    assert np.allclose(rebuilt.scores, db.scores, rtol=1e-5, atol=1e-6)
    database.read_database(db.path)  # valid again
    truncated = db.path.read_bytes()[:100]
    db.path.write_bytes(truncated)
    with pytest.raises(database.DatabaseError):
        database.read_database(db.path)
    database.load_database(MATERIAL, MACHINE, **SMALL)  # the cache valid again for the tests after


def _rewritten(db, tmp_path, change) -> str:
    """A copy of the database file with ``change`` applied to its header, checksum made good."""
    data = db.path.read_bytes()[:-32]
    _, head_len = struct.unpack("<II", data[8:16])
    header = json.loads(data[16:16 + head_len])
    change(header)
    head = json.dumps(header).encode()
    body = data[:8] + struct.pack("<II", database.FORMAT_VERSION, len(head)) + head + data[16 + head_len:]
    path = tmp_path / "edited.bdb"
    path.write_bytes(body + hashlib.sha256(body).digest())
    return str(path)


@pytest.mark.parametrize("change", [
    lambda h: h["settings"].pop("max_per_template"),
    lambda h: h.update(settings=[1, 2]),
    lambda h: h["settings"].pop("machine"),
    lambda h: h["fabricable"][0].__setitem__(1, [1, 2]),
    lambda h: h["generic"]["params"][0].__setitem__(0, float("nan")),
], ids=["no max_per_template", "settings a list", "no machine", "values a list", "nan parameter"])
def test_a_good_checksum_over_a_header_of_another_layout_is_a_damaged_file(db, tmp_path, change):
    # Each had raised KeyError, TypeError or AttributeError out of templates info and design (audit).
    with pytest.raises(database.DatabaseError, match="edited.bdb"):
        database.read_database(_rewritten(db, tmp_path, change))


def test_another_wire_gets_its_own_file_and_changed_settings_rebuild(db, tmp_path):
    stiffer = {**MATERIAL, "youngs_modulus": 2 * MATERIAL["youngs_modulus"],
               "shear_modulus": 2 * MATERIAL["shear_modulus"]}
    other = database.load_database(stiffer, MACHINE, **SMALL)
    assert other.settings["material"]["youngs_modulus"] == 2 * MATERIAL["youngs_modulus"]
    # Its own file: designs alternating between two machines had rebuilt one file each time.
    assert other.path != db.path and database.read_database(db.path).settings == db.settings
    # Scores are dimensionless and the loads scale with E I: scaling E and G scores the same.
    assert np.allclose(other.scores, db.scores, rtol=1e-3, atol=1e-5)
    copy = tmp_path / "copy.bdb"
    copy.write_bytes(db.path.read_bytes())
    fewer = database.load_database(MATERIAL, MACHINE, path=copy, **{**SMALL, "templates": ["T0", "T1"]})
    assert database.read_database(copy).settings == fewer.settings != db.settings  # rebuilt in place


def test_interpolation_weights_follow_the_k2_formula():
    d = np.array([0.1, 0.3])
    w = interpolation_weights(d)
    assert w == pytest.approx([(0.4 - 0.1) / 0.4, (0.4 - 0.3) / 0.4])
    assert interpolation_weights(np.array([0.0, 0.2])) == pytest.approx([1, 0])
    w3 = interpolation_weights(np.array([1.0, 2.0, 3.0]))
    assert w3 == pytest.approx([5 / 12, 4 / 12, 3 / 12]) and w3.sum() == pytest.approx(1)


def test_best_matches_returns_L_sorted_matches_with_the_rotation_added(db):
    p = db.generic_params[5]
    values = {"w": p[0] + 1e-4, "h1": p[1], "h2": p[2], "theta": 0.5}
    matches = best_matches(db, values, L=5)
    assert len(matches) == 5
    assert [m.score for m in matches] == sorted(m.score for m in matches)
    est, nearest, w = estimated_scores(db, values)
    assert nearest[0] == 5 and w.sum() == pytest.approx(1) and w[0] > w[1]
    assert matches[0].score == pytest.approx(est.min(), rel=1e-6)
    for m in matches:
        rotation = (lambda f: f[2] + 0.5) if m.values else (lambda f: 0.0)  # T0 has no rotation
        assert any(f[0] == m.type and f[1] == m.values
                   and abs(math.remainder(rotation(f) - m.theta, 2 * math.pi)) < 1e-12 for f in db.fabricable)
    only = best_matches(db, values, L=3, types=["T11", "T1"])
    assert {m.type for m in only} <= {"T11", "T1"} and len(only) == 3
    distinct = best_matches(db, values, L=6, distinct_types=True)
    assert len({m.type for m in distinct}) == len(distinct) == 4  # every type once


def test_cli_info_reports_the_cached_database_and_a_missing_one(tmp_path, monkeypatch, capsys):
    import json

    from bendit.cli import main
    from bendit.commands.templates import settings_for

    monkeypatch.setenv("BENDIT_CACHE_DIR", str(tmp_path))
    assert main(["templates", "info", "--radius", "0.5"]) == 1
    assert "no database yet" in capsys.readouterr().err
    material, machine = settings_for(0.5)
    db = database.load_database(material, machine, **SMALL)
    assert main(["templates", "info", "--radius", "0.5", "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["path"] == str(db.path) and info["generic_samples"] == 27
    assert info["fabricable_by_type"] == db.counts_by_type()
    assert info["current"] is False  # built with test sample counts, not the defaults


def test_cli_spec_names_the_database_a_design_of_that_spec_reads(tmp_path, monkeypatch, capsys):
    """--spec takes the material, the machine and options.user_templates from a spec (SI), so a
    database for a brass wire on another machine with a user template can be built before its
    design; --radius alone only knows spring steel and the paper's machine."""
    from bendit.cli import main
    from bendit.core.template_stages import template_machine
    from bendit.spec import normalize_spec
    from bendit.templates.library import template_names, templates_registered

    monkeypatch.setenv("BENDIT_CACHE_DIR", str(tmp_path / "cache"))
    spec = json.loads((Path(__file__).parent / "data" / "finger.json").read_text())
    spec["material"] = {**spec["material"], "youngs_modulus": 100e9, "shear_modulus": 37e9}
    spec["machine"] = MACHINE
    spec["options"]["user_templates"] = [{"name": "UX", "params": [
        {"name": "h", "lower": "d_min", "upper": "h_max", "initial": "d_min"}],
        "vertices": [["0", "0"], ["0.4*l", "h"], ["l", "0"]]}]
    path = tmp_path / "brass.json"
    path.write_text(json.dumps(spec))
    normal = normalize_spec(spec)
    with templates_registered(normal["options"]["user_templates"]):  # as a design reads it
        db = database.load_database(normal["material"], template_machine(normal), **SMALL)
    assert "UX" not in template_names()  # registered for that block only
    assert main(["templates", "info", "--spec", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["path"] == str(db.path) and info["settings"]["material"]["youngs_modulus"] == 100e9
    assert "UX" not in template_names()
    assert main(["templates", "info", "--radius", "0.5"]) == 1  # spring steel: another file
    assert "no database yet" in capsys.readouterr().err
    path.write_text(json.dumps({**spec, "rods": []}))
    assert main(["templates", "build", "--spec", str(path), "--quiet"]) == 2
    assert "rods" in capsys.readouterr().err


@pytest.mark.parametrize(("content", "message"), [
    (None, "cannot read it"), ('{"name": ', "Expecting value"), ('{"x": 1}', "missing field 'name'")])
def test_cli_reports_a_user_template_file_it_cannot_use_in_one_line(content, message, tmp_path, monkeypatch,
                                                                      capsys):
    # These were tracebacks (FileNotFoundError, JSONDecodeError, TemplateError) with exit 1.
    from bendit.cli import main

    monkeypatch.setenv("BENDIT_CACHE_DIR", str(tmp_path / "cache"))
    path = tmp_path / "mine.json"
    if content is not None:
        path.write_text(content)
    for action in ("build", "info"):
        assert main(["templates", action, "--templates", str(path)]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"{path}: ") and message in err and len(err.splitlines()) == 1
    assert not (tmp_path / "cache").exists()  # nothing was built


@pytest.fixture
def user_template_file(tmp_path):
    """Write a user template file; unregister what the CLI registered from it afterwards."""
    from bendit.templates.library import unregister_template

    names = []

    def write(**changes):
        definition = {"name": "UX", "params": [{"name": "h", "lower": "d_min", "upper": "h_max",
                                                "initial": "d_min"}],
                      "vertices": [["0", "0"], ["0.4*l", "h"], ["l", "0"]], **changes}
        names.append(definition["name"])
        path = tmp_path / "mine.json"
        path.write_text(json.dumps(definition))
        return path

    yield write
    for name in names:
        unregister_template(name)


def test_build_names_a_user_parameter_whose_bounds_cross_for_this_wire(user_template_file, tmp_path,
                                                                       monkeypatch, capsys):
    # 39 r <= l at r = 0.5 mm (and at load), > l at r = 2 mm: it had built without the template.
    from bendit.cli import main

    monkeypatch.setenv("BENDIT_CACHE_DIR", str(tmp_path / "cache"))
    path = user_template_file(params=[{"name": "h", "lower": "39*r", "upper": "l", "initial": "39*r"}])
    assert main(["templates", "build", "--radius", "2", "--quiet", "--templates", str(path)]) == 2
    err = capsys.readouterr().err
    assert "template UX: parameter h: lower 0.078 > upper 0.072" in err and len(err.splitlines()) == 1
    assert not any((tmp_path / "cache").glob("*.bdb"))


def test_build_says_which_template_no_shape_of_passes_its_checks(user_template_file, tmp_path, monkeypatch,
                                                                 capsys):
    from bendit.cli import main

    monkeypatch.setenv("BENDIT_CACHE_DIR", str(tmp_path))
    path = user_template_file(constraints=[{"expr": "-1", "message": "never"}])
    real = database.load_database
    monkeypatch.setattr(database, "load_database", lambda material, machine, **k: real(
        material, machine, progress=k["progress"], generic_levels=(3, 3, 3), max_per_template=1,
        templates=["T0", "UX"]))
    assert main(["templates", "build", "--quiet", "--templates", str(path)]) == 0
    err = capsys.readouterr().err
    assert "template UX: no shape in its box passes its checks" in err and "T0" not in err


def test_build_refuses_a_template_defined_in_two_files(user_template_file, tmp_path, monkeypatch, capsys):
    from bendit.cli import main

    monkeypatch.setenv("BENDIT_CACHE_DIR", str(tmp_path / "cache"))
    first = user_template_file()
    second = tmp_path / "again.json"
    second.write_text(first.read_text())
    assert main(["templates", "build", "--quiet", "--templates", str(first), "--templates", str(second)]) == 2
    assert f"template UX is also defined in {first}" in capsys.readouterr().err
    assert not any((tmp_path / "cache").glob("*.bdb"))


def test_a_database_of_templates_none_of_whose_shapes_passes_is_refused_by_name(user_template_file):
    from bendit.templates import load_user_templates

    load_user_templates(user_template_file(constraints=[{"expr": "-1", "message": "never"}]), replace=True)
    with pytest.raises(TemplateError, match="no shape of UX passes its checks"):
        database.build_database(MATERIAL, MACHINE, generic_levels=(2, 2, 3), max_per_template=2,
                                templates=["UX"])


@pytest.mark.parametrize("radius", ["0.001", "0", "-1", "nan", "25", "half"])
def test_cli_refuses_a_radius_no_bender_takes_and_names_the_unit(radius, tmp_path, monkeypatch, capsys):
    from bendit.cli import main

    monkeypatch.setenv("BENDIT_CACHE_DIR", str(tmp_path))
    for action in ("build", "info"):
        with pytest.raises(SystemExit) as exit_:
            main(["templates", action, "--radius", radius])
        assert exit_.value.code == 2
        err = capsys.readouterr().err
        assert "--radius" in err and "mm" in err
    assert list(tmp_path.iterdir()) == []  # nothing was built


def test_a_cache_that_cannot_be_written_builds_for_the_run_and_says_why(tmp_path, monkeypatch):
    blocker = tmp_path / "a file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("BENDIT_CACHE_DIR", str(blocker / "cache"))
    db = database.load_database(MATERIAL, MACHINE, **SMALL)  # had raised NotADirectoryError after the build
    assert db.path is None and "is a file, not a directory" in db.cache_problem
    assert db.num_generic == 27


def test_build_refuses_an_uncachable_database_before_building(tmp_path, monkeypatch, capsys):
    from bendit.cli import main

    blocker = tmp_path / "a file"
    blocker.write_text("")
    monkeypatch.setenv("BENDIT_CACHE_DIR", str(blocker))
    monkeypatch.setattr(database, "build_database", lambda *a, **k: pytest.fail("built before refusing"))
    assert main(["templates", "build", "--radius", "0.5", "--quiet"]) == 1
    assert "cannot cache the database" in capsys.readouterr().err


def test_info_on_a_directory_where_the_file_should_be_is_one_line(tmp_path, monkeypatch, capsys):
    from bendit.cli import main
    from bendit.commands.templates import settings_for

    monkeypatch.setenv("BENDIT_CACHE_DIR", str(tmp_path))
    database.database_path(*settings_for(0.5)).mkdir()
    assert main(["templates", "info", "--radius", "0.5"]) == 1
    assert capsys.readouterr().err.count("\n") == 1


def test_a_built_in_whose_box_this_machine_empties_is_left_out(tmp_path):
    # T5's straight s is bounded by 0.45 l: d_min = 10 mm on l = 20 mm empties it. The build had
    # raised, and `design` of a valid spec had ended with exit 2 after its first stages.
    machine = {**MACHINE, "d_min": 0.010}
    with pytest.raises(TemplateError, match="T5: parameter s: lower 0.01 > upper 0.009"):
        database.get_template("T5").bounds(machine)
    small = {**SMALL, "templates": ["T4", "T5", "T6"]}
    db = database.load_database(MATERIAL, machine, path=tmp_path / "db.bdb", **small)
    counts = db.counts_by_type()
    assert "T5" not in counts and counts.get("T6")

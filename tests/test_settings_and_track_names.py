"""App settings never stop the app (a bad value: one line in the HUD, the default used), and track names: a
shipped track's name always means the shipped track, ``./name`` is a file, a path holding the list separator
can be given."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from coil_lab.tracks import TrackError, load_track, resolve_tracks
from coil_lab.ui import settings

BAD_SCALES = ["big", [2], {"x": 1}, None, True, -1, 0, 100, 1e308]


@pytest.fixture(autouse=True)
def _settings_in_tmp(tmp_path, monkeypatch):
    monkeypatch.setenv("COIL_LAB_CONFIG_DIR", str(tmp_path / "config"))
    (tmp_path / "config").mkdir()
    settings.take_problems()


def _write(tmp_path, text: str) -> Path:
    path = tmp_path / "config" / "settings.json"
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("value", BAD_SCALES, ids=[repr(v) for v in BAD_SCALES])
def test_a_bad_ui_scale_is_left_out_and_said_in_one_line(value, tmp_path):
    path = _write(tmp_path, json.dumps({"app": {"ui_scale": value, "other": 1}}))
    assert settings.load("app") == {"other": 1}  # the program's default applies
    problems = settings.take_problems()
    assert len(problems) == 1 and "\n" not in problems[0]
    assert problems[0].startswith(f"{path}: app.ui_scale = ") and problems[0].endswith(
        "is not a number from 0.6 to 2.5; the default 1 is used")
    assert settings.take_problems() == []  # each said once


def test_nan_and_garbage_files_and_sections_give_the_defaults_with_a_line(tmp_path):
    _write(tmp_path, '{"app": {"ui_scale": NaN}}')
    assert settings.load("app") == {} and "app.ui_scale = nan" in settings.take_problems()[0]
    _write(tmp_path, "{ not json")
    assert settings.load("app") == {} and "cannot read it" in settings.take_problems()[0]
    _write(tmp_path, '{"app": [1]}')
    assert settings.load("app") == {} and "app: not an object of settings" in settings.take_problems()[0]
    assert settings.save("app", {"ui_scale": 1.2}) and settings.load("app") == {"ui_scale": 1.2}
    _write(tmp_path, "[1, 2]")
    assert settings.load("app") == {} and "not an object of sections" in settings.take_problems()[0]
    assert settings.load("app") == {} and settings.take_problems()  # still said (once per load)
    (tmp_path / "config" / "settings.json").unlink()
    assert settings.load("app") == {} and settings.take_problems() == []  # no file: nothing to say


def test_a_good_value_is_kept():
    settings.save("app", {"ui_scale": 1.5})
    assert settings.load("app") == {"ui_scale": 1.5} and settings.take_problems() == []


@pytest.mark.parametrize("value", ['"big"', "[2]"])
def test_the_app_opens_with_a_bad_ui_scale_and_says_so_in_its_hud(value, tmp_path):
    from tests.helpers.app_window import frames, make

    _write(tmp_path, json.dumps({"app": {"ui_scale": json.loads(value)}}))
    app = make(remember=True)
    frames(app, 2)
    assert app.ui_factor == 1.0
    said = [t[0] for t in app.toasts if "ui_scale" in t[0]]
    assert len(said) == 1 and "the default 1 is used" in said[0] and "\n" not in said[0]


def test_the_editor_reads_the_same_checked_setting(tmp_path):
    from track_editor.app import editor_scale

    _write(tmp_path, '{"app": {"ui_scale": "big"}}')
    assert editor_scale((1280, 720)) == editor_scale((1280, 720), 1.0)


# ---------------------------------------------------------------------------- track names
def test_a_shipped_name_means_the_shipped_track_whatever_the_working_folder_holds(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "lagoon").mkdir()  # a folder named like a shipped track
    (tmp_path / "harbour").write_text("not a track")  # a file named like one
    assert load_track("lagoon").name == "lagoon"
    assert load_track("harbour").name == "harbour"
    assert [t.name for t in resolve_tracks("lagoon,harbour")] == ["lagoon", "harbour"]
    with pytest.raises(TrackError, match="not valid JSON"):  # a path is a path: ./harbour is the file
        load_track("./harbour")
    with pytest.raises(TrackError, match="is a directory"):
        load_track("./lagoon")


def test_a_path_holding_the_list_separator_can_be_given(tmp_path, monkeypatch):
    from coil_lab.tracks import tracks_dir

    monkeypatch.chdir(tmp_path)
    odd = tmp_path / "my,track.json"
    odd.write_text((tracks_dir() / "lagoon.json").read_text())
    assert [t.name for t in resolve_tracks(str(odd))] == ["lagoon"]  # the whole spec is a file: that file
    assert [t.name for t in resolve_tracks("my,track.json")] == ["lagoon"]
    assert [t.name for t in resolve_tracks('"my,track.json",delta')] == ["lagoon", "delta"]  # quoted in a list
    assert [t.name for t in resolve_tracks('delta, "my,track.json"')] == ["delta", "lagoon"]
    with pytest.raises(TrackError, match="no such track"):  # unquoted in a list: two items, as documented
        resolve_tracks("my,track.json,delta")
    with pytest.raises(TrackError, match="double quotes"):
        resolve_tracks('"my,track.json,delta')


def test_the_command_line_takes_the_same_specs(tmp_path, monkeypatch, capsys):
    from coil_lab.cli import main
    from coil_lab.tracks import tracks_dir

    monkeypatch.chdir(tmp_path)
    (tmp_path / "lagoon").mkdir()
    (tmp_path / "a,b.json").write_text((tracks_dir() / "delta.json").read_text())
    assert main(["tracks", "show", "lagoon"]) == 0 and "lagoon" in capsys.readouterr().out
    assert main(["demo", "--track", '"a,b.json",lagoon', "--laps", "1"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split()[0] for line in out] == ["delta", "lagoon"]
    assert os.getcwd() == str(tmp_path)

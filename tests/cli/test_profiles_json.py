"""`graspctl profiles list/show/validate --json`: one document on stdout, nothing else there."""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from graspctl.cli import app

runner = CliRunner()

BROKEN_OBJECT = "schema_version: 1\nname: x\nlabel: y\nshape: {kind: cone}\n"


@pytest.fixture(autouse=True)
def _shipped_profiles_only() -> Iterator[None]:
    # --profiles sets process-wide search folders (one command per process in real use); a
    # CliRunner test that passes it must not leak them into the next test.
    from graspctl.profiles import set_profile_dirs

    set_profile_dirs([])
    yield
    set_profile_dirs([])


def _user_dir(tmp_path: Path) -> Path:
    """A --profiles folder with one valid object (a copy of a shipped one) and one broken."""
    objects = tmp_path / "objects"
    objects.mkdir(parents=True)
    shown = runner.invoke(app, ["profiles", "show", "bottle", "--json"])
    data = json.loads(shown.stdout)
    data["name"] = "my_bottle"
    (objects / "my_bottle.yaml").write_text(yaml.safe_dump(data, sort_keys=False))
    (objects / "cone.yaml").write_text(BROKEN_OBJECT)
    return tmp_path


def test_list_json(tmp_path: Path) -> None:
    mine = _user_dir(tmp_path)
    r = runner.invoke(app, ["--profiles", str(mine), "profiles", "list", "--json"])
    assert r.exit_code == 0, r.output
    doc = json.loads(r.stdout)
    assert doc["dirs"][0]["path"] == str(mine)
    by_name = {(p["kind"], p["name"]): p for p in doc["profiles"]}
    assert by_name[("rig", "sim")]["valid"] is True and by_name[("rig", "sim")]["description"]
    assert by_name[("object", "my_bottle")]["valid"] is True
    cone = by_name[("object", "cone")]
    assert cone["valid"] is False and cone["path"] == str(mine / "objects" / "cone.yaml")
    assert any("shape.kind" in e for e in cone["errors"])
    assert "1 profile(s) invalid" in r.stderr


def test_show_json_is_the_profile_as_loaded() -> None:
    as_json = runner.invoke(app, ["profiles", "show", "sim", "--json"])
    as_yaml = runner.invoke(app, ["profiles", "show", "sim"])
    assert as_json.exit_code == 0 and as_yaml.exit_code == 0
    assert json.loads(as_json.stdout) == yaml.safe_load(as_yaml.stdout)
    assert json.loads(as_json.stdout)["backend"] == "sim"


def test_validate_json_ok_and_problems(tmp_path: Path) -> None:
    mine = _user_dir(tmp_path)
    good, bad = mine / "objects" / "my_bottle.yaml", mine / "objects" / "cone.yaml"
    r = runner.invoke(app, ["profiles", "validate", str(good), str(bad), "--json"])
    assert r.exit_code == 2  # a problem still fails the command
    doc = json.loads(r.stdout)
    assert doc["ok"] is False
    assert doc["files"][0] == {"path": str(good), "ok": True, "kind": "object"}
    assert doc["files"][1]["ok"] is False and len(doc["files"][1]["errors"]) == 5
    assert r.stderr.count("error:") == 5  # the one-line problems also go to stderr
    ok = runner.invoke(app, ["profiles", "validate", "--json"])
    assert ok.exit_code == 0 and json.loads(ok.stdout)["ok"] is True


def test_json_usage_errors_exit_2() -> None:
    r = runner.invoke(app, ["profiles", "show", "sim", "--kind", "tool", "--json"])
    assert r.exit_code == 2 and r.stdout == "" and "--kind" in r.stderr
    r = runner.invoke(app, ["profiles", "list", "--json", "--bogus"])
    assert r.exit_code == 2 and r.stdout == ""

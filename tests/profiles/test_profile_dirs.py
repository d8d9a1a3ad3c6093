"""Where profiles are found: --profiles DIR, then $GRASPCTL_PROFILES, then the shipped ones."""

from __future__ import annotations

import os
from collections.abc import Iterator
from pathlib import Path

import pytest
import yaml
from typer.testing import CliRunner

from graspctl.cli import app
from graspctl.errors import ProfileError
from graspctl.profiles import (
    ENV_VAR,
    PROFILES_DIR,
    find_profiles,
    list_profiles,
    load_object,
    load_rig,
    profile_dirs,
    profile_to_data,
    set_profile_dirs,
)


@pytest.fixture(autouse=True)
def _clean(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    monkeypatch.delenv(ENV_VAR, raising=False)
    set_profile_dirs([])
    yield
    set_profile_dirs([])


def _user_dir(root: Path, mass: float, name: str = "bottle") -> Path:
    data = profile_to_data(load_object("bottle"))
    data["mass_kg"] = mass
    data["name"] = name
    (root / "objects").mkdir(parents=True, exist_ok=True)
    (root / "objects" / f"{name}.yaml").write_text(yaml.safe_dump(data))
    return root


def test_shipped_only_by_default() -> None:
    assert [(d.path, d.origin) for d in profile_dirs()] == [(PROFILES_DIR, "shipped")]


def test_option_then_env_then_shipped(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    opt = _user_dir(tmp_path / "opt", 0.31)
    env = _user_dir(tmp_path / "env", 0.32)
    _user_dir(env, 0.5, name="mug")
    monkeypatch.setenv(ENV_VAR, str(env))
    assert load_object("bottle").mass_kg == 0.32
    assert load_object("mug").mass_kg == 0.5
    set_profile_dirs([opt])
    assert load_object("bottle").mass_kg == 0.31
    assert [d.origin for d in profile_dirs()] == ["--profiles", f"${ENV_VAR}", "shipped"]
    found = {f.name: f.origin for f in find_profiles("objects")}
    assert found["bottle"] == "--profiles" and found["mug"] == f"${ENV_VAR}"
    assert found["apple"] == "shipped"
    assert "mug" in list_profiles("objects")
    assert load_rig("sim").name == "sim"  # a user folder without rigs/ is fine


def test_env_var_holds_several_folders(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    a = _user_dir(tmp_path / "a", 0.33, name="cup")
    b = _user_dir(tmp_path / "b", 0.34, name="jar")
    monkeypatch.setenv(ENV_VAR, f"{a}{os.pathsep}{b}{os.pathsep}")
    assert load_object("cup").mass_kg == 0.33 and load_object("jar").mass_kg == 0.34


def test_a_folder_that_is_not_there_is_one_line(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    with pytest.raises(ProfileError, match="--profiles: not a folder"):
        set_profile_dirs([tmp_path / "nope"])
    monkeypatch.setenv(ENV_VAR, str(tmp_path / "gone"))
    with pytest.raises(ProfileError, match=rf"\${ENV_VAR}: .*gone' is not a folder"):
        load_object("bottle")


def test_unknown_name_lists_where_it_looked(tmp_path: Path) -> None:
    set_profile_dirs([_user_dir(tmp_path, 0.4, name="mug")])
    with pytest.raises(ProfileError) as e:
        load_object("teapot")
    msg = str(e.value)
    assert f"no object profile 'teapot' in {tmp_path / 'objects'}, " in msg
    assert "known: apple, bottle" in msg and "mug" in msg


runner = CliRunner()


def test_cli_list_and_validate_see_user_profiles(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    user = _user_dir(tmp_path / "mine", 0.35, name="mug")
    (user / "objects" / "broken.yaml").write_text("name: [\n")
    monkeypatch.setenv(ENV_VAR, str(user))
    r = runner.invoke(app, ["profiles", "list"], env={"COLUMNS": "200"})
    assert r.exit_code == 0, r.output
    assert "mug" in r.output and f"${ENV_VAR}" in r.output and "invalid" in r.output
    r = runner.invoke(app, ["profiles", "validate"])
    assert r.exit_code == 2
    assert r.output.count("ok: ") == 13
    errors = [ln for ln in r.output.splitlines() if ln.startswith("error: ")]
    assert len(errors) == 1 and "broken.yaml: not valid YAML" in errors[0]

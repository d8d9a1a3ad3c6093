"""The wheel carries the profiles (issue 9: an installed wheel listed none and could not grasp).

The wheel is built from a copy of the source (so no build/ folder is left in the checkout) with
the environment's own setuptools, then unpacked with ``pip install --target`` into a folder that
is put first on PYTHONPATH, and graspctl runs from an empty folder.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
RIGS = {"sim", "shadow"}
OBJECTS = {"bottle", "wine_glass", "tuna_can", "football", "softball",
           "jello_box", "electronics_box", "apple", "tomato", "soft_toy"}  # fmt: skip


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    try:
        import wheel as _  # noqa: F401  (setuptools < 70.1 builds wheels with it)
    except ImportError:
        if os.environ.get("CI") == "true":
            raise
        pytest.skip("the 'wheel' package is not installed (pip install -e '.[dev]')")
    src = tmp_path_factory.mktemp("src")
    for name in ("graspctl", "profiles"):
        shutil.copytree(REPO / name, src / name, ignore=shutil.ignore_patterns("__pycache__"))
    for name in ("pyproject.toml", "setup.py", "README.md"):
        shutil.copy2(REPO / name, src / name)
    out = tmp_path_factory.mktemp("dist")
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", "--no-build-isolation",
         "--no-index", "-w", str(out), str(src)],
        check=True, capture_output=True, timeout=300,
    )  # fmt: skip
    (built,) = out.glob("graspctl-*.whl")
    return built


def test_wheel_holds_both_rigs_and_the_ten_objects(wheel: Path) -> None:
    names = zipfile.ZipFile(wheel).namelist()
    yaml_files = {n for n in names if n.startswith("graspctl/_profiles/")}
    assert {n.rsplit("/", 1)[1][:-5] for n in yaml_files if "/rigs/" in n} == RIGS
    assert {n.rsplit("/", 1)[1][:-5] for n in yaml_files if "/objects/" in n} == OBJECTS
    assert all(n.endswith(".yaml") for n in yaml_files)
    assert "graspctl/control/params.py" in names
    assert not any(n.startswith(("profiles/", "tests/")) for n in names)


def _installed(wheel: Path, tmp_path: Path) -> tuple[Path, dict[str, str]]:
    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "-q", "--no-deps", "--no-index",
         "--target", str(target), str(wheel)],
        check=True, capture_output=True, timeout=300,
    )  # fmt: skip
    empty = tmp_path / "empty"
    empty.mkdir()
    env = {**os.environ, "PYTHONPATH": str(target), "COLUMNS": "200"}
    env.pop("GRASPCTL_PROFILES", None)
    return empty, env


def test_installed_wheel_lists_profiles_from_an_empty_folder(wheel: Path, tmp_path: Path) -> None:
    empty, env = _installed(wheel, tmp_path)
    code = "import graspctl.profiles as p; print(p.__file__); print(p.PROFILES_DIR)"
    where = subprocess.run(
        [sys.executable, "-c", code], cwd=empty, env=env, capture_output=True, text=True,
        check=True, timeout=60,
    ).stdout.split()  # fmt: skip
    assert where[0].startswith(str(tmp_path / "site")), where  # the wheel's copy, not the repo's
    assert where[1] == str(tmp_path / "site" / "graspctl" / "_profiles")
    res = subprocess.run(
        [sys.executable, "-m", "graspctl", "profiles", "list"], cwd=empty, env=env,
        capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr
    rows = {ln.split("│")[2].strip() for ln in res.stdout.splitlines() if ln.count("│") > 3}
    assert rows >= RIGS | OBJECTS
    assert not list(empty.iterdir())  # nothing written to the working folder


@pytest.mark.slow
def test_installed_wheel_grasps_the_bottle(wheel: Path, tmp_path: Path) -> None:
    empty, env = _installed(wheel, tmp_path)
    res = subprocess.run(
        [sys.executable, "-m", "graspctl", "grasp", "--object", "bottle", "--no-log", "-q"],
        cwd=empty, env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert res.returncode == 0, res.stderr[-2000:]

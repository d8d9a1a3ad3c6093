"""The control core is pure (docs/architecture.md): no simulator, display, log, port, clock or YAML.

Two checks: an AST scan of every module's own imports (catches ``time``, ``os`` and friends,
which the interpreter itself may already have loaded), and a fresh interpreter importing every
module, which must not pull in mujoco, rich, mcap, serial or PyYAML, even indirectly (the core's
parameter types are its own, in ``control/params.py``; reading profiles is ``graspctl.profiles``').
"""

from __future__ import annotations

import ast
import json
import pkgutil
import subprocess
import sys
from pathlib import Path

import graspctl.control

CONTROL_DIR = Path(graspctl.control.__file__).parent
HEAVY = ("mujoco", "rich", "mcap", "serial", "yaml")
"""Never loaded, not even indirectly."""
DIRECT = (
    *HEAVY,
    "time",
    "datetime",
    "os",
    "io",
    "logging",
    "random",
    "pathlib",
    "socket",
    "subprocess",
    "threading",
    "asyncio",
    "graspctl.rig",
    "graspctl.recording",
    "graspctl.cli",
    "graspctl.trial",
    "graspctl.profiles",
    "graspctl.yamlfile",
    "graspctl.regular_file",
)
"""Never imported by a control module itself (clock, files, randomness, I/O layers)."""


def _modules() -> list[str]:
    names = [m.name for m in pkgutil.iter_modules([str(CONTROL_DIR)])]
    assert {"tare", "easing", "coupling", "slip", "grasp", "params"} <= set(names)
    return [f"graspctl.control.{n}" for n in sorted(names)]


def _imports(path: Path) -> set[str]:
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            out.add(node.module)
        elif isinstance(node, ast.Call) and getattr(node.func, "id", None) == "__import__":
            out.add("__import__")
    return out


def test_no_forbidden_direct_imports() -> None:
    files = sorted(CONTROL_DIR.glob("*.py"))
    assert files
    for f in files:
        for name in _imports(f):
            assert name != "__import__", f"{f.name}: dynamic import"
            for bad in DIRECT:
                assert name != bad and not name.startswith(bad + "."), f"{f.name} imports {name}"


def test_no_heavy_module_loaded_in_fresh_interpreter() -> None:
    code = (
        "import importlib, json, sys\n"
        f"for m in {_modules()!r}: importlib.import_module(m)\n"
        "print(json.dumps(sorted(sys.modules)))\n"
    )
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    loaded = json.loads(res.stdout)
    bad = [m for m in loaded if m.split(".")[0] in HEAVY]
    assert not bad, f"control core pulls in {bad}"


def test_fresh_interpreter_check_would_see_yaml() -> None:
    """The check above can fail: a module that does load PyYAML is reported by the same code."""
    code = "import json, sys\nimport graspctl.yamlfile\nprint(json.dumps(sorted(sys.modules)))\n"
    res = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=60
    )
    assert "yaml" in json.loads(res.stdout)

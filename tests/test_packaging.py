"""The package as users get it: a wheel installed (not editable) in a fresh venv imports wbc and its three subpackages.

The wheel is built from a copy of the source tree (so the build leaves nothing behind in it) and installed with
``--no-deps`` into a venv made in a temporary directory; the heavy dependencies are borrowed from the interpreter
running the tests through a ``.pth`` file listing its site-packages directories. Lines of a ``.pth`` file are
appended to sys.path after the venv's own site-packages, so the wheel's ``wbc`` is the one imported (the test
checks that), and the borrowed directories' own ``.pth`` hooks (an editable install of wbc, say) do not run.
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import subprocess
import sys
import venv

import pytest

# the tests share a wheel built and installed into a fresh venv
pytestmark = pytest.mark.slow

ROOT = pathlib.Path(__file__).resolve().parent.parent
#: every layer package of DESIGN.md, each with its __all__
LAYERS = ("wbc.geometry", "wbc.model", "wbc.control", "wbc.moves", "wbc.perception", "wbc.executive", "wbc.trials",
          "wbc.campaign", "wbc.teleop", "wbc.tasks", "wbc.constraints", "wbc.sim")
SOURCES = ("pyproject.toml", "README.md", "wbc", "tasks", "constraints", "sim")

_CHECK = r"""
import json, pathlib, sys
import wbc
import wbc.geometry
import wbc.model
import wbc.control
import wbc.moves
import wbc.perception
import wbc.executive
import wbc.trials
import wbc.campaign
import wbc.teleop
import wbc.tasks
import wbc.constraints
import wbc.sim
MODULES = (wbc, wbc.geometry, wbc.model, wbc.control, wbc.moves, wbc.perception, wbc.executive, wbc.trials,
           wbc.campaign, wbc.teleop, wbc.tasks, wbc.constraints, wbc.sim)
missing = {m.__name__: [n for n in m.__all__ if not hasattr(m, n)] for m in MODULES}
print(json.dumps({
    "files": {m.__name__: m.__file__ for m in MODULES},
    "xml": wbc.sim.MOBILE_WAM_XML,
    "xml_exists": pathlib.Path(wbc.sim.MOBILE_WAM_XML).is_file(),
    "missing": missing,
    "n_all": {m.__name__: len(m.__all__) for m in MODULES},
    "prefix": sys.prefix,
}))
"""


def _borrowed_paths() -> list[str]:
    """The running interpreter's site-packages directories (a wbc installed there comes after the wheel's)."""
    return [p for p in sys.path if "site-packages" in p and pathlib.Path(p).is_dir()]


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wheel")
    src = tmp / "src"
    src.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
    for name in SOURCES:
        path = ROOT / name
        assert path.exists(), f"{name} missing from the source tree"
        if path.is_dir():
            shutil.copytree(path, src / name, ignore=ignore)
        else:
            shutil.copy2(path, src / name)
    dist = tmp / "dist"
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    build = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", "-w", str(dist), str(src)],
                           capture_output=True, text=True, cwd=tmp, env=env, timeout=600)
    assert build.returncode == 0, build.stdout + build.stderr
    wheels = list(dist.glob("wbc-*.whl"))
    assert len(wheels) == 1, wheels

    env_dir = tmp / "venv"
    venv.EnvBuilder(with_pip=False).create(env_dir)
    py = env_dir / ("Scripts/python.exe" if os.name == "nt" else "bin/python")
    install = subprocess.run([sys.executable, "-m", "pip", "--python", str(py), "install", "--no-deps", "-q",
                              str(wheels[0])], capture_output=True, text=True, cwd=tmp, env=env, timeout=600)
    assert install.returncode == 0, install.stdout + install.stderr
    site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                          capture_output=True, text=True, check=True).stdout.strip()
    (pathlib.Path(site) / "zz_borrowed_deps.pth").write_text("\n".join(_borrowed_paths()) + "\n")
    return env_dir, py, env


@pytest.mark.subprocess
def test_wheel_installs_and_imports_all_four_packages(installed, tmp_path):
    env_dir, py, env = installed
    proc = subprocess.run([str(py), "-c", _CHECK], capture_output=True, text=True, cwd=tmp_path, env=env,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr
    info = json.loads(proc.stdout.strip().splitlines()[-1])
    root = env_dir.resolve()
    for name, file in info["files"].items():
        assert pathlib.Path(file).resolve().is_relative_to(root), f"{name} imported from {file}, not the wheel"
    assert info["xml_exists"] and pathlib.Path(info["xml"]).resolve().is_relative_to(root)
    assert info["missing"] == {name: [] for name in ("wbc", *LAYERS)}
    assert info["n_all"]["wbc"] > 5


@pytest.mark.subprocess
def test_console_script_is_installed(installed, tmp_path):
    env_dir, _, env = installed
    script = env_dir / ("Scripts/wbc.exe" if os.name == "nt" else "bin/wbc")
    assert script.exists()
    proc = subprocess.run([str(script), "--help"], capture_output=True, text=True, cwd=tmp_path, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert "demo" in proc.stdout


def test_every_name_in_all_exists_in_the_source_tree():
    import wbc.constraints
    import wbc.sim
    import wbc.tasks

    import wbc
    import wbc.moves

    for module in (wbc, wbc.moves, wbc.tasks, wbc.constraints, wbc.sim):
        assert len(set(module.__all__)) == len(module.__all__), f"{module.__name__}.__all__ has duplicates"
        for name in module.__all__:
            assert hasattr(module, name), f"{module.__name__}.__all__ names missing {name!r}"

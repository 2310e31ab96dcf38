"""The workspace builds with colcon and every executable resolves as `ros2 run` would.

There is no `ros2` command here, so the test does what `ros2 run PKG EXE`
does: find the package prefix in the ament index (ament_index_python, over
the AMENT_PREFIX_PATH that `source install/setup.bash` sets), then look for
an executable file `lib/PKG/EXE` under it.
"""

from __future__ import annotations

import ast
import json
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src"
PACKAGES = sorted(p.name for p in SRC.iterdir() if (p / "package.xml").is_file())
COLCON = Path(sys.executable).with_name("colcon")

pytestmark = pytest.mark.slow


def declared_executables(package: str) -> list[str]:
    """console_scripts names declared in a package's setup.py (parsed, not executed)."""
    tree = ast.parse((SRC / package / "setup.py").read_text(encoding="utf-8"))
    names: list[str] = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values, strict=True):
                if isinstance(key, ast.Constant) and key.value == "console_scripts":
                    assert isinstance(value, ast.List)
                    for item in value.elts:
                        assert isinstance(item, ast.Constant)
                        names.append(str(item.value).split("=")[0].strip())
    return names


def test_expected_layout() -> None:
    for name in ("eh_controller", "eh_plant_sim", "eh_reference", "eh_msgs_py"):
        assert name in PACKAGES
    assert (ROOT / "bags").is_dir()
    meta = json.loads((ROOT / "colcon.meta").read_text(encoding="utf-8"))
    assert set(meta["names"]) == set(PACKAGES), "colcon.meta must configure every package"


@pytest.mark.parametrize("package", PACKAGES)
def test_package_manifest_is_format_3_ament_python(package: str) -> None:
    root = ET.parse(SRC / package / "package.xml").getroot()
    assert root.tag == "package"
    assert root.get("format") == "3"
    assert root.findtext("name") == package
    assert root.findtext("export/build_type") == "ament_python"
    assert (SRC / package / "resource" / package).is_file()
    cfg = (SRC / package / "setup.cfg").read_text(encoding="utf-8")
    assert f"install_scripts=$base/lib/{package}" in cfg


@pytest.fixture(scope="module", params=["copy", "symlink"])
def built_workspace(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A colcon build of src/ into a temporary folder (plain and --symlink-install)."""
    base = tmp_path_factory.mktemp(f"colcon_{request.param}")
    # colcon writes build/ and log/ next to --base-paths' parents unless told
    # otherwise; a copy of src keeps the checkout clean.
    shutil.copytree(SRC, base / "src", ignore=shutil.ignore_patterns("*.egg-info", "__pycache__"))
    cmd = [
        str(COLCON),
        "--log-base",
        str(base / "log"),
        "build",
        "--base-paths",
        str(base / "src"),
        "--build-base",
        str(base / "build"),
        "--install-base",
        str(base / "install"),
    ]
    if request.param == "symlink":
        cmd.append("--symlink-install")
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    proc = subprocess.run(cmd, cwd=base, env=env, capture_output=True, text=True, timeout=600, check=False)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-3000:]
    return base / "install"


def _in_sourced_workspace(install: Path, code: str) -> subprocess.CompletedProcess[str]:
    """Run Python code after `source install/setup.bash`, as a user's shell would."""
    venv_bin = Path(sys.executable).parent
    script = (
        f'export PATH="{venv_bin}:$PATH"; source "{install}/setup.bash"; '
        f'exec python - <<"PYEOF"\n{code}\nPYEOF\n'
    )
    env = {k: v for k, v in os.environ.items() if k not in ("AMENT_PREFIX_PATH", "COLCON_PREFIX_PATH")}
    return subprocess.run(
        ["bash", "-c", script], env=env, capture_output=True, text=True, timeout=120, check=False
    )


def test_every_executable_resolves_like_ros2_run(built_workspace: Path) -> None:
    expected = {pkg: declared_executables(pkg) for pkg in PACKAGES}
    code = f"""
import json, os
from ament_index_python.packages import get_package_prefix, get_package_share_directory
expected = {json.dumps(expected)}
found = {{}}
for pkg, exes in expected.items():
    prefix = get_package_prefix(pkg)
    share = get_package_share_directory(pkg)
    assert os.path.isfile(os.path.join(share, "package.xml")), share
    for exe in exes:
        path = os.path.join(prefix, "lib", pkg, exe)
        assert os.path.isfile(path) and os.access(path, os.X_OK), path
        found[pkg + "/" + exe] = path
print(json.dumps(found))
"""
    proc = _in_sourced_workspace(built_workspace, code)
    assert proc.returncode == 0, proc.stderr[-3000:]
    found = json.loads(proc.stdout.strip().splitlines()[-1])
    assert len(found) == sum(len(v) for v in expected.values())
    assert all(Path(p).is_relative_to(built_workspace) for p in found.values())


def test_config_files_installed_under_share(built_workspace: Path) -> None:
    for pkg in PACKAGES:
        for source in (SRC / pkg / "config").glob("*.yaml"):
            assert (built_workspace / pkg / "share" / pkg / "config" / source.name).is_file(), source


def test_resolved_executable_runs_help(built_workspace: Path) -> None:
    code = """
import os, subprocess, sys
from ament_index_python.packages import get_package_prefix
exe = os.path.join(get_package_prefix("eh_bringup"), "lib", "eh_bringup", "eh-sim")
proc = subprocess.run([exe, "--help"], capture_output=True, text=True, timeout=60)
sys.stdout.write(proc.stdout)
sys.exit(proc.returncode)
"""
    proc = _in_sourced_workspace(built_workspace, code)
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "usage:" in proc.stdout
    assert "--csv" in proc.stdout

"""A normal install: build the wheel, install it into a fresh environment outside the checkout, use it.

The wheel must carry everything a build needs (``codegen/_src``: ``CMakeLists.txt`` and
the C core; the Jinja2 templates) and the built-in extension; builds of a user model go
to the per-user build folder (here ``CODEGEN_BUILD_DIR`` in ``tmp_path``), never into
site-packages.  The wheel is built with ``pip wheel --no-build-isolation`` in the
persistent scikit-build-core tree ``build/{wheel_tag}`` (filled by the editable install),
so it compiles only what changed.

The environment: ``python -m venv --system-site-packages`` would also run the editable
install's ``.pth`` hook of this interpreter, which maps ``codegen`` back to the checkout;
so the venv is made without system packages and a ``.pth`` file naming the system
``site-packages`` folder puts NumPy, SymPy, CasADi ... on its path (a folder named in a
``.pth`` file is added to ``sys.path``; the ``.pth`` files inside it are not run).  No
downloads: ``pip install --no-deps --no-index``.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import sysconfig
import textwrap
from pathlib import Path

import pytest

from codegen.build.compile import build_lock

REPO = Path(__file__).resolve().parents[1]

MODEL = textwrap.dedent('''
    from codegen.model import DDEModel, Param, delayed_symbol, param_symbol, state_symbol

    y = state_symbol("y")
    MODEL = DDEModel("pk_install", states=["y"], params=[Param("a", 1.5), Param("T", 1.0)],
                     delays=["T"], rhs=[-param_symbol("a") * delayed_symbol("y", "T") * (1 + y)])
''')


def _run(cmd: list[str], cwd: Path, env: dict, timeout: float = 300) -> subprocess.CompletedProcess:
    r = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert r.returncode == 0, f"{' '.join(map(str, cmd))}\n{r.stdout[-3000:]}\n{r.stderr[-5000:]}"
    return r


def _files(folder: Path) -> set[str]:
    return {p.relative_to(folder).as_posix() for p in folder.rglob("*")
            if p.is_file() and "__pycache__" not in p.parts}


@pytest.mark.skipif(shutil.which("cmake") is None, reason="cmake is needed to build the wheel")
def test_wheel_installs_outside_the_checkout_and_builds_a_user_model(tmp_path):
    env = {k: v for k, v in os.environ.items()
           if k not in ("CODEGEN_LIB_DIR", "CODEGEN_BUILD_DIR", "PYTHONPATH", "PYTHONHOME")}
    wheels = tmp_path / "wheels"
    # one wheel build at a time in the shared persistent tree build/{wheel_tag}
    with build_lock(REPO / "build", ".wheel.lock"):
        _run([sys.executable, "-m", "pip", "wheel", ".", "--no-deps", "--no-build-isolation", "-q",
              "-w", str(wheels)], cwd=REPO, env=env, timeout=600)
    (wheel,) = wheels.glob("codegen-*.whl")
    import zipfile

    names = set(zipfile.ZipFile(wheel).namelist())
    ext = sysconfig.get_config_var("EXT_SUFFIX")
    for need in ("codegen/_src/CMakeLists.txt", "codegen/_src/csrc/dde_solver.c",
                 "codegen/_src/csrc/dde_kernel.h", "codegen/emit/templates/model.c.j2", f"codegen/_dde{ext}"):
        assert need in names, f"{need} is not in the wheel"
    assert not [n for n in names if n.startswith("codegen/_lib/")], "the checkout's own builds were packed"

    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", str(venv)], cwd=tmp_path, env=env)
    py = venv / "bin" / "python"
    site = Path(_run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                     cwd=tmp_path, env=env).stdout.strip())
    (site / "_system_site.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    _run([str(py), "-m", "pip", "install", "-q", "--no-deps", "--no-index", str(wheel)], cwd=tmp_path,
         env=env)

    work = tmp_path / "empty"
    work.mkdir()
    (work / "pk_install.py").write_text(MODEL)
    env["CODEGEN_BUILD_DIR"] = str(tmp_path / "cache")
    where = _run([str(py), "-c", "import codegen; print(codegen.__file__)"], cwd=work, env=env).stdout.strip()
    assert Path(where).is_relative_to(site), f"the venv imports codegen from {where}, not its own install"
    installed = _files(site / "codegen")

    b = _run([str(py), "-m", "codegen", "build", "--model", "pk_install.py"], cwd=work, env=env)
    assert "compiling _dde_pk_install" in b.stderr and "(new module)" in b.stderr, b.stderr
    assert list((tmp_path / "cache").glob(f"_dde_pk_install{ext}"))
    h = _run([str(py), "-m", "codegen", "hopf", "--model", "pk_install.py", "--vary", "a",
              "--range", "0.5", "3", "--json"], cwd=work, env=env)
    points = json.loads(h.stdout)["hopf_points"]
    # y' = -a y(t-1): roots i w with w = a, cos w = 0, the first at a = pi/2 (closed form)
    assert [p["value"] for p in points] == pytest.approx([math.pi / 2], rel=1e-10)
    again = _run([str(py), "-m", "codegen", "build"], cwd=work, env=env)
    assert again.stdout.startswith("up to date: the installed package's extension"), again.stdout
    assert _files(site / "codegen") == installed, "a build wrote into site-packages"


def test_sdist_carries_the_sources_of_a_build(tmp_path):
    """The sdist holds what a wheel build from it compiles: CMakeLists.txt, csrc/, generated/, templates."""
    pytest.importorskip("scikit_build_core")
    code = f"from scikit_build_core.build import build_sdist; print(build_sdist({str(tmp_path)!r}))"
    name = _run([sys.executable, "-c", code], cwd=REPO, env=dict(os.environ)).stdout.strip().splitlines()[-1]
    import tarfile

    with tarfile.open(tmp_path / name) as tar:
        names = {n.split("/", 1)[1] for n in tar.getnames() if "/" in n}
    for need in ("CMakeLists.txt", "pyproject.toml", "csrc/dde_solver.c", "generated/registry.c",
                 "codegen/emit/templates/model.c.j2", "codegen/build/compile.py"):
        assert need in names, f"{need} is not in the sdist"
    assert not [n for n in names if n.startswith(("codegen/_lib/", "build/"))]

"""The documentation is executed: every Python block and every ``python -m codegen`` command it shows.

Each document (``README.md``, ``docs/*.rst``, ``docs/*.md``) is run as a reader
would run it, top to bottom, in a fresh folder of its own under ``tmp_path``:

- Python blocks (```` ```python ```` in Markdown, ``.. code-block:: python`` in
  reST) run in order in **one shared namespace**, like one interactive session
  that follows the document; a name defined in one block may be used in a
  later one, never in an earlier one.
- A Python block whose first line is ``# file: NAME`` is a file the reader
  saves: it is written to ``NAME`` in the folder, not executed.
- Commands (lines of ``bash``/``console``/``shell`` blocks; ``\\`` continues a
  line, ``&&`` separates commands) that start with ``python -m codegen`` run in
  the same folder, at their place in the document, with the interpreter of
  the test run.  Every other command (``pip``, ``pytest``) is not run.  Each
  command is a process of its own, forked from one that imported the package's
  command line before any step of the document ran (a fresh interpreter's
  state after ``import codegen.cli``, its seconds of imports paid once per
  document), and runs ``codegen/__main__.py`` as ``python -m codegen`` does.
- Output folders are redirected into ``tmp_path``: ``CODEGEN_LIB_DIR`` points
  at a folder of the document's own, and ``build --model`` is given
  ``--out``/``--build-dir`` there, so no run writes into the source tree.

The two quick-start commands of the README (``python -m codegen build`` and
``python -m codegen reproduce --quick``) are skipped here: they are what CI runs
on every submission, and the test checks that they are still in the README as
written.  The tutorial's executed blocks (``.. codegen-run::``) are run by the
Sphinx build (``test_sphinx_site_builds_with_warnings_as_errors``).
"""

from __future__ import annotations

import importlib.util
import json
import os
import re
import subprocess
import sys
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
DOCS = REPO / "docs"

#: run by CI itself (the quick start); the test checks that they stay in the README as written
QUICK_START = ("python -m codegen build", "python -m codegen reproduce --quick")
QUICK_START_LINE = ("pip install -e '.[test]' && python -m codegen build && "
                    "python -m codegen reproduce --quick")


@dataclass
class Step:
    kind: str          # "python", "file" or "command"
    text: str
    line: int          # 1-based line of the block (or command) in the document
    name: str = ""     # file name for kind "file"


def documents() -> list[Path]:
    docs = sorted(p for p in DOCS.glob("*") if p.suffix in (".rst", ".md")) if DOCS.is_dir() else []
    return [REPO / "README.md", *docs]


_MD_FENCE = re.compile(r"^```(\w*)\s*$")
_RST_BLOCK = re.compile(r"^(\s*)\.\. (?:code-block|code|sourcecode)::\s*(\w+)\s*$")
SHELLS = {"bash", "console", "shell", "sh"}


def _md_blocks(text: str) -> list[tuple[str, str, int]]:
    out, lines, i = [], text.splitlines(), 0
    while i < len(lines):
        m = _MD_FENCE.match(lines[i])
        if m and m.group(1):
            j = i + 1
            while j < len(lines) and not lines[j].startswith("```"):
                j += 1
            out.append((m.group(1), "\n".join(lines[i + 1:j]), i + 2))
            i = j + 1
        else:
            i += 1
    return out


def _rst_blocks(text: str) -> list[tuple[str, str, int]]:
    out, lines, i = [], text.splitlines(), 0
    while i < len(lines):
        m = _RST_BLOCK.match(lines[i])
        if not m:
            i += 1
            continue
        indent = len(m.group(1))
        j = i + 1
        while j < len(lines) and re.match(r"^\s+:\w[\w-]*:", lines[j]):   # directive options
            j += 1
        body, start = [], j
        while j < len(lines) and (not lines[j].strip() or len(lines[j]) - len(lines[j].lstrip()) > indent):
            body.append(lines[j])
            j += 1
        while body and not body[-1].strip():
            body.pop()
        first = next((k for k, b in enumerate(body) if b.strip()), 0)
        body = body[first:]
        cut = min((len(b) - len(b.lstrip()) for b in body if b.strip()), default=0)
        out.append((m.group(2), "\n".join(b[cut:] for b in body), start + first + 1))
        i = j
    return out


def _commands(block: str, line: int) -> list[tuple[str, int]]:
    """``python -m codegen ...`` commands of a shell block (continuations joined, ``&&`` split)."""
    out, buf, start = [], "", line
    for k, raw in enumerate(block.splitlines()):
        s = raw.strip()
        if s.startswith("$ "):
            s = s[2:]
        if not buf:
            start = line + k
        if s.endswith("\\"):
            buf += s[:-1].rstrip() + " "
            continue
        full, buf = (buf + s).strip(), ""
        if not full or full.startswith("#"):
            continue
        for part in full.split("&&"):
            part = part.split(" #", 1)[0].strip()
            if part.startswith("python -m codegen"):
                out.append((part, start))
    return out


def steps_of(path: Path) -> list[Step]:
    text = path.read_text()
    blocks = _md_blocks(text) if path.suffix == ".md" else _rst_blocks(text)
    steps: list[Step] = []
    for lang, body, line in blocks:
        if lang == "python":
            first = body.splitlines()[0].strip() if body.strip() else ""
            m = re.match(r"^#\s*file:\s*(\S+)$", first)
            if m:
                steps.append(Step("file", body.split("\n", 1)[1] + "\n", line, m.group(1)))
            else:
                steps.append(Step("python", body, line))
        elif lang in SHELLS:
            steps += [Step("command", c, ln) for c, ln in _commands(body, line)]
    if path.name == "README.md":
        steps = [s for s in steps if not (s.kind == "command" and s.text in QUICK_START)]
    return steps


# The driver runs one document's steps in order in one interpreter (a reader's session).
_DRIVER = r'''
import atexit, json, os, shlex, sys, time, traceback


def serve(requests, replies, commands):
    # the command line imported once, before any step of the document: each command is a fork
    import importlib
    import runpy
    import codegen.cli
    for name in commands:
        importlib.import_module(f"codegen.cli.{name}")
    for line in requests:
        req = json.loads(line)
        pid = os.fork()
        if pid == 0:
            requests.close()
            replies.close()
            for fd, path in ((1, req["out"]), (2, req["err"])):
                f = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
                os.dup2(f, fd)
                os.close(f)
            os.chdir(req["cwd"])              # the reader's folder and environment at this step
            os.environ.clear()
            os.environ.update(req["env"])
            sys.argv = ["-m", *req["args"]]
            # as `python -m codegen`: its SystemExit (or an uncaught exception) ends the process
            runpy.run_module("codegen", run_name="__main__", alter_sys=True)
            sys.exit(0)
        _, status = os.waitpid(pid, 0)
        replies.write(f"{os.waitstatus_to_exitcode(status)}\n")
        replies.flush()
    os._exit(0)


steps = json.load(open(sys.argv[1]))
commands = sorted({shlex.split(st["text"])[3] for st in steps if st["kind"] == "command"})
if commands:
    req_r, req_w = os.pipe()
    rep_r, rep_w = os.pipe()
    sys.stdout.flush()
    sys.stderr.flush()
    server = os.fork()
    if server == 0:
        os.close(req_w)
        os.close(rep_r)
        serve(os.fdopen(req_r), os.fdopen(rep_w, "w"), commands)
    os.close(req_r)
    os.close(rep_w)
    requests, replies = os.fdopen(req_w, "w"), os.fdopen(rep_r)

    @atexit.register
    def stop():
        requests.close()   # the server's loop ends
        os.waitpid(server, 0)


def run_command(argv):
    out, err = os.path.abspath("_cmd.out"), os.path.abspath("_cmd.err")
    requests.write(json.dumps({"args": argv, "out": out, "err": err, "cwd": os.getcwd(),
                               "env": dict(os.environ)}) + "\n")
    requests.flush()
    code = int(replies.readline())
    return code, open(out).read(), open(err).read()


ns = {"__name__": "__main__"}
for st in steps:
    where = f"{st['doc']}:{st['line']}"
    t0 = time.perf_counter()
    if st["kind"] == "file":
        with open(st["name"], "w") as f:
            f.write(st["text"])
        continue
    if st["kind"] == "python":
        try:
            exec(compile(st["text"], where, "exec"), ns)
        except BaseException:
            print(f"FAILED python block at {where}:\n{st['text']}\n", file=sys.stderr)
            traceback.print_exc()
            sys.exit(1)
        print(f"{where} python {time.perf_counter() - t0:.1f} s", flush=True)
        continue
    argv = shlex.split(st["text"])
    assert argv[:3] == ["python", "-m", "codegen"], argv
    if argv[3:4] == ["build"] and "--model" in argv:
        argv += ["--out", os.path.join(st["tmp"], "generated"),
                 "--build-dir", os.path.join(st["tmp"], "cmake")]
    code, out, err = run_command(argv[3:])
    if code != 0:
        print(f"FAILED command at {where} (exit {code}): {st['text']}\n{out[-3000:]}\n"
              f"{err[-5000:]}", file=sys.stderr)
        sys.exit(1)
    print(f"{where} {st['text'][:40]} {time.perf_counter() - t0:.1f} s", flush=True)
print(f"ran {len(steps)} steps")
'''


def run_document(path: Path, folder: Path) -> subprocess.CompletedProcess:
    folder.mkdir(parents=True, exist_ok=True)
    steps = [dict(s.__dict__, doc=path.name, tmp=str(folder / "_tmp")) for s in steps_of(path)]
    (folder / "_steps.json").write_text(json.dumps(steps))
    (folder / "_driver.py").write_text(_DRIVER)
    env = dict(os.environ, CODEGEN_LIB_DIR=str(folder / "_tmp" / "lib"), MPLBACKEND="Agg")
    return subprocess.run([sys.executable, str(folder / "_driver.py"), str(folder / "_steps.json")],
                          cwd=folder, env=env, capture_output=True, text=True, timeout=480)


# -- the extraction itself can fail --------------------------------------------------------

def test_extraction_finds_blocks_commands_and_files(tmp_path):
    md = tmp_path / "a.md"
    md.write_text("text\n```python\nx = 1\n```\n```bash\npython -m codegen hopf --vary v_b \\\n"
                  "    --range 0.1 1 --json\npip install foo && python -m codegen chart --x a 0 1\n```\n"
                  "```python\n# file: m.py\nMODEL = None\n```\n```text\npython -m codegen no\n```\n")
    st = steps_of(md)
    assert [(s.kind, s.line) for s in st] == [("python", 3), ("command", 6), ("command", 8), ("file", 11)]
    assert st[1].text == "python -m codegen hopf --vary v_b --range 0.1 1 --json"
    assert st[2].text == "python -m codegen chart --x a 0 1"
    assert st[3].name == "m.py" and st[3].text == "MODEL = None\n"
    rst = tmp_path / "b.rst"
    rst.write_text("Title\n=====\n\n.. code-block:: python\n   :caption: c\n\n   y = 2\n   if y:\n"
                   "       y = 3\n\nprose\n\n.. code-block:: console\n\n"
                   "   $ python -m codegen surface --out s.png\n")
    st = steps_of(rst)
    assert [(s.kind, s.text, s.line) for s in st] == [
        ("python", "y = 2\nif y:\n    y = 3", 7), ("command", "python -m codegen surface --out s.png", 15)]


def test_a_failing_block_fails_the_document(tmp_path):
    doc = tmp_path / "bad.md"
    doc.write_text("```python\na = 1\n```\n```python\nprint(undefined_name)\n```\n")
    r = run_document(doc, tmp_path / "run")
    assert r.returncode == 1 and "bad.md:5" in r.stderr and "NameError" in r.stderr
    doc.write_text("```bash\npython -m codegen chart --x Kc 0 3 --y T 0 10 --set v_b=0.4 --out c.png\n```\n")
    r = run_document(doc, tmp_path / "run2")
    assert r.returncode == 1 and "delay T must be > 0" in r.stderr


def test_readme_keeps_the_quick_start_as_ci_runs_it():
    text = (REPO / "README.md").read_text()
    assert QUICK_START_LINE in text
    assert all(c in QUICK_START_LINE for c in QUICK_START)


# -- every document runs ----------------------------------------------------------------

def _runnable() -> list[Path]:
    return [d for d in documents() if steps_of(d)]


def test_the_documents_with_examples_are_found():
    assert {d.name for d in _runnable()} >= {"README.md", "models.rst", "commands.rst"}


SPHINX_TEST = "test_sphinx_site_builds_with_warnings_as_errors"


class LongRuns:
    """The documents' runs and the Sphinx build on two threads: ``get(name)`` waits for one."""

    def __init__(self, folder: Path):
        self.folder, self.runs = folder, {}  # name -> Future
        self.pool = ThreadPoolExecutor(max_workers=2, thread_name_prefix="docs")

    def start(self, name: str) -> None:
        if name in self.runs:
            return
        if name == "sphinx":
            out = self.folder / "site" / "html"
            self.runs[name] = self.pool.submit(lambda: (_sphinx(DOCS, out), out))
        else:
            doc = next(d for d in _runnable() if d.name == name)
            self.runs[name] = self.pool.submit(run_document, doc, self.folder / doc.stem)

    def get(self, name: str):
        self.start(name)       # a run no selected test announced (started on demand)
        return self.runs[name].result()


@pytest.fixture(scope="module")
def long_runs(request, tmp_path_factory) -> Iterator[LongRuns]:
    """The long runs of the selected tests, started together by the first test needing one.

    The suite runs one test at a time; these runs are subprocesses independent of each other
    (each document in a folder and with a ``CODEGEN_LIB_DIR`` of its own), so two at a time
    share the two cores.  The longest first: README, then the site, then the others.
    """
    wanted = []
    for item in request.session.items:
        if item.module is not request.module:
            continue
        if item.originalname == "test_document_runs_as_written":
            wanted.append(item.callspec.params["doc"].name)
        elif item.originalname == SPHINX_TEST and importlib.util.find_spec("sphinx") is not None:
            wanted.append("sphinx")
    runs = LongRuns(tmp_path_factory.mktemp("docs"))
    order = {"README.md": 0, "sphinx": 1}
    for name in sorted(wanted, key=lambda n: order.get(n, 2)):
        runs.start(name)
    yield runs
    runs.pool.shutdown(wait=True)


@pytest.mark.parametrize("doc", _runnable(), ids=lambda p: p.name)
def test_document_runs_as_written(doc, long_runs):
    steps = steps_of(doc)
    r = long_runs.get(doc.name)
    assert r.returncode == 0, r.stderr[-8000:]
    assert f"ran {len(steps)} steps" in r.stdout


def test_readme_exercises_every_command_and_a_user_model():
    cmds = [s.text for s in steps_of(REPO / "README.md") if s.kind == "command"]
    for name in ("simulate", "hopf", "chart", "surface", "build --model"):
        assert any(c.startswith(f"python -m codegen {name}") for c in cmds), name
    assert any(c.startswith("python -m codegen") and "--model friction_" in c for c in cmds)
    files = [s.name for s in steps_of(REPO / "README.md") if s.kind == "file"]
    assert "my_model.py" in files


# -- the Sphinx site ------------------------------------------------------------------------

def _sphinx(src: Path, out: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "sphinx", "-W", "-q", "-b", "html", str(src), str(out)],
                          capture_output=True, text=True, timeout=300, env=dict(os.environ, MPLBACKEND="Agg"))


def test_sphinx_site_builds_with_warnings_as_errors(long_runs):
    pytest.importorskip("sphinx")
    import codegen

    r, html = long_runs.get("sphinx")
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-5000:]
    tutorial = (html / "tutorial.html").read_text()
    # the tutorial ran at build time: its printed results and its two figures are in the page
    assert "generalised Hopf point: v_b = 0.63" in tutorial
    assert "(subcritical)" in tutorial and "(supercritical)" in tutorial
    assert tutorial.count('src="data:image/png;base64,') == 2
    # the API reference documents every public function and class
    api = (html / "api.html").read_text()
    for name in codegen.__all__:
        if not isinstance(getattr(codegen, name), type(codegen)):
            assert f'id="codegen.{name}"' in api, name
    assert "Parameters" in api and "Returns" in api       # numpydoc sections rendered by napoleon
    for page in ("index", "models", "commands"):
        assert (html / f"{page}.html").is_file()


def test_a_failing_tutorial_block_fails_the_site(tmp_path):
    pytest.importorskip("sphinx")
    src = tmp_path / "src"
    src.mkdir()
    (src / "conf.py").write_text(f"import sys\nsys.path.insert(0, {str(DOCS / '_ext')!r})\n"
                                 "extensions = ['codegen_run']\n")
    (src / "index.rst").write_text("Page\n====\n\n.. codegen-run::\n\n   x = 1\n   print(x + 1)\n\n"
                                   ".. codegen-run::\n\n   print(x / 0)\n")
    r = _sphinx(src, tmp_path / "html")
    assert r.returncode != 0
    assert "codegen-run block at index.rst" in r.stderr and "ZeroDivisionError" in r.stderr
    (src / "index.rst").write_text("Page\n====\n\n.. codegen-run::\n\n   x = 1\n\n"
                                   ".. codegen-run::\n\n   print('shared', x + 1)\n")
    r = _sphinx(src, tmp_path / "html2")
    assert r.returncode == 0, r.stderr
    assert "shared 2" in (tmp_path / "html2" / "index.html").read_text()   # one namespace per page


def test_every_analysis_command_named_in_the_readme_takes_model(capsys):
    """The README's list of commands taking --model is what their parsers accept."""
    import re

    from codegen.cli import main
    text = (REPO / "README.md").read_text()
    m = re.search(r"Every analysis command \(([^)]*)\) takes `--model`", text)
    assert m is not None
    names = re.findall(r"`(\w+)`", m.group(1))
    assert len(names) >= 8
    for name in names:
        with pytest.raises(SystemExit) as e:
            main([name, "--help"])
        assert e.value.code == 0 and "--model" in capsys.readouterr().out, name

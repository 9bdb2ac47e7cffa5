"""Sphinx directive ``codegen-run``: run a block of Python at build time and show its output.

Usage in a reST page::

    .. codegen-run::

       import codegen
       print(codegen.hopf_points("friction_lugre", {"Kc": 0.0}, "v_b", (0.05, 1.5)))

The blocks of one page run in order in one namespace (a reader's session
through the page).  The page shows the code, then what it printed, then every
matplotlib figure it left open (embedded as PNG, then closed).  A block that
raises stops the build with the page, the line and the traceback, so a
tutorial that no longer runs cannot be published.  Each page's namespace
starts empty in a fresh build; figures are drawn with the Agg backend.
"""

from __future__ import annotations

import base64
import contextlib
import io
import time
import traceback

from docutils import nodes
from docutils.parsers.rst import Directive, directives
from sphinx.errors import ExtensionError
from sphinx.util import logging

logger = logging.getLogger(__name__)

_NAMESPACES: dict[str, dict] = {}


class CodegenRun(Directive):
    """Execute the content; emit the code, its output and its figures."""

    has_content = True
    option_spec = {"hide-code": directives.flag, "hide-output": directives.flag}

    def run(self) -> list[nodes.Node]:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        env = self.state.document.settings.env
        ns = _NAMESPACES.setdefault(env.docname, {"__name__": f"docs.{env.docname}"})
        code = "\n".join(self.content)
        where = f"{env.docname}.rst:{self.lineno}"
        out = io.StringIO()
        t0 = time.perf_counter()
        try:
            with contextlib.redirect_stdout(out):
                exec(compile(code, where, "exec"), ns)
        except Exception as exc:
            raise ExtensionError(f"codegen-run block at {where} failed:\n{code}\n\n"
                                 f"{traceback.format_exc()}") from exc
        logger.info(f"codegen-run {where}: {time.perf_counter() - t0:.2f} s")
        result: list[nodes.Node] = []
        if "hide-code" not in self.options:
            block = nodes.literal_block(code, code, language="python")
            result.append(block)
        text = out.getvalue().rstrip()
        if text and "hide-output" not in self.options:
            result.append(nodes.literal_block(text, text, language="none", classes=["codegen-output"]))
        for num in plt.get_fignums():
            fig = plt.figure(num)
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=90)
            plt.close(fig)
            data = base64.b64encode(buf.getvalue()).decode()
            result.append(nodes.raw("", f'<img class="codegen-figure" alt="figure" '
                                        f'src="data:image/png;base64,{data}"/>', format="html"))
        return result


#: section titles of the API page, by the room a public name comes from
_ROOMS = (("codegen.model", "Models"), ("codegen.models", "Models"), ("codegen.simulate", "Simulation"),
          ("codegen.analysis.orbits", "Periodic orbits"), ("codegen.analysis", "Stability and criticality"),
          ("codegen.sweep", "Sweeps and bifurcation diagrams"))


class CodegenApi(Directive):
    """The reference of every name in ``codegen.__all__``, grouped by room (autodoc + napoleon).

    Generated from the package itself, so a new public name is documented
    without editing the page.
    """

    has_content = False

    def run(self) -> list[nodes.Node]:
        from docutils.statemachine import StringList

        import codegen

        groups: dict[str, list[str]] = {}
        for name in sorted(codegen.__all__, key=str.lower):
            obj = getattr(codegen, name)
            mod = getattr(obj, "__module__", None)
            if mod is None or isinstance(obj, type(codegen)):
                continue                       # sub-packages are described in the text
            title = next((t for prefix, t in _ROOMS if mod == prefix or mod.startswith(prefix + ".")),
                         "Other")
            kind = "autoclass" if isinstance(obj, type) else "autofunction"
            lines = [f".. {kind}:: codegen.{name}"]
            if kind == "autoclass":
                lines.append("   :members:")
            groups.setdefault(title, []).extend(lines + [""])
        order = list(dict.fromkeys(t for _, t in _ROOMS)) + ["Other"]
        text: list[str] = []
        for title in order:
            if title in groups:
                text += [title, "-" * len(title), ""] + groups[title]
        node = nodes.section()
        node.document = self.state.document
        self.state.nested_parse(StringList(text, source="codegen-api"), self.content_offset, node,
                                match_titles=True)
        return node.children


def _reset(app, env, docnames) -> None:
    """A page read again starts from an empty namespace."""
    for d in docnames:
        _NAMESPACES.pop(d, None)


def setup(app):
    app.add_directive("codegen-run", CodegenRun)
    app.add_directive("codegen-api", CodegenApi)
    app.connect("env-before-read-docs", _reset)
    return {"version": "1", "parallel_read_safe": False, "parallel_write_safe": True}

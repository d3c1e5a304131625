"""Sphinx configuration: the Markdown pages of docs/ (MyST) and the API reference
generated from the package's NumPy docstrings (autodoc, autosummary, napoleon).

Build: ``python -m sphinx -W -b html docs docs/_build/html`` (``tests/test_docs.py``
builds it the same way, warnings as errors).  Nothing is fetched from the network.
"""

import importlib
import re

import drake_mm

project = "drake_mm"
author = "drake_mm authors"
release = version = drake_mm.__version__
copyright = "drake_mm authors"

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
templates_path = ["_templates"]
exclude_patterns = ["_build", "Thumbs.db", ".DS_Store"]

# MyST: anchors for headings down to ### (links like reliability.md#exit-statuses),
# ``{eval-rst}`` blocks for the autosummary directive.
myst_heading_anchors = 3
myst_enable_extensions = ["dollarmath"]

# API reference: one page per module (docs/_api/, generated at each build and not
# kept in git), with every documented member of the module itself.
autosummary_generate = True
autosummary_imported_members = False
# Members by their defining module (a re-export listed in a module's __all__ is
# documented once, where it is defined).
autodoc_default_options = {"members": True, "show-inheritance": True,
                           "ignore-module-all": True}
autodoc_member_order = "bysource"
autodoc_typehints = "description"
autoclass_content = "class"

# The docstrings are NumPy style.  Their "Attributes" sections become field lists
# (:ivar:), so a dataclass field is not described twice (once by the docstring, once
# by autodoc).
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_ivar = True
# The docstrings' own sections: a block's ports and a dictionary's keys are listed as
# parameters are, a block's state as prose.
napoleon_custom_sections = [("Input ports", "params_style"),
                            ("Output ports", "params_style"),
                            ("State", "Notes"),
                            ("Keys", "params_style")]

# No network: no intersphinx inventories are fetched.
intersphinx_mapping = {}

html_theme = "alabaster"
html_title = f"drake_mm {release}"
html_static_path = []


_LITERAL = re.compile(r"(:[\w:.+-]+:)?(`+)(?:(?!\2).)+?\2")


def _escape_plain_text(line: str) -> str:
    """``|`` escaped outside inline literals and roles; a literal or a role directly
    followed by a letter (``X``s) given the escaped space reST needs there."""
    out, last = [], 0
    for m in _LITERAL.finditer(line):
        out.append(line[last:m.start()].replace("|", r"\|"))
        out.append(m.group(0))
        if line[m.end():m.end() + 1].isalnum():
            out.append("\\ ")
        last = m.end()
    out.append(line[last:].replace("|", r"\|"))
    return "".join(out)


def _plain_text_notation(app, what, name, obj, options, lines):
    """The docstrings' plain-text notation, read as reST.

    They write |x| for a norm or an absolute value (in reST the start of a
    substitution reference) and put a plural's "s" right after a literal (``X``s: an
    unterminated literal in reST).  Literal blocks (after a line ending in ``::``) are
    left as they are.
    """
    literal_indent = None
    for i, line in enumerate(lines):
        indent = len(line) - len(line.lstrip())
        if literal_indent is not None:
            if not line.strip() or indent > literal_indent:
                continue
            literal_indent = None
        lines[i] = _escape_plain_text(line)
        if line.rstrip().endswith("::"):
            literal_indent = indent


def _module_of(dotted: str):
    """The longest leading part of ``dotted`` that is a module, and the rest."""
    parts = dotted.split(".")
    for i in range(len(parts) - 1, 0, -1):
        try:
            return importlib.import_module(".".join(parts[:i])), parts[i:]
        except ImportError:
            continue
    return None, parts


def _resolve_reexport(app, env, node, contnode):
    """A reference to a name a package re-exports (``drake_mm.schema.Scenario``,
    ``drake_mm.schema.Scenario.validate``), resolved to where the name is documented:
    the module of the package that defines it (``drake_mm.schema.scenario.Scenario``)."""
    if node.get("refdomain") != "py":
        return None
    target = node["reftarget"]
    if not target.startswith(project + "."):
        return None
    package, rest = _module_of(target)
    if package is None or not hasattr(package, "__path__") \
            or rest[0] not in getattr(package, "__all__", ()):
        return None
    domain = env.get_domain("py")
    suffix = "." + ".".join(rest)
    found = [name for name in domain.objects
             if name.startswith(package.__name__ + ".") and name.endswith(suffix)
             and name.count(".") == target.count(".") + 1]
    if len(found) != 1:
        return None
    return domain.resolve_xref(env, node["refdoc"], app.builder, node["reftype"], found[0],
                               node, contnode)


def setup(app):
    # After napoleon (priority 500) has turned the NumPy sections into reST.
    app.connect("autodoc-process-docstring", _plain_text_notation, priority=600)
    app.connect("missing-reference", _resolve_reexport)

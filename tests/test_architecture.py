"""The package's layers: imports only run downward, never in a circle, and no small
module stands apart from the one module that uses it.

Layers, lowest first (a module may import its own layer and the ones below):
common -> control.laws -> schema -> robot -> control.systems -> analysis -> pipeline ->
studies -> live -> cli -> docs (the regeneration of the docs' numbers, which runs the
commands).  Function-level imports count too.
"""

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "drake_mm"

LAYERS = [
    "drake_mm",                 # the package itself (__version__)
    "drake_mm.common",
    "drake_mm.control.laws",
    "drake_mm.schema",
    "drake_mm.robot",
    "drake_mm.control.systems",
    "drake_mm.analysis",
    "drake_mm.pipeline",
    "drake_mm.studies",
    "drake_mm.live",
    "drake_mm.cli",
    "drake_mm.docs",
    "drake_mm.__main__",
]


def _module_name(path: Path, package: Path = PACKAGE) -> str:
    parts = path.relative_to(package.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _layer(module: str) -> int:
    best = max((p for p in LAYERS if module == p or module.startswith(p + ".")), key=len)
    return LAYERS.index(best)


def _imports(package: Path = PACKAGE):
    graph = {}
    for path in package.rglob("*.py"):
        name = _module_name(path, package)
        deps, named = set(), set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module \
                    and node.module.startswith("drake_mm"):
                deps.add(node.module)
                # ``from drake_mm.pkg import module`` imports that module too
                named |= {f"{node.module}.{a.name}" for a in node.names}
            elif isinstance(node, ast.Import):
                deps |= {a.name for a in node.names if a.name.startswith("drake_mm")}
        graph[name] = (deps - {name}, named - {name})
    # of the names imported from a package, those that are modules of it
    return {m: deps | (named & set(graph)) for m, (deps, named) in graph.items()}


def _upward(graph):
    return [(m, d) for m, deps in graph.items() for d in deps if _layer(d) > _layer(m)]


def test_every_module_has_a_layer_and_imports_only_downward():
    graph = _imports()
    assert len(graph) > 30
    upward = _upward(graph)
    assert upward == [], "imports that run up a layer: " + ", ".join(
        f"{m} -> {d}" for m, d in upward)


def _cycle(graph):
    """The first import circle found in ``graph`` (a list of modules), or None."""
    state = {}

    def visit(m, stack):
        state[m] = "open"
        for d in graph.get(m, ()):
            if d not in graph:
                continue
            if state.get(d) == "open":
                return stack + [m, d]
            if d not in state:
                found = visit(d, stack + [m])
                if found:
                    return found
        state[m] = "done"
        return None

    for m in graph:
        if m not in state:
            found = visit(m, [])
            if found:
                return found
    return None


def test_no_import_cycle():
    circle = _cycle(_imports())
    assert circle is None, "import cycle: " + " -> ".join(circle)


def test_the_cycle_check_finds_a_real_circle(tmp_path):
    # a -> b -> c -> a inside one layer (allowed by the layers, refused as a circle).
    pkg = tmp_path / "drake_mm" / "common"
    pkg.mkdir(parents=True)
    (pkg / "a.py").write_text("from drake_mm.common import b\n")
    (pkg / "b.py").write_text("import drake_mm.common.c\n")
    (pkg / "c.py").write_text("def f():\n    from drake_mm.common.a import x\n")
    graph = _imports(tmp_path / "drake_mm")
    assert _upward(graph) == []
    circle = _cycle(graph)
    assert circle is not None and circle[0] == circle[-1]
    assert set(circle) == {"drake_mm.common.a", "drake_mm.common.b", "drake_mm.common.c"}


def test_the_checker_catches_an_upward_import(tmp_path):
    # A package laid out like this one, where a law imports the command line (at module
    # level and inside a function) and a study imports a law (downward: allowed).
    pkg = tmp_path / "drake_mm"
    for folder, text in ((pkg / "control" / "laws", "import drake_mm.cli\n"
                          "def f():\n    from drake_mm.pipeline import run\n"),
                         (pkg / "studies", "from drake_mm.control.laws import x\n")):
        folder.mkdir(parents=True)
        (folder / "x.py").write_text(text)
    (pkg / "cli.py").write_text("")
    upward = sorted(_upward(_imports(pkg)))
    assert upward == [("drake_mm.control.laws.x", "drake_mm.cli"),
                      ("drake_mm.control.laws.x", "drake_mm.pipeline")]
    assert _layer("drake_mm.pipeline.run") > _layer("drake_mm.analysis.metrics")
    assert _layer("drake_mm.control.laws.paths") < _layer("drake_mm.schema")
    assert _layer("drake_mm.control.systems.references") > _layer("drake_mm.robot.model")


#: A module shorter than this many lines, used by one module of its own folder only,
#: could live inside that module.
SMALL_MODULE_LINES = 120


def _lines(module: str, package: Path = PACKAGE) -> int:
    base = package.parent.joinpath(*module.split("."))
    path = base.with_suffix(".py") if base.with_suffix(".py").exists() else base / "__init__.py"
    return len(path.read_text().splitlines())


def _folder(module: str) -> str:
    return module.rsplit(".", 1)[0]


def _could_live_inside(graph, package: Path = PACKAGE):
    """(module, its one user) for each small module of the package that a single other
    module of its own folder imports: the module could be a part of its user.  Package
    ``__init__`` modules are not counted (a folder's index, not a part)."""
    users = {m: [u for u, deps in graph.items() if m in deps] for m in graph}
    return sorted((m, us[0]) for m, us in users.items()
                  if len(us) == 1 and _folder(us[0]) == _folder(m)
                  and not (package.parent.joinpath(*m.split(".")) / "__init__.py").exists()
                  and _lines(m, package) < SMALL_MODULE_LINES)


def test_no_small_module_used_by_one_other_of_its_folder():
    parts = _could_live_inside(_imports())
    assert parts == [], "small modules that could live inside their only user: " + ", ".join(
        f"{m} (in {u})" for m, u in parts)


def test_the_part_check_finds_a_module_that_could_live_inside_its_user(tmp_path):
    # b (3 lines) is used only by a in its own folder: found.  c is used by a and b; d is
    # used only by a module of another folder; e is long: none of these is found.
    pkg = tmp_path / "drake_mm"
    common, robot = pkg / "common", pkg / "robot"
    for folder in (common, robot):
        folder.mkdir(parents=True)
        (folder / "__init__.py").write_text("")
    (common / "a.py").write_text("from drake_mm.common import b, c, e\n")
    (common / "b.py").write_text("from drake_mm.common import c\n\nX = 1\n")
    (common / "c.py").write_text("Y = 2\n")
    (common / "d.py").write_text("Z = 3\n")
    (common / "e.py").write_text("W = 4\n" * SMALL_MODULE_LINES)
    (robot / "f.py").write_text("from drake_mm.common import d\n")
    graph = _imports(pkg)
    assert _could_live_inside(graph, pkg) == [("drake_mm.common.b", "drake_mm.common.a")]

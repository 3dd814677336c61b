"""The import flow between the packages and between the rooms of ``track_fe`` (issue 13), read with ``ast``.

Every ``import`` / ``from ... import`` of every module counts, at the top of a file or inside a function, and so
do ``__import__("pkg.mod")`` / ``importlib.import_module("pkg.mod")`` with a literal name. The intended flow::

    railcore  <-  track_fe  <-  contact (track only via track_fe.interface)  <-  vehicle_mbs  <-  cosim  <-  scenarios

* ``railcore`` imports no project package;
* ``track_fe`` imports only ``railcore``;
* ``contact`` imports ``railcore`` and, of the track, only the declared interface :mod:`track_fe.interface`
  (the geometry object it receives at run time, ``TrackGeometry``);
* ``vehicle_mbs`` imports ``contact``, ``railcore`` and :mod:`track_fe.interface`;
* ``cosim`` imports ``railcore`` and the others only through their public interfaces (the package itself or a
  module declared in :data:`PUBLIC` below);
* ``scenarios`` may import everything.

Inside ``track_fe`` the sub-packages ("rooms", :data:`TRACK_ROOMS`) follow the data flow of the track model::

    geometry -> elements -> mesh -> model -> dynamics -> loads -> io -> analyses

a room imports only itself and the rooms before it; the front modules (:data:`TRACK_FRONT`: the ``[track]``
configuration, the interface for contact and vehicle_mbs, the command line) import the rooms and are imported by
no room. ``track_fe`` has no import cycle (function-level imports included), and its project imports sit at the
top of each file, except the optional numba kernels (``_*_nb``: importing them imports numba) and the
command-line modules (their handlers import what they run, so that ``railcosim --help`` stays fast).

Tests and benchmarks are outside the flow. A violation fails with ``file:line: importer imports target``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("railcore", "track_fe", "contact", "vehicle_mbs", "cosim", "scenarios")

#: the one module through which contact and vehicle_mbs see the track
TRACK_INTERFACE = "track_fe.interface"

#: the rooms of track_fe in the order of its data flow: each imports only itself and the rooms before it
TRACK_ROOMS = ("geometry", "elements", "mesh", "model", "dynamics", "loads", "io", "analyses")

#: the front modules of track_fe: they import rooms, no room imports them
TRACK_FRONT = ("track_fe.config", TRACK_INTERFACE, "track_fe.cli", "track_fe.geometry_cli")

#: track_fe modules that may import project modules inside a function (see the module docstring)
TRACK_LAZY_OK = ("track_fe.cli", "track_fe.geometry_cli")
#: ... and the project modules that any track_fe module may import inside a function (numba kernels)
TRACK_LAZY_TARGETS = ("track_fe.dynamics._shape_nb", "track_fe.dynamics._damping_nb")

#: modules of a package that another package's public-interface user (cosim) may import, besides the package
PUBLIC = {
    "railcore": {"railcore.strict", "railcore.numba_opt", "railcore.frames", "railcore.safe_files"},
    "track_fe": {TRACK_INTERFACE, "track_fe.config", "track_fe.loads.simulation", "track_fe.loads.rail_loads",
                 "track_fe.analyses.simplified", "track_fe.dynamics.integration", "track_fe.geometry.centroid_table",
                 "track_fe.mesh.track_mesh"},
    # the damper linearization of the contact force (until the vehicle owns it, issue 13 item 2)
    "contact": {"contact.profiles", "contact.wheelset", "contact.geometry_table", "contact.rail_damping",
                "contact.slots"},
    "vehicle_mbs": {"vehicle_mbs.config", "vehicle_mbs.simulation", "vehicle_mbs.track", "vehicle_mbs.outputs"},
}


def _module_name(path: Path, root: Path) -> str:
    parts = list(path.relative_to(root).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _is_module(name: str, root: Path) -> bool:
    p = root.joinpath(*name.split("."))
    return p.with_suffix(".py").is_file() or (p / "__init__.py").is_file()


def imports_in(path: Path, root: Path) -> list[tuple[int, str, bool]]:
    """(line, absolute module name, inside a function) of every project import in the file at ``path``
    (relative ones resolved)."""
    this = _module_name(path, root)
    package = this.split(".") if path.name == "__init__.py" else this.split(".")[:-1]
    found = []

    def visit(node: ast.AST, in_function: bool) -> None:
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package[:len(package) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            # ``from pkg import sub`` imports the module pkg.sub when it is one
            subs = [f"{mod}.{a.name}" for a in node.names if _is_module(f"{mod}.{a.name}", root)]
            names = subs if subs and len(subs) == len(node.names) else [mod] + subs
        elif isinstance(node, ast.Call) and node.args and isinstance(node.args[0], ast.Constant) \
                and isinstance(node.args[0].value, str):
            f = node.func
            fname = f.id if isinstance(f, ast.Name) else f.attr if isinstance(f, ast.Attribute) else ""
            if fname in ("__import__", "import_module"):
                names = [node.args[0].value]
        found.extend((node.lineno, n, in_function) for n in names if n.split(".")[0] in PACKAGES)
        inner = in_function or isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.Lambda))
        for child in ast.iter_child_nodes(node):
            visit(child, inner)

    visit(ast.parse(path.read_text(), filename=str(path)), False)
    return found


def imports_of(path: Path, root: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of every project import in the file at ``path``, wherever it stands."""
    return [(line, name) for line, name, _ in imports_in(path, root)]


def _track_room(module: str) -> str | None:
    """The room of a track_fe module (``track_fe.mesh.structure`` -> ``mesh``); None for the front and the
    package itself."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in TRACK_ROOMS else None


def _track_violation(importer: str, target: str) -> str | None:
    """Why track_fe module ``importer`` may not import track_fe module ``target`` (None: allowed)."""
    if importer == "track_fe":
        return "the track_fe package imports nothing"
    src, dst = _track_room(importer), _track_room(target)
    if src is None:  # a front module
        return None
    if target in TRACK_FRONT or target == "track_fe":
        return f"no room imports the front modules ({', '.join(TRACK_FRONT)})"
    if dst is None:
        return f"{target} is neither a room nor a front module"
    if TRACK_ROOMS.index(dst) > TRACK_ROOMS.index(src):
        return f"room {src} imports only itself and the rooms before it ({' -> '.join(TRACK_ROOMS)})"
    return None


def violation(importer: str, target: str) -> str | None:
    """Why module ``importer`` may not import module ``target`` (None: allowed)."""
    src, dst = importer.split(".")[0], target.split(".")[0]
    if src == dst == "track_fe":
        return _track_violation(importer, target)
    if src == dst or src == "scenarios":
        return None
    if src == "railcore":
        return "railcore imports no project package"
    if dst == "railcore":
        return None
    if src == "track_fe":
        return "track_fe imports only railcore"
    if src == "contact":
        return None if target == TRACK_INTERFACE else \
            f"contact imports only railcore and, of the track, {TRACK_INTERFACE}"
    if src == "vehicle_mbs":
        return None if dst == "contact" or target == TRACK_INTERFACE else \
            f"vehicle_mbs imports only contact, railcore and {TRACK_INTERFACE}"
    if src == "cosim":
        if dst == "scenarios":
            return "cosim does not import scenarios"
        return None if target == dst or target in PUBLIC.get(dst, ()) else \
            f"cosim uses {dst} only through its public interface ({dst}, {', '.join(sorted(PUBLIC.get(dst, ())))})"
    return f"{src} may not import {dst}"


def violations(root: Path) -> list[str]:
    out = []
    for pkg in PACKAGES:
        for path in sorted((root / pkg).rglob("*.py")):
            importer = _module_name(path, root)
            for line, target in imports_of(path, root):
                why = violation(importer, target)
                if why:
                    out.append(f"{path.relative_to(root)}:{line}: {importer} imports {target} ({why})")
    return out


def import_graph(root: Path, package: str) -> dict[str, set[str]]:
    """Module -> the modules of the same package it imports (anywhere in the file)."""
    graph: dict[str, set[str]] = {}
    for path in sorted((root / package).rglob("*.py")):
        graph[_module_name(path, root)] = {n for _, n in imports_of(path, root) if n.split(".")[0] == package}
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of ``graph`` as a list of modules (first = last), or None."""
    state: dict[str, int] = {}  # 1 on the current path, 2 done
    path: list[str] = []

    def dfs(node: str) -> list[str] | None:
        state[node] = 1
        path.append(node)
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (found := dfs(nxt)):
                return found
        path.pop()
        state[node] = 2
        return None

    for start in sorted(graph):
        if start not in state and (found := dfs(start)):
            return found
    return None


def lazy_track_imports(root: Path) -> list[str]:
    """Project imports inside functions of track_fe modules that the rule (module docstring) does not allow."""
    out = []
    for path in sorted((root / "track_fe").rglob("*.py")):
        importer = _module_name(path, root)
        if importer in TRACK_LAZY_OK:
            continue
        out += [f"{path.relative_to(root)}:{line}: {importer} imports {target} inside a function"
                for line, target, in_function in imports_in(path, root)
                if in_function and target not in TRACK_LAZY_TARGETS]
    return out


def test_every_package_is_scanned():
    for pkg in PACKAGES:
        assert (ROOT / pkg / "__init__.py").is_file(), pkg
    assert len(imports_of(ROOT / "cosim" / "adapters.py", ROOT)) > 5  # the scanner sees function-level imports


def test_declared_interfaces_exist():
    for mods in PUBLIC.values():
        for m in mods:
            assert _is_module(m, ROOT), m
    for m in TRACK_FRONT + TRACK_LAZY_TARGETS:
        assert _is_module(m, ROOT), m
    for room in TRACK_ROOMS:
        assert (ROOT / "track_fe" / room / "__init__.py").is_file(), room


def test_track_fe_is_only_rooms_and_front():
    """Every track_fe module is in a room or is a front module: the flat layout does not come back."""
    stray = [m for m in import_graph(ROOT, "track_fe") if m != "track_fe" and m not in TRACK_FRONT
             and _track_room(m) is None]
    assert not stray, stray


def test_import_flow():
    bad = violations(ROOT)
    assert not bad, "imports against the intended flow:\n" + "\n".join(bad)


def test_track_fe_has_no_import_cycle():
    cycle = find_cycle(import_graph(ROOT, "track_fe"))
    assert cycle is None, " -> ".join(cycle)


def test_track_fe_imports_at_the_top():
    bad = lazy_track_imports(ROOT)
    assert not bad, "move these imports to the top of the file:\n" + "\n".join(bad)


def test_find_cycle_finds_one():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_no_old_core_modules():
    """The strict config and the numba switch live in railcore only (track_fe has no strict / numba_opt)."""
    assert not (ROOT / "track_fe" / "strict.py").exists() and not (ROOT / "track_fe" / "numba_opt.py").exists()
    old = ("track_fe" + ".strict", "track_fe" + ".numba_opt")
    hits = [f"{p.relative_to(ROOT)}" for d in PACKAGES + ("tests", "benchmarks", "docs")
            for p in (ROOT / d).rglob("*") if p.suffix in (".py", ".md", ".toml") and p.is_file()
            and any(o in p.read_text() for o in old)]
    assert not hits, hits


@pytest.mark.parametrize("src, stmt, needle", [
    ("contact/x.py", "def f():\n    from track_fe.mesh.track_mesh import build_mesh\n",
     "contact/x.py:2: contact.x imports track_fe.mesh.track_mesh"),
    ("railcore/x.py", "from ..track_fe import config\n", "railcore/x.py:1: railcore.x imports track_fe.config"),
    ("track_fe/x.py", "import vehicle_mbs.simulation\n", "track_fe/x.py:1: track_fe.x imports vehicle_mbs.simulation"),
    ("vehicle_mbs/x.py", "m = __import__('track_fe.loads')\n", "vehicle_mbs/x.py:1: vehicle_mbs.x imports "
                                                                "track_fe.loads"),
    ("cosim/x.py", "from vehicle_mbs import step_forces\n", "cosim/x.py:1: cosim.x imports vehicle_mbs.step_forces"),
    ("track_fe/mesh/x.py", "from track_fe.model.assembly import build_model\n",
     "track_fe/mesh/x.py:1: track_fe.mesh.x imports track_fe.model.assembly (room mesh imports only"),
    ("track_fe/geometry/x.py", "def f():\n    from track_fe.config import TrackConfig\n",
     "track_fe/geometry/x.py:2: track_fe.geometry.x imports track_fe.config (no room imports the front"),
])
def test_a_violation_names_file_and_import(tmp_path, src, stmt, needle):
    for pkg in PACKAGES:
        (tmp_path / pkg).mkdir()
        (tmp_path / pkg / "__init__.py").write_text("")
    for room in TRACK_ROOMS:
        (tmp_path / "track_fe" / room).mkdir()
        (tmp_path / "track_fe" / room / "__init__.py").write_text("")
    for mod in ("track_fe/config.py", "track_fe/mesh/track_mesh.py", "track_fe/model/assembly.py",
                "vehicle_mbs/simulation.py", "vehicle_mbs/step_forces.py", "track_fe/interface.py"):
        (tmp_path / mod).write_text("")
    (tmp_path / src).write_text(stmt)
    assert any(v.startswith(needle) for v in violations(tmp_path)), violations(tmp_path)
    ok = {"railcore": "import numpy\n", "track_fe": "from track_fe.geometry import X\n"}
    (tmp_path / src).write_text(ok.get(src.split("/")[0], "from railcore.strict import ConfigError\n"
                                                         "from track_fe.interface import X\n"))
    assert violations(tmp_path) == []


def test_a_lazy_track_import_is_named(tmp_path):
    (tmp_path / "track_fe" / "model").mkdir(parents=True)
    for f in ("track_fe/__init__.py", "track_fe/model/__init__.py", "track_fe/model/solvers.py"):
        (tmp_path / f).write_text("")
    (tmp_path / "track_fe" / "model" / "modal.py").write_text(
        "import numpy\n\ndef f():\n    import matplotlib\n    from track_fe.model.solvers import factorize\n")
    assert lazy_track_imports(tmp_path) == [
        "track_fe/model/modal.py:5: track_fe.model.modal imports track_fe.model.solvers inside a function"]

"""The import flow between the packages (issue 13), read from the source with ``ast``.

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

#: modules of a package that another package's public-interface user (cosim) may import, besides the package
PUBLIC = {
    "railcore": {"railcore.strict", "railcore.numba_opt", "railcore.frames", "railcore.safe_files"},
    "track_fe": {TRACK_INTERFACE, "track_fe.config", "track_fe.loads.simulation", "track_fe.analyses.simplified",
                 "track_fe.dynamics.integration", "track_fe.geometry.centroid_table", "track_fe.mesh.track_mesh"},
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


def imports_of(path: Path, root: Path) -> list[tuple[int, str]]:
    """(line, absolute module name) of every project import in the file at ``path`` (relative ones resolved)."""
    this = _module_name(path, root)
    package = this.split(".") if path.name == "__init__.py" else this.split(".")[:-1]
    found = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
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
        found += [(node.lineno, n) for n in names if n.split(".")[0] in PACKAGES]
    return found


def violation(importer: str, target: str) -> str | None:
    """Why module ``importer`` may not import module ``target`` (None: allowed)."""
    src, dst = importer.split(".")[0], target.split(".")[0]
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


def test_every_package_is_scanned():
    for pkg in PACKAGES:
        assert (ROOT / pkg / "__init__.py").is_file(), pkg
    assert len(imports_of(ROOT / "cosim" / "adapters.py", ROOT)) > 5  # the scanner sees function-level imports


def test_declared_interfaces_exist():
    for mods in PUBLIC.values():
        for m in mods:
            assert _is_module(m, ROOT), m


def test_import_flow():
    bad = violations(ROOT)
    assert not bad, "imports against the intended flow:\n" + "\n".join(bad)


def test_no_old_core_modules():
    """The strict config and the numba switch live in railcore only (track_fe has no strict / numba_opt)."""
    assert not (ROOT / "track_fe" / "strict.py").exists() and not (ROOT / "track_fe" / "numba_opt.py").exists()
    old = ("track_fe" + ".strict", "track_fe" + ".numba_opt")
    hits = [f"{p.relative_to(ROOT)}" for d in PACKAGES + ("tests", "benchmarks", "docs")
            for p in (ROOT / d).rglob("*") if p.suffix in (".py", ".md", ".toml") and p.is_file()
            and any(o in p.read_text() for o in old)]
    assert not hits, hits


@pytest.mark.parametrize("src, stmt, needle", [
    ("contact/x.py", "def f():\n    from track_fe.mesh import build_mesh\n", "contact/x.py:2: contact.x imports "
                                                                            "track_fe.mesh"),
    ("railcore/x.py", "from ..track_fe import config\n", "railcore/x.py:1: railcore.x imports track_fe.config"),
    ("track_fe/x.py", "import vehicle_mbs.simulation\n", "track_fe/x.py:1: track_fe.x imports vehicle_mbs.simulation"),
    ("vehicle_mbs/x.py", "m = __import__('track_fe.loads')\n", "vehicle_mbs/x.py:1: vehicle_mbs.x imports "
                                                                "track_fe.loads"),
    ("cosim/x.py", "from vehicle_mbs import step_forces\n", "cosim/x.py:1: cosim.x imports vehicle_mbs.step_forces"),
])
def test_a_violation_names_file_and_import(tmp_path, src, stmt, needle):
    for pkg in PACKAGES:
        (tmp_path / pkg).mkdir()
        (tmp_path / pkg / "__init__.py").write_text("")
    for mod in ("track_fe/config.py", "track_fe/mesh.py", "vehicle_mbs/simulation.py", "vehicle_mbs/step_forces.py",
                "track_fe/interface.py"):
        (tmp_path / mod).write_text("")
    (tmp_path / src).write_text(stmt)
    assert any(v.startswith(needle) for v in violations(tmp_path)), violations(tmp_path)
    (tmp_path / src).write_text("from railcore.strict import ConfigError\nfrom track_fe.interface import X\n"
                                if not src.startswith(("railcore", "track_fe")) else "import numpy\n")
    assert violations(tmp_path) == []

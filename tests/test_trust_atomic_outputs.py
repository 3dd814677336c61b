"""Issue 15: no output is ever written through a symbolic link, not even a link planted while a library (numpy,
meshio, matplotlib, gzip, pyarrow) writes the file, and a write that fails half-way leaves nothing (or the old
file) under the final name (:func:`railcore.safe_files.replacing`).

For one writer of each library the test plants a link ``output -> victim`` (a) before the write and (b) in the
middle of it (the library's own writer, monkeypatched, plants it and then writes), and asserts that the victim is
unchanged, the output is a regular file and it reads back as the data written (the oracle: the data themselves,
decoded by the library's own reader). A writer raising half-way (after it wrote part of its file) must leave no
file under the final name and no private folder behind. The incremental logs (MCAP, ``track.log``) keep their
``O_EXCL | O_NOFOLLOW`` creation: a link planted between the removal of an old log and the creation is refused.
"""

import ast
import json
import os
import stat
from pathlib import Path

import numpy as np
import pytest

from railcore import safe_files
from railcore.safe_files import PRIVATE_PREFIX, UnsafeOutputError, open_new, open_replacing, replacing

KEEP = "keep me"


def _leftovers(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir() if p.name.startswith(PRIVATE_PREFIX))


def _plant(final: Path, victim: Path) -> None:
    """What a hostile process does: replace whatever is at ``final`` by a link to ``victim``."""
    if final.is_symlink() or final.exists():
        final.unlink()
    final.symlink_to(victim)


# ------------------------------------------------------------------------------------ one writer per library

def _irregularities():
    from track_fe.geometry.irregularities import Irregularities

    s = np.linspace(0.0, 10.0, 11)
    return Irregularities.from_arrays(s, dh=1e-3 * np.sin(s), A_r=-2e-4 * s)


def _signals():
    from scenarios.point_signals import WheelSignals

    rng = np.random.default_rng(7)
    return WheelSignals(np.arange(5) * 1e-3, rng.normal(size=(5, 4)), rng.normal(size=(5, 8)) * 1e5,
                        rng.normal(size=(5, 8)) * 1e4, rng.normal(size=(5, 8)))


def _mesh():
    from track_fe_testgeom import ArcGeometry

    from track_fe.mesh.structure import TrackStructure
    from track_fe.mesh.track_mesh import build_mesh

    return build_mesh(TrackStructure(), ArcGeometry(length=2.4, kappa=-1 / 60, h=0.1))


def _figure():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(2.0, 1.5))
    ax.plot([0, 1], [0, 1], color="tab:red", lw=4)
    return fig


def _case(name):
    """(file name, write(path), check(path), (object, attribute, argument index) of the library call that writes
    the file: its argument at that index is the path (or file object) it writes)."""
    import matplotlib.figure
    import meshio

    if name == "numpy-csv":
        irr = _irregularities()

        def check(p):
            from track_fe.geometry.irregularities import Irregularities

            back = Irregularities.from_csv(p)
            np.testing.assert_allclose(back.dh, irr.dh, rtol=1e-11)
            np.testing.assert_allclose(back.A_r, irr.A_r, rtol=1e-11)
        return "irregularities.csv", irr.to_csv, check, (np, "savetxt", 0)
    if name == "numpy-npz":
        from scenarios.point_signals import load_wheel_signals, save_wheel_signals

        sig = _signals()

        def check(p):
            back = load_wheel_signals(p)
            np.testing.assert_array_equal(back.t, sig.t)
            np.testing.assert_array_equal(back.Q, sig.Q.astype(np.float32))
        return "wheel_signals.npz", lambda p: save_wheel_signals(p, sig), check, (np, "savez_compressed", 0)
    if name == "meshio-vtu":
        from track_fe.io.export import write_mesh_vtu

        mesh = _mesh()

        def check(p):
            m = meshio.read(p)
            np.testing.assert_array_equal(m.points, mesh.nodes_W)
            np.testing.assert_array_equal(m.point_data["node_kind"], mesh.node_kind)
        return "mesh.vtu", lambda p: write_mesh_vtu(mesh, p), check, (meshio, "write", 0)
    if name == "matplotlib-png":
        from png_content import png_pixels

        from railcore.safe_files import save_figure

        def check(p):
            img = png_pixels(p)
            assert img.shape[:2] == (75, 100)  # 2.0 x 1.5 in at dpi 50
            red = (img[:, :, 0] > 0.7) & (img[:, :, 1] < 0.3) & (img[:, :, 2] < 0.3)
            assert red.sum() > 50  # the line was drawn
        return "figure.png", lambda p: save_figure(_figure(), p, dpi=50), check, (matplotlib.figure.Figure,
                                                                                  "savefig", 1)
    if name == "gz-table":
        from railcore.tables import read_table, write_table

        data = np.column_stack([np.arange(50) * 2e-3, np.cos(np.arange(50))])

        def check(p):
            header, back = read_table(p)
            assert header == ["t", "u"]
            np.testing.assert_allclose(back, data, rtol=5e-9)
        return "forces.csv.gz", lambda p: write_table(p, ["t", "u"], data), check, (np, "savetxt", 0)
    if name == "pyarrow-parquet":
        import pyarrow.parquet as pq

        from scenarios.sweep import write_table

        rows = [{"id": "p1", "Q_max": 1.25e5}, {"id": "p2", "Q_max": 9.5e4}]

        def check(p):
            assert pq.read_table(p).to_pylist() == rows
        return "results.parquet", lambda p: write_table(rows, p.parent)["parquet"], check, (pq, "write_table", 1)
    if name == "json":
        from cosim.participant import read_spec, write_spec
        from cosim.schemes import CouplingSettings
        from cosim.toy import ToyParams
        from cosim.transport_zenoh import ZenohSettings

        def write(p):
            write_spec(p, "track", "cosim.toy:make_track", ToyParams(), CouplingSettings(),
                       ZenohSettings(port=7447), "s1")

        def check(p):
            assert read_spec(json.loads(p.read_text())).session == "s1"
        return "track_spec.json", write, check, (safe_files, "open", 0)
    raise KeyError(name)


CASES = ["numpy-csv", "numpy-npz", "meshio-vtu", "matplotlib-png", "gz-table", "pyarrow-parquet", "json"]


def _hooked(monkeypatch, target, before):
    """Replace the library call ``target`` by one that runs ``before(first_argument)`` and then the real call."""
    obj, attr, index = target
    real = getattr(obj, attr) if hasattr(obj, attr) else open  # safe_files.open: the builtin

    def hook(*args, **kw):
        before(args[index])
        return real(*args, **kw)

    monkeypatch.setattr(obj, attr, hook, raising=False)


@pytest.mark.parametrize("name", CASES)
def test_a_link_at_the_output_before_or_during_the_write_is_replaced_never_followed(name, tmp_path,
                                                                                     monkeypatch):
    fname, write, check, target = _case(name)
    victim = tmp_path / "victim"
    victim.write_text(KEEP)
    out = tmp_path / "out"
    out.mkdir()
    final = out / fname
    # (a) a link placed before the write
    _plant(final, victim)
    write(final)
    assert victim.read_text() == KEEP
    assert stat.S_ISREG(os.lstat(final).st_mode)
    check(final)
    # (b) the race: the link appears while the library writes (after any check or removal the writer made)
    planted = []

    def plant(first):
        if not planted and isinstance(first, (str, os.PathLike)) and Path(first).name == fname:
            assert Path(first).parent != out  # the library is handed a private path, not the final one
            assert stat.S_IMODE(os.stat(Path(first).parent).st_mode) == 0o700
            _plant(final, victim)
            planted.append(first)
        elif not planted and not isinstance(first, (str, os.PathLike)):  # a file object (the gzip table)
            _plant(final, victim)
            planted.append(first)

    with monkeypatch.context() as mp:
        _hooked(mp, target, plant)
        write(final)
    assert planted, "the hook never ran: the writer did not go through the library call"
    assert victim.read_text() == KEEP
    assert stat.S_ISREG(os.lstat(final).st_mode)  # the planted link was replaced by the finished file
    check(final)
    assert _leftovers(out) == []


@pytest.mark.parametrize("name", CASES)
def test_a_writer_failing_half_way_leaves_no_partial_output(name, tmp_path, monkeypatch):
    fname, write, check, target = _case(name)
    out = tmp_path / "out"
    out.mkdir()
    final = out / fname

    def fail(first):
        if isinstance(first, (str, os.PathLike)):
            Path(first).write_bytes(b"half a file")
        else:
            first.write(b"half a file")
        raise OSError(28, "No space left on device")

    with monkeypatch.context() as mp:
        _hooked(mp, target, fail)
        with pytest.raises(OSError, match="No space left"):
            write(final)
    assert not final.exists() and not final.is_symlink()  # no partial file under the name ...
    assert _leftovers(out) == []  # ... and no private folder left behind
    # a failed rewrite keeps the old, complete output
    write(final)
    old = final.read_bytes()
    with monkeypatch.context() as mp:
        _hooked(mp, target, fail)
        with pytest.raises(OSError):
            write(final)
    assert final.read_bytes() == old
    check(final)
    assert _leftovers(out) == []


# ------------------------------------------------------------------------------------------- the helper itself

def test_replacing_refuses_a_folder_and_a_writer_that_wrote_nothing(tmp_path):
    (tmp_path / "a").mkdir()
    with pytest.raises(UnsafeOutputError, match="not a regular file"):
        with replacing(tmp_path / "a"):
            pass
    with pytest.raises(UnsafeOutputError, match="created no file"):
        with replacing(tmp_path / "b"):
            pass
    with pytest.raises(UnsafeOutputError, match="did not create a regular file"):
        with replacing(tmp_path / "c") as tmp:
            tmp.symlink_to(tmp_path / "victim")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a"]
    with pytest.raises(ValueError, match="mode"):
        with open_replacing(tmp_path / "d", "a"):
            pass
    with pytest.raises(KeyboardInterrupt):  # Ctrl-C in the middle of a write: nothing under the name
        with open_replacing(tmp_path / "e", "w") as fh:
            fh.write("half")
            raise KeyboardInterrupt
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a"]


def test_open_new_of_the_incremental_logs_refuses_a_link_planted_after_the_removal(tmp_path, monkeypatch):
    assert safe_files._flags() & (os.O_EXCL | os.O_NOFOLLOW | os.O_CREAT) == os.O_EXCL | os.O_NOFOLLOW | os.O_CREAT
    victim = tmp_path / "victim"
    victim.write_text(KEEP)
    log = tmp_path / "track.log"
    log.write_text("an earlier run's log")
    real_unlink = os.unlink

    def unlink_then_plant(path, *a, **kw):
        real_unlink(path, *a, **kw)
        if Path(path) == log:
            log.symlink_to(victim)

    monkeypatch.setattr(os, "unlink", unlink_then_plant)
    with pytest.raises(UnsafeOutputError, match="appeared while it was being created"):
        open_new(log, "w")
    monkeypatch.undo()
    assert victim.read_text() == KEEP and log.is_symlink()
    dangling = tmp_path / "new.mcap"
    dangling.symlink_to(tmp_path / "not-yet")
    from cosim.log import LogWriter

    with pytest.raises(UnsafeOutputError, match="is a symbolic link"):
        LogWriter(dangling, {})
    assert not (tmp_path / "not-yet").exists()


# ------------------------------------------------------------------- no writer that bypasses railcore.safe_files

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("railcore", "track_fe", "contact", "vehicle_mbs", "cosim", "scenarios")
#: calls that open their first argument for writing themselves (name of the method or function)
LIBRARY_WRITERS = {"savetxt", "savez", "savez_compressed", "save", "savefig", "write_csv", "tofile"}
#: ``with X(...) as name``: ``name`` is a private path or a file object that never follows a link
SAFE_BINDERS = {"replacing", "open_replacing", "open_new", "GzipFile"}
#: writes that need no protection, with the reason
EXEMPT = {
    ("railcore/safe_files.py", "open"): "the private path inside replacing's 0700 folder",
    ("scenarios/sweep_points.py", "write_text"): "a file in a TemporaryDirectory of its own (0700)",
}


def _name(func) -> str:
    return func.id if isinstance(func, ast.Name) else func.attr if isinstance(func, ast.Attribute) else ""


def _is_write_mode(value) -> bool:
    return isinstance(value, str) and 0 < len(value) <= 3 and set(value) <= set("rwxabt+") and bool(
        set(value) & set("wax+"))


def _unsafe_writes(path: Path, root: Path = ROOT) -> list[str]:
    tree = ast.parse(path.read_text(), str(path))
    rel = str(path.relative_to(root))
    bad = []
    scopes = [n for n in ast.walk(tree) if isinstance(n, (ast.FunctionDef, ast.AsyncFunctionDef))] + [tree]
    seen = set()
    for scope in scopes:
        safe = {item.optional_vars.id for node in ast.walk(scope) if isinstance(node, ast.With)
                for item in node.items if isinstance(item.context_expr, ast.Call)
                and _name(item.context_expr.func) in SAFE_BINDERS and isinstance(item.optional_vars, ast.Name)}
        for node in ast.walk(scope):
            if not isinstance(node, ast.Call) or id(node) in seen:
                continue
            name = _name(node.func)
            # open(p, "w"), gzip.open(p, "wt"), Path.open("w"), open(p, mode="w")
            modes = [a.value for a in node.args[:2] if isinstance(a, ast.Constant)]
            modes += [k.value.value for k in node.keywords if k.arg == "mode" and isinstance(k.value, ast.Constant)]
            if name in ("write_text", "write_bytes") or (name == "open" and any(map(_is_write_mode, modes))):
                why = "writes a path itself"
            elif name in LIBRARY_WRITERS or (name == "write" and isinstance(node.func, ast.Attribute)
                                             and _name(node.func.value) == "meshio") or (
                    name == "write_table" and _name(getattr(node.func, "value", None)) == "pq"):
                target = node.args[1 if name == "write_table" else 0] if node.args else None
                if isinstance(target, ast.Name) and target.id in safe:
                    seen.add(id(node))
                    continue
                why = "a library writes a path that is not the private one of replacing/open_replacing"
            else:
                continue
            seen.add(id(node))
            if (rel, name) not in EXEMPT:
                bad.append(f"{rel}:{node.lineno}: {name}(...): {why}")
    return bad


def test_no_output_of_the_project_is_written_around_safe_files(tmp_path):
    """A static check over every module of the packages: each call that writes a file (``write_text``,
    ``open(..., "w")``, numpy/matplotlib/meshio/pyarrow writers) writes into the private path (or the file
    object) of :func:`replacing`, :func:`open_replacing` or :func:`open_new`; a new writer that bypasses them
    fails here. The checker itself is checked on a module that does it wrong."""
    bad = [b for pkg in PACKAGES for f in sorted((ROOT / pkg).rglob("*.py")) for b in _unsafe_writes(f)]
    assert bad == []
    probe = tmp_path / "probe.py"
    probe.write_text("import gzip\nimport numpy as np\nimport meshio\nfrom railcore.safe_files import replacing\n"
                     "def f(p, fig, m):\n    np.savetxt(p, [1])\n    fig.savefig(p)\n    meshio.write(p, m)\n"
                     "    p.write_text('x')\n    open(p, 'w')\n    p.open('ab')\n    gzip.open(p, mode='wt')\n"
                     "    open(p)\n    p.open('rb')\n"  # reads: fine
                     "    with replacing(p) as tmp:\n        np.savetxt(tmp, [1])\n        fig.savefig(tmp)\n")
    found = _unsafe_writes(probe, tmp_path)
    assert [b.split(": ")[1] for b in found] == ["savetxt(...)", "savefig(...)", "write(...)", "write_text(...)",
                                                  "open(...)", "open(...)", "open(...)"], found

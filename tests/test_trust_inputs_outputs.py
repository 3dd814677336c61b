"""Issue 15: bad inputs are clear errors (exit 2, file and line named, nothing written), outputs never follow a
symbolic link, a run folder never mixes scenarios, and every log says how it ended.

Every CLI case asserts the message, the exit code 2, and that nothing was created or changed (a snapshot of the
folder tree, file contents included, before and after)."""

import hashlib
import json
import os
from pathlib import Path

import numpy as np
import pytest

from railcore.safe_files import UnsafeOutputError, check_output_tree, open_new
from railcore.strict import ConfigError
from scenarios.cli import main

ROOT = Path(__file__).resolve().parents[1]
SHORT = ROOT / "scenarios" / "suburban-short.toml"
DATA = ROOT / "contact" / "data"


def snapshot(folder: Path) -> dict:
    """Every entry below ``folder`` (links not followed) with its kind and, for files, a hash of its bytes."""
    out = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            p = Path(root, name)
            rel = str(p.relative_to(folder))
            if p.is_symlink():
                out[rel] = ("link", os.readlink(p))
            elif p.is_dir():
                out[rel] = ("dir",)
            else:
                out[rel] = ("file", hashlib.sha256(p.read_bytes()).hexdigest())
    return out


def scenario(tmp_path: Path, *, replace: dict | None = None, append: str = "", name: str = "scn.toml") -> Path:
    text = SHORT.read_text()
    for old, new in (replace or {}).items():
        assert old in text
        text = text.replace(old, new)
    p = tmp_path / name
    p.write_text(text + append)
    return p


def run_cli(capsys, *argv) -> tuple[int, str]:
    code = main(["run", *map(str, argv), "--no-progress"])
    return code, capsys.readouterr().err


# ---------------------------------------------------------------------------------------------------- profiles

def _cut(src: Path, dst: Path, n_lines: int, extra: str = "") -> Path:
    lines = src.read_text().splitlines(keepends=True)
    dst.write_text("".join(lines[:n_lines]) + extra)
    return dst


def test_truncated_and_damaged_profile_files_are_errors_naming_file_and_line(tmp_path):
    from contact.profiles import load_rail_profile, load_wheel_profile

    half = _cut(DATA / "MBench_S1002_v3.prw", tmp_path / "half.prw", 240)  # cut at a line boundary, in the points
    with pytest.raises(ConfigError, match=r"half.prw:240: the file ends without 'point.end' \(opened at line 39\)"):
        load_wheel_profile(half)
    mid = _cut(DATA / "MBench_UIC60_v3.prr", tmp_path / "mid.prr", 300, "  +1.2345")  # cut in the middle of a line
    with pytest.raises(ConfigError, match=r"mid.prr:301: a point line holds y and z, got '\+1.2345'"):
        load_rail_profile(mid)
    noise = tmp_path / "noise.prr"
    noise.write_bytes(np.random.default_rng(1).integers(0, 256, 4000, dtype=np.uint8).tobytes())
    with pytest.raises(ConfigError, match="noise.prr: not a text file"):
        load_rail_profile(noise)
    text = tmp_path / "text.prr"
    text.write_text("random words\nmore words\n")
    with pytest.raises(ConfigError, match="no point.begin/point.end block"):
        load_rail_profile(text)


def _s1002_points() -> np.ndarray:
    from contact.profile_io import read_simpack

    raw = read_simpack(DATA / "MBench_S1002_v3.prw")
    return np.c_[raw.y, raw.z] * 1e3  # mm, file coordinates


def test_bad_wheel_tables_are_errors_naming_file_and_line(tmp_path):
    from contact.profiles import load_wheel_profile

    yz = _s1002_points()

    def table(name, rows, header="y,z\n"):
        p = tmp_path / name
        p.write_text(header + "".join(f"{float(r[0])!r},{float(r[1])!r}\n" if not isinstance(r, str) else r
                                      for r in rows))
        return p

    assert load_wheel_profile(table("good.csv", yz)).y.size == len(yz)  # the whole profile as a table is fine
    rows = [tuple(r) for r in yz]
    rows[10] = "1.5,abc\n"
    with pytest.raises(ConfigError, match=r"nonnum.csv:12: row '1.5,abc' is not numeric"):
        load_wheel_profile(table("nonnum.csv", rows))
    with pytest.raises(ConfigError, match="only 5 profile points; at least 8"):
        load_wheel_profile(table("few.csv", yz[:5]))
    swapped = yz.copy()
    swapped[[100, 101]] = swapped[[101, 100]]
    with pytest.raises(ConfigError, match=r"swapped.csv:10[23]: profile points are not monotonic"):
        load_wheel_profile(table("swapped.csv", swapped))
    first_half = yz[: len(yz) // 2]  # half a profile: tread or flange missing
    with pytest.raises(ConfigError, match="Is the file cut or partial"):
        load_wheel_profile(table("half.csv", first_half))
    second_half = yz[len(yz) // 2:]
    with pytest.raises(ConfigError, match="Is the file cut or partial"):
        load_wheel_profile(table("half2.csv", second_half))


def test_self_intersecting_profile_is_an_error():
    from contact.profile_io import _first_crossing, validate_points

    t = np.linspace(0.0, 1.0, 40)
    y, z = 0.06 * t, 0.01 * np.sin(6 * t)
    assert _first_crossing(y, z) is None
    validate_points(y, z, "ok")
    # a loop: the curve comes back across itself (a figure of eight in the middle)
    loop_y = np.r_[y[:20], y[19] - 0.004, y[19] - 0.004, y[19] + 0.002, y[20:] + 0.003]
    loop_z = np.r_[z[:20], z[19] + 0.002, z[19] - 0.003, z[19] + 0.001, z[20:]]
    with pytest.raises(ConfigError, match="crosses itself|not monotonic|turns back"):
        validate_points(loop_y, loop_z, "loop.csv", np.arange(len(loop_y)) + 1)
    # an independent oracle for the crossing test: two segments known to cross
    assert _first_crossing(np.array([0.0, 1.0, 1.0, 0.5, 0.5]), np.array([0.0, 0.0, 1.0, 1.0, -1.0])) == (0, 3)


def test_rail_profile_without_gauge_corner_is_an_error(tmp_path):
    from contact.profile_io import read_simpack
    from contact.profiles import load_rail_profile

    raw = read_simpack(DATA / "MBench_UIC60_v3.prr")
    keep = raw.y >= 0.0  # the field-side half of the head only
    p = tmp_path / "field_half.csv"
    p.write_text("".join(f"{float(a) * 1e3!r},{float(b) * 1e3!r}\n" for a, b in zip(raw.y[keep], raw.z[keep])))
    with pytest.raises(ConfigError, match="Is the file cut or partial"):
        load_rail_profile(p)


# ---------------------------------------------------------------------------------------------- CLI bad inputs

def _vehicle_file(tmp_path: Path, wheel_profile: Path) -> Path:
    src = ROOT / "vehicle_mbs" / "data" / "manchester_passenger_iberian.toml"
    text = src.read_text()
    assert 'wheel_profile = "S1002"' in text
    p = tmp_path / "vehicle.toml"
    p.write_text(text.replace('wheel_profile = "S1002"', f'wheel_profile = "{wheel_profile}"'))
    return p


@pytest.mark.parametrize("case", ["missing_rail", "missing_wheel", "noise_rail", "cut_rail", "half_wheel",
                                  "wheel_cell", "obs_off_mesh"])
def test_bad_input_files_exit_2_naming_the_file_and_write_nothing(case, tmp_path, capsys):
    inputs = tmp_path / "inputs"
    inputs.mkdir()
    rail = inputs / "rail.prr"
    kw = {}
    if case == "missing_rail":
        kw["append"], expect = f'\n[vehicle.contact]\nrail_profile = "{inputs / "missing.prr"}"\n', "missing.prr"
    elif case == "missing_wheel":
        veh = _vehicle_file(inputs, inputs / "missing.prw")
        kw["replace"] = {'file = "manchester_passenger_iberian"': f'file = "{veh}"'}
        expect = "missing.prw: profile file not found"
    elif case == "noise_rail":
        rail.write_bytes(os.urandom(3000))
        kw["append"], expect = f'\n[vehicle.contact]\nrail_profile = "{rail}"\n', "rail.prr: not a text file"
    elif case == "cut_rail":
        _cut(DATA / "MBench_UIC60_v3.prr", rail, 300, "  +1.2")
        kw["append"], expect = f'\n[vehicle.contact]\nrail_profile = "{rail}"\n', "rail.prr:301: a point line"
    elif case == "half_wheel":  # a .prw cut at a line boundary: was half a profile, failing much later
        wheel = _cut(DATA / "MBench_S1002_v3.prw", inputs / "half.prw", 240)
        veh = _vehicle_file(inputs, wheel)
        kw["replace"] = {'file = "manchester_passenger_iberian"': f'file = "{veh}"'}
        expect = "half.prw:240: the file ends without 'point.end'"
    elif case == "wheel_cell":
        yz = _s1002_points()
        rows = [f"{float(a)!r},{float(b)!r}\n" for a, b in yz]
        rows[20] = "3.0,x7\n"
        wheel = inputs / "wheel.csv"
        wheel.write_text("y,z\n" + "".join(rows))
        veh = _vehicle_file(inputs, wheel)
        kw["replace"] = {'file = "manchester_passenger_iberian"': f'file = "{veh}"'}
        expect = "wheel.csv:22: row '3.0,x7' is not numeric"
    else:
        kw["replace"] = {"observation_points = [180.0, 350.0]   # m: straight, mid curve":
                         "observation_points = [180.0, 1000.0]"}
        expect = "simplified.observation_points contains 1000 m, outside the meshed track"
    scn = scenario(inputs, **kw)
    before = snapshot(tmp_path)
    out = tmp_path / "out"
    code, err = run_cli(capsys, scn, "--out", out, "--only", "realistic" if case != "obs_off_mesh" else "simplified")
    assert code == 2, err
    assert expect in err and "Traceback" not in err
    assert not out.exists() and snapshot(tmp_path) == before


def test_out_naming_a_regular_file_exits_2_and_leaves_it(tmp_path, capsys):
    f = tmp_path / "results.txt"
    f.write_text("precious")
    code, err = run_cli(capsys, SHORT, "--out", f, "--only", "simplified")
    assert code == 2 and "exists and is not a folder" in err and f.read_text() == "precious"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["results.txt"]


@pytest.mark.parametrize("argv", [("mesh", SHORT), ("geometry", SHORT), ("contact-table",), ("vehicle", SHORT),
                                  ("simplified", SHORT), ("geometry", SHORT, "sub")])
def test_every_command_refuses_an_out_naming_a_file_with_exit_2(argv, tmp_path, capsys):
    f = tmp_path / "results.txt"
    f.write_text("precious")
    *argv, sub = argv if argv[-1] == "sub" else (*argv, None)
    out = f / sub if sub else f  # the file itself, or a folder below it
    code = main([*map(str, argv), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2, err
    assert f"{out}: exists and is not a folder" in err or f"{out}: a part of it is not a folder" in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1
    assert f.read_text() == "precious" and sorted(os.listdir(tmp_path)) == ["results.txt"]


# ------------------------------------------------------------------------------- output folder: links, stale runs

def test_open_new_never_follows_a_link_and_replaces_a_regular_file(tmp_path):
    target = tmp_path / "bashrc"
    target.write_text("keep me")
    link = tmp_path / "track.log"
    link.symlink_to(target)
    with pytest.raises(UnsafeOutputError, match="track.log: is a symbolic link"):
        open_new(link)
    dangling = tmp_path / "new.log"
    dangling.symlink_to(tmp_path / "not-yet")
    with pytest.raises(UnsafeOutputError):
        open_new(dangling)
    assert target.read_text() == "keep me" and not (tmp_path / "not-yet").exists()
    plain = tmp_path / "plain.txt"
    plain.write_text("old")
    with open_new(plain, "w") as fh:
        fh.write("new")
    assert plain.read_text() == "new"


def test_log_writer_and_track_log_refuse_a_placed_link(tmp_path):
    from cosim.log import LogWriter
    from cosim.runner import free_port, run_two_process
    from cosim.schemes import CouplingSettings
    from cosim.toy import ToyParams
    from cosim.transport_zenoh import ZenohSettings

    target = tmp_path / "victim"
    target.write_text("keep me")
    (tmp_path / "run.mcap").symlink_to(target)
    with pytest.raises(UnsafeOutputError):
        LogWriter(tmp_path / "run.mcap", {})
    run = tmp_path / "run"
    run.mkdir()
    (run / "track.log").symlink_to(target)
    with pytest.raises(UnsafeOutputError, match="track.log: is a symbolic link"):
        run_two_process("cosim.toy:make_vehicle", "cosim.toy:make_track", ToyParams(),
                        CouplingSettings(macro_step=1e-4, duration=1e-3), run, ZenohSettings(port=free_port()))
    assert target.read_text() == "keep me"


def test_run_into_a_folder_with_a_link_exits_2_and_changes_nothing(tmp_path, capsys):
    target = tmp_path / "victim"
    target.write_text("keep me")
    out = tmp_path / "out"
    (out / "simplified").mkdir(parents=True)
    (out / "run_scenario.json").write_text(json.dumps({"sha256": "x"}))
    (out / "simplified" / "displacements.csv").symlink_to(target)
    before = snapshot(tmp_path)
    code, err = run_cli(capsys, SHORT, "--out", out, "--only", "simplified")
    assert code == 2 and "a symbolic link inside the output folder" in err
    assert snapshot(tmp_path) == before
    with pytest.raises(UnsafeOutputError):
        check_output_tree(out)


def test_run_refuses_another_scenarios_folder_and_a_foreign_folder(tmp_path, capsys):
    from scenarios.config import load_scenario
    from scenarios.runner import prepare_output

    other = scenario(tmp_path, append="\n# another scenario: other bytes, other sha256\n", name="other.toml")
    out = tmp_path / "out"
    prepare_output(out, load_scenario(other), ("simplified",))
    (out / "simplified").mkdir()
    (out / "simplified" / "simplified.mcap").write_bytes(b"an earlier run")
    before = snapshot(tmp_path)
    code, err = run_cli(capsys, SHORT, "--out", out, "--only", "simplified")
    assert code == 2 and "holds the results of another scenario" in err and "other.toml" in err
    assert snapshot(tmp_path) == before
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "thesis.tex").write_text("x")
    code, err = run_cli(capsys, SHORT, "--out", foreign)
    assert code == 2 and "holds no railcosim run" in err and sorted(os.listdir(foreign)) == ["thesis.tex"]


def test_rerun_of_the_same_scenario_moves_the_modes_results_aside(tmp_path):
    from scenarios.config import load_scenario
    from scenarios.runner import STAMP, prepare_output

    scn = load_scenario(SHORT)
    out = tmp_path / "out"
    id1 = prepare_output(out, scn, ("simplified", "coupled"))
    for m in ("simplified", "coupled", "report"):
        (out / m).mkdir()
        (out / m / "x").write_text(m)
    id2 = prepare_output(out, scn, ("coupled",))
    assert id1 != id2 and json.loads((out / STAMP).read_text())["run_id"] == id2
    assert (out / "simplified" / "x").read_text() == "simplified"  # not re-run: kept
    assert not (out / "coupled").exists() and (out / "coupled.previous" / "x").read_text() == "coupled"
    assert not (out / "report").exists() and (out / "report.previous" / "x").read_text() == "report"


def _toy_log(path: Path, sha: str | None, *, fail: bool = False, t_end: float = 0.5):
    from cosim.log import LogWriter

    extra = {"mode": {"mode": "simplified"}}
    if sha:
        extra["run"] = {"scenario_sha256": sha, "run_id": "r"}
    try:
        with LogWriter(path, {"toy": 1}, extra_metadata=extra) as w:
            for k in range(6):
                w.write("/track/observation", k * t_end / 5, {"t": k * t_end / 5, "s": [1.0], "vertical": [[0.0, 0.0]],
                                                               "lateral": [[0.0, 0.0]]})
            if fail:
                raise RuntimeError("the FE solver blew up")
    except RuntimeError:
        pass
    return path


def test_a_failed_rerun_never_reports_the_previous_runs_log(tmp_path, capsys):
    """The issue's case: after a failed coupled run the report was rebuilt from the previous run's cosim.mcap."""
    from scenarios.config import load_scenario
    from scenarios.report import collect_records
    from scenarios.runner import prepare_output

    scn = load_scenario(SHORT)
    out = tmp_path / "out"
    prepare_output(out, scn, ("coupled",))
    _toy_log(out / "coupled" / "cosim.mcap", scn.sha256)  # the first run: finished, this scenario
    prepare_output(out, scn, ("coupled",))  # the re-run starts: the old results go aside ...
    assert (out / "coupled.previous" / "cosim.mcap").is_file() and not (out / "coupled").exists()
    # ... and fails before its log exists (the track died during setup): the old log is not taken
    assert collect_records(out, None, modes=("coupled",), scenario_sha256=scn.sha256) == ([], [])
    _toy_log(out / "coupled" / "cosim.mcap", scn.sha256, fail=True)  # ... or fails half-way: left out, said so
    capsys.readouterr()
    assert collect_records(out, None, modes=("coupled",), scenario_sha256=scn.sha256) == ([], [])
    err = capsys.readouterr().err
    assert "report: coupled left out" in err and "aborted: RuntimeError: the FE solver blew up" in err, err

    from scenarios.report import check_log

    sha = "a" * 64
    assert check_log(_toy_log(tmp_path / "ok.mcap", sha), sha) is None
    assert "another scenario" in check_log(_toy_log(tmp_path / "other.mcap", "b" * 64), sha)
    assert "no scenario hash" in check_log(_toy_log(tmp_path / "old.mcap", None), sha)
    why = check_log(_toy_log(tmp_path / "failed.mcap", sha, fail=True), sha)
    assert why == "aborted: RuntimeError: the FE solver blew up"


# ------------------------------------------------------------------------------------------------ end records

def test_every_log_says_how_it_ended_and_plot_warns_up_to_when(tmp_path, capsys):
    from cosim.logproc import ProcessLogWriter
    from cosim.logread import end_record, read_log
    from cosim.tools import inspect

    sha = "c" * 64
    ok = read_log(_toy_log(tmp_path / "ok.mcap", sha))
    assert end_record(ok) == {"status": "finished", "reason": "", "t_last_s": 0.5}
    bad_path = _toy_log(tmp_path / "failed.mcap", sha, fail=True, t_end=0.3)
    end = end_record(read_log(bad_path))
    assert end["status"] == "aborted" and end["reason"] == "RuntimeError: the FE solver blew up"
    assert end["t_last_s"] == pytest.approx(0.3, rel=1e-12)
    assert inspect(bad_path)["end"]["status"] == "aborted"
    with pytest.raises(KeyboardInterrupt):
        with ProcessLogWriter(tmp_path / "proc.mcap", {"toy": 1}) as w:
            w.write("/cosim/coupling", 0.25, {"t": 0.25, "step": 1, "iterations": 1, "residuals": []})
            raise KeyboardInterrupt
    assert end_record(read_log(tmp_path / "proc.mcap"))["reason"] == "interrupted (Ctrl-C)"
    # a log whose writer was killed: cut it before its summary
    raw = (tmp_path / "ok.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(raw[: len(raw) // 2])
    assert end_record(read_log(cut))["status"] in ("truncated", "not closed")
    capsys.readouterr()
    assert main(["plot", str(bad_path), "--out", str(tmp_path / "plots")]) == 0
    err = capsys.readouterr().err
    assert "failed.mcap is aborted (RuntimeError: the FE solver blew up); its data go up to t = 0.3 s" in err
    assert main(["inspect", str(cut)]) == 0
    assert json.loads(capsys.readouterr().out)["end"]["status"] in ("truncated", "not closed")
    assert main(["plot", str(cut), "--out", str(tmp_path / "plots_cut")]) == 0
    err = capsys.readouterr().err
    assert "cut.mcap is truncated" in err or "cut.mcap is not closed" in err, err
    assert "its data go up to t = " in err
    assert main(["plot", str(tmp_path / "ok.mcap"), "--out", str(tmp_path / "plots2")]) == 0
    assert "warning" not in capsys.readouterr().err


def test_replay_of_an_aborted_log_warns(tmp_path, capsys):
    from cosim.errors import CosimTimeout
    from cosim.runner import free_port
    from cosim.tools import replay
    from cosim.transport_zenoh import ZenohSettings

    bad = _toy_log(tmp_path / "failed.mcap", "d" * 64, fail=True, t_end=0.2)
    with pytest.raises(CosimTimeout, match="no subscriber"):  # nobody listens; the warning comes first
        replay(bad, rate=0, settings=ZenohSettings(port=free_port()), wait_subscriber=0.1)
    assert "its data go up to t = 0.2 s" in capsys.readouterr().err
    raw = _toy_log(tmp_path / "ok.mcap", "d" * 64).read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(raw[: len(raw) // 2])  # a log whose writer was killed
    with pytest.raises(CosimTimeout, match="no subscriber"):
        replay(cut, rate=0, settings=ZenohSettings(port=free_port()), wait_subscriber=0.1)
    err = capsys.readouterr().err
    assert ("cut.mcap is truncated" in err or "cut.mcap is not closed" in err) and "its data go up to t = " in err


def test_ctrl_c_ends_a_run_with_one_line_exit_130_and_aborted_logs(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    from cosim.logread import end_record, read_log

    out = tmp_path / "out"
    p = subprocess.Popen([sys.executable, "-m", "scenarios.cli", "run", str(SHORT), "--out", str(out), "--only",
                          "realistic", "--no-progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         cwd=ROOT, env=dict(os.environ, PYTHONPATH=str(ROOT)),
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    log = out / "realistic" / "extract" / "loads.mcap"
    t0 = time.monotonic()
    while not log.exists() and p.poll() is None and time.monotonic() - t0 < 300:
        time.sleep(0.1)

    def has_data() -> bool:  # the log (read as it grows) holds a message: the vehicle's time stepping runs
        try:
            return end_record(read_log(log))["t_last_s"] is not None
        except Exception:  # not even its header yet
            return False

    # inside the vehicle's time stepping (exudyn and its Python callbacks), however slow the machine is
    while p.poll() is None and not has_data() and time.monotonic() - t0 < 600:
        time.sleep(0.25)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert err.strip().splitlines() == ["railcosim run: interrupted (Ctrl-C); the logs written so far are closed "
                                        "and marked aborted"]
    end = end_record(read_log(log))
    assert end["status"] == "aborted" and end["reason"] == "interrupted (Ctrl-C)" and end["t_last_s"] > 0
    assert json.loads((out / "run_summary.json").read_text())["modes"]["realistic"]["status"] == "interrupted"


def test_cosim_subcommands_check_inputs_before_creating_their_folder(tmp_path, capsys):
    rail = tmp_path / "rail.prr"
    _cut(DATA / "MBench_UIC60_v3.prr", rail, 200)
    scn = scenario(tmp_path, append=f'\n[vehicle.contact]\nrail_profile = "{rail}"\n')
    out = tmp_path / "x"
    assert main(["extract", str(scn), "--out", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "rail.prr:200: the file ends without 'point.end'" in err and not out.exists()
    f = tmp_path / "file"
    f.write_text("keep")
    assert main(["extract", str(SHORT), "--out", str(f), "--quiet", "--duration", "0.001"]) == 2
    assert "exists and is not a folder" in capsys.readouterr().err and f.read_text() == "keep"


def test_a_folder_of_an_earlier_railcosim_version_is_taken_by_its_run_summary(tmp_path):
    from scenarios.config import load_scenario
    from scenarios.runner import prepare_output

    scn = load_scenario(SHORT)
    out = tmp_path / "old"
    (out / "simplified").mkdir(parents=True)
    (out / "run_summary.json").write_text(json.dumps({"scenario": str(SHORT), "sha256": scn.sha256}))
    prepare_output(out, scn, ("simplified",))
    assert (out / "simplified.previous").is_dir() and (out / "run_scenario.json").is_file()
    (out / "run_scenario.json").unlink()
    (out / "run_summary.json").write_text(json.dumps({"scenario": "x.toml", "sha256": "0" * 64}))
    with pytest.raises(ConfigError, match="holds the results of another scenario"):
        prepare_output(out, scn, ("simplified",))

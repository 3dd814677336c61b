"""``railcosim sweep --scheduler`` against a real dask.distributed scheduler and worker started as separate
processes (the ``dask scheduler`` / ``dask worker`` command lines), with the cheap ``vehicle`` analysis on a very
short run: the table and plots, and a second run skips the done points (default suite); a point run alone gives
bit for bit the sweep's result, and a point that fails (its folder cannot be made) is reported without stopping the
others and runs on the next invocation (slow-marked: 3 more point runs, ~3 min on the loaded 2-core machine)."""

from __future__ import annotations

import json
import os
import socket
import ssl
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from scenarios.cli import main
from scenarios.sweep_config import load_sweep

ROOT = Path(__file__).resolve().parents[1]

SWEEP = f'''
name = "tiny"
base = "{ROOT / "scenarios" / "suburban-short.toml"}"
analyses = ["vehicle"]
quantities = ["YQ_max", "YQ_q", "sumY_max", "Q_max", "dQ_Q0_max"]

[set]
"vehicle.run.s_start" = 200.0
"vehicle.run.t_end" = 0.02
"vehicle.solver.settle_time" = 0.02

[[parameter]]
key = "vehicle.run.speed"
values = VALUES
label = "speed (km/h)"
scale = 3.6

[assessment]
window = 0.1   # m: the 0.2-0.3 m run is shorter than EN 14363's 2 m
step = 0.05
'''


@pytest.fixture(scope="module")
def scheduler(tmp_path_factory):
    d = tmp_path_factory.mktemp("dask")
    sched_file = d / "scheduler.json"
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    logs = [open(d / "scheduler.log", "wb"), open(d / "worker.log", "wb")]  # noqa: SIM115 (closed below)
    procs = [subprocess.Popen([sys.executable, "-m", "dask", "scheduler", "--host", "127.0.0.1", "--port", "0",
                               "--dashboard-address", ":0", "--scheduler-file", str(sched_file)],
                              stdout=logs[0], stderr=subprocess.STDOUT, env=env)]
    try:
        t0, address = time.monotonic(), None
        while address is None and time.monotonic() - t0 < 120:
            time.sleep(0.2)
            try:  # the scheduler writes the file when it listens; it may be seen half-written
                address = json.loads(sched_file.read_text())["address"]
            except (OSError, ValueError, KeyError):
                pass
        assert address, f"the dask scheduler did not start: {(d / 'scheduler.log').read_text()[-2000:]}"
        procs.append(subprocess.Popen([sys.executable, "-m", "dask", "worker", address, "--nworkers", "1",
                                       "--nthreads", "1", "--no-dashboard", "--local-directory", str(d)],
                                      stdout=logs[1], stderr=subprocess.STDOUT, env=env))
        from dask.distributed import Client

        with Client(address, timeout=60) as c:
            c.wait_for_workers(1, timeout=120)
        yield address
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in reversed(procs):
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
        for fh in logs:
            fh.close()


def _sweep(tmp_path: Path, values: str, name: str = "tiny.toml") -> Path:
    p = tmp_path / name
    p.write_text(SWEEP.replace("VALUES", values))
    return p


def _first_sweep(scheduler, tmp_path, capsys):
    out = tmp_path / "out"
    f = _sweep(tmp_path, "[10.0, 12.0]")
    assert main(["sweep", str(f), "--out", str(out), "--scheduler", scheduler]) == 0
    log = capsys.readouterr().out
    assert "Dask dashboard http" in log and "2 to run" in log
    return f, out


def test_sweep_on_a_dask_scheduler_and_resumed(scheduler, tmp_path, capsys):
    import pyarrow.parquet as pq

    f, out = _first_sweep(scheduler, tmp_path, capsys)
    rows = pq.read_table(out / "results.parquet").to_pylist()
    assert [r["status"] for r in rows] == ["ok", "ok"] and [r["vehicle.run.speed"] for r in rows] == [10.0, 12.0]
    csv_head = (out / "results.csv").read_text().splitlines()[0]
    assert '"YQ_max"' in csv_head and '"YQ_limit"' in csv_head and '"sumY_limit"' in csv_head
    for r in rows:
        # on the straight: small quotients, the wheels carry about their static load M g / 8 = 54.5 kN
        assert 0.0 <= abs(r["YQ_max"]) < 0.1 and r["YQ_limit"] == pytest.approx(1.2003, abs=1e-4)
        assert 40e3 < r["Q_max"] < 70e3 and r["dQ_Q0_max"] < 0.3
        assert r["sumY_limit"] == pytest.approx(10e3 + 2 * 44482.0 * 9.81 / 8 / 3, rel=1e-9)
    assert (out / "plots" / "YQ_max_vs_vehicle_run_speed.png").is_file()
    for p in load_sweep(f).points:
        pj = json.loads((out / "points" / p.id / "point.json").read_text())
        assert pj["status"] == "ok" and pj["hash"] == p.hash and pj["pid"] != os.getpid()  # ran in the worker
    # resumed: nothing to run, no cluster needed
    assert main(["sweep", str(f), "--out", str(out), "--scheduler", scheduler]) == 0
    assert "2 already done, 0 to run" in capsys.readouterr().out


@pytest.mark.slow
def test_a_point_alone_is_bitwise_and_a_failed_point_does_not_stop_the_others(scheduler, tmp_path, capsys):
    import pyarrow.parquet as pq

    f, out = _first_sweep(scheduler, tmp_path, capsys)
    # a point run alone (railcosim vehicle on the point's scenario file) is the sweep's point, bit for bit
    pts = load_sweep(f).points
    pdir = out / "points" / pts[0].id
    assert main(["vehicle", str(pdir / "scenario.toml"), "--out", str(tmp_path / "alone"), "--no-progress"]) == 0
    with np.load(pdir / "vehicle" / "results.npz") as a, np.load(tmp_path / "alone" / "results.npz") as b:
        assert a["wheels"].tobytes() == b["wheels"].tobytes() and a["bodies"].tobytes() == b["bodies"].tobytes()

    # two more points, one of which cannot make its folder: it fails, the other runs, the done ones are skipped
    f2 = _sweep(tmp_path, "[10.0, 12.0, 14.0, 16.0]", "more.toml")
    pts2 = load_sweep(f2).points
    blocked = out / "points" / pts2[2].id
    blocked.write_text("in the way")
    assert main(["sweep", str(f2), "--out", str(out), "--scheduler", scheduler]) == 1
    log = capsys.readouterr().out
    assert "2 already done, 2 to run" in log and f"failed point {pts2[2].id}" in log
    rows = {r["vehicle.run.speed"]: r for r in pq.read_table(out / "results.parquet").to_pylist()}
    assert rows[14.0]["status"] == "failed" and "FileExistsError" in rows[14.0]["error"]
    assert rows[16.0]["status"] == "ok" and np.isfinite(rows[16.0]["YQ_max"])
    assert np.isnan(rows[14.0]["YQ_max"])
    # the next invocation runs the failed point only
    blocked.unlink()
    assert main(["sweep", str(f2), "--out", str(out), "--scheduler", scheduler]) == 0
    assert "3 already done, 1 to run" in capsys.readouterr().out
    rows = pq.read_table(out / "results.parquet").to_pylist()
    assert [r["status"] for r in rows] == ["ok"] * 4


def _pwn(marker: str) -> str:
    Path(marker).write_text("code of another process ran")
    return "ran"


def test_local_cluster_runs_only_the_code_of_a_client_with_its_certificate(tmp_path):
    """Dask runs whatever pickled function a client submits: the local cluster of ``railcosim sweep`` speaks TLS
    with a certificate made for the run (loopback only), so another local process can neither connect over TCP
    nor with a certificate of its own, and its function never runs; the sweep's own client works."""
    from dask.distributed import Client
    from distributed.security import Security

    from scenarios.sweep import _client

    marker = tmp_path / "marker"
    client, cluster = _client(1, None)
    try:
        addr = cluster.scheduler_address
        assert addr.startswith("tls://127.0.0.1:") and client.dashboard_link.startswith("http://127.0.0.1:")
        assert client.submit(len, "abc").result(timeout=120) == 3  # the sweep's own client
        for a, sec in ((addr.replace("tls://", "tcp://"), None), (addr, Security.temporary())):
            try:
                intruder = Client(a, security=sec, timeout=5)
            except (OSError, TimeoutError):  # refused (plain TCP; TLS with another certificate)
                pass
            else:  # pragma: no cover - the failure this test exists for
                result = intruder.submit(_pwn, str(marker)).result(timeout=30)
                intruder.close()
                pytest.fail(f"{a}: an intruder without the run's certificate connected and ran code ({result})")
        # an intruder that does not check the scheduler's certificate and shows its own: the scheduler (mutual
        # TLS) refuses it, it never gets a byte of the Dask protocol
        host, port = addr[len("tls://"):].rsplit(":", 1)

        def first_bytes(sec, name) -> bytes:
            """What the scheduler sends (its handshake, at once) to a TLS peer showing ``sec``'s certificate."""
            cert, key = tmp_path / f"{name}.crt", tmp_path / f"{name}.pem"
            cert.write_text(sec.tls_client_cert)
            key.write_text(sec.tls_client_key)
            ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_CLIENT)
            ctx.check_hostname, ctx.verify_mode = False, ssl.CERT_NONE
            ctx.load_cert_chain(cert, key)
            with socket.create_connection((host, int(port)), timeout=10) as raw:
                try:
                    with ctx.wrap_socket(raw) as tls:
                        return tls.recv(1024)
                except (ssl.SSLError, ConnectionError):
                    return b""

        assert first_bytes(client.security, "own") != b""  # the control: the run's certificate is answered
        assert first_bytes(Security.temporary(), "intruder") == b""
        assert not marker.exists()
    finally:
        client.close()
        cluster.close()

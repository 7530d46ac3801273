"""latcosim sweep on real runs: the local pool, a real Dask cluster, resuming, failures.

Every point is a real ``latcosim run`` subprocess with libsumo: 3 vehicles, one lap of the
test track at a 0.1 s step (about 4 s per run).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from tests.integration.conftest import EXPERIMENTS

SHORT = """
[set]
"platoon.vehicles" = 3
"simulation.step" = 0.1
"""

FOUR = f"""
[grid]
"platoon.speed" = [10.0, 12.0]
"controller.k_lp" = [[-0.04], [0.02]]
{SHORT}"""

NORMS = ["l2_e_lat", "l2_e", "max_abs_e_lat", "ratio_e_lat", "ratio_e"]


def sweep_file(folder: Path, body: str, name: str = "sweep.toml") -> Path:
    file = folder / name
    file.write_text(f'base = "{EXPERIMENTS / "paper_lfp.toml"}"\nout = "out"\n{body}')
    return file


def latcosim(*args, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "latcosim.cli", *map(str, args)],
                          check=False, capture_output=True, text=True, timeout=timeout)


def done(folder: Path) -> dict[str, dict]:
    return {f.parent.name: json.loads(f.read_text())
            for f in (folder / "runs").glob("*/done.json")}


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    folder = tmp_path_factory.mktemp("sweep_local")
    file = sweep_file(folder, FOUR)
    return latcosim("sweep", file, "--workers", "2", "--quiet"), file, folder / "out"


def test_local_sweep_writes_one_row_per_point_and_vehicle(local_sweep):
    result, _, out = local_sweep
    assert result.returncode == 0, result.stderr
    assert "4 ran, 0 skipped (done before), 0 failed" in result.stdout
    summary = pd.read_csv(out / "sweep_summary.csv")
    assert list(summary.columns[:6]) == ["platoon.speed", "controller.k_lp", "seed", "hash",
                                         "status", "error"]
    assert summary["hash"].nunique() == 4 and len(summary) == 12
    assert set(zip(summary["platoon.speed"], summary["controller.k_lp"])) == {
        (10.0, -0.04), (10.0, 0.02), (12.0, -0.04), (12.0, 0.02)}
    assert (summary["status"] == "ok").all() and (summary["seed"] == 42).all()
    assert np.isfinite(summary[["l2_e_lat", "l2_e", "max_abs_e_lat"]].to_numpy()).all()
    definition = json.loads((out / "sweep.json").read_text())
    assert [p["hash"] for p in definition["points"]] == list(summary["hash"].unique())
    assert definition["versions"]["latcosim"]
    for digest, rows in summary.groupby("hash"):
        run = out / "runs" / digest
        own = pd.read_csv(run / "summary.csv")
        meta = json.loads((run / "meta.json").read_text())
        config = meta["config"]
        first = rows.iloc[0]
        assert config["platoon"]["speed"] == first["platoon.speed"]
        assert config["controller"]["k_lp"] == [first["controller.k_lp"]]
        assert config["platoon"]["vehicles"] == 3 and config["simulation"]["step"] == 0.1
        assert list(rows["vehicle"]) == list(own["vehicle"])
        for column in NORMS:
            np.testing.assert_array_equal(rows[column].to_numpy(), own[column].to_numpy())
        assert (rows["max_ratio_e_lat"] == own["ratio_e_lat"].max()).all()
        assert (rows["string_stable_e_lat"] == meta["string_stable"]["e_lat"]).all()
        assert (rows["string_stable_e"] == meta["string_stable"]["e"]).all()
        assert (run / "stderr.txt").is_file()
        assert json.loads((run / "done.json").read_text())["status"] == "ok"


def test_plot_of_a_sweep_folder_draws_the_verdict_map(local_sweep, tmp_path):
    _, _, out = local_sweep
    result = latcosim("plot", out, "--out", tmp_path)
    assert result.returncode == 0, result.stderr
    written = [Path(line) for line in result.stdout.split()]
    assert tmp_path / "verdict_e_lat.png" in written
    assert all(path.stat().st_size > 10_000 for path in written)


def test_dask_cluster_gives_the_same_norms_as_the_local_pool(local_sweep, tmp_path):
    from distributed import Client, LocalCluster

    _, file, local_out = local_sweep
    out = tmp_path / "dask"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster) as client:
        result = latcosim("sweep", file, "--out", out, "--scheduler", cluster.scheduler_address,
                          "--quiet")
        worker_pids = set(client.run(os.getpid).values())
    assert result.returncode == 0, result.stderr
    assert "4 ran, 0 skipped" in result.stdout
    records = done(out)
    assert len(records) == 4
    assert {r["pid"] for r in records.values()} <= worker_pids  # supervised on the workers
    assert {r["pid"] for r in records.values()} != {os.getpid()}
    local = pd.read_csv(local_out / "sweep_summary.csv")
    remote = pd.read_csv(out / "sweep_summary.csv")
    assert list(local["hash"]) == list(remote["hash"])  # the output folder is not identity
    for column in NORMS + ["max_ratio_e_lat"]:
        np.testing.assert_array_equal(local[column].to_numpy(), remote[column].to_numpy())


def test_an_interrupted_sweep_resumes_with_what_is_left(tmp_path):
    body = f'[grid]\n"platoon.speed" = [10.0, 11.0, 12.0]\n{SHORT}'
    file = sweep_file(tmp_path, body)
    out = tmp_path / "out"
    process = subprocess.Popen(
        [sys.executable, "-m", "latcosim.cli", "sweep", str(file), "--workers", "1", "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while not done(out) and time.monotonic() < deadline and process.poll() is None:
        time.sleep(0.2)
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=120)
    assert process.returncode == 130, stderr
    assert "Traceback" not in stderr and "interrupted" in stderr
    first = done(out)
    assert 1 <= len(first) < 3
    assert f"{len(first)} ran, 0 skipped" in stdout
    summary = pd.read_csv(out / "sweep_summary.csv")
    assert set(summary["hash"]) == set(first)  # what finished, and only that
    mtimes = {h: (out / "runs" / h / "done.json").stat().st_mtime_ns for h in first}

    again = latcosim("sweep", file, "--workers", "1", "--quiet")
    assert again.returncode == 0, again.stderr
    assert f"{3 - len(first)} ran, {len(first)} skipped" in again.stdout
    assert {h: (out / "runs" / h / "done.json").stat().st_mtime_ns for h in first} == mtimes
    assert pd.read_csv(out / "sweep_summary.csv")["hash"].nunique() == 3

    redo = min(done(out))
    (out / "runs" / redo / "done.json").unlink()
    third = latcosim("sweep", file, "--workers", "1", "--quiet")
    assert third.returncode == 0 and "1 ran, 2 skipped" in third.stdout
    assert (out / "runs" / redo / "done.json").is_file()


def test_a_failing_point_is_recorded_and_the_others_run(tmp_path):
    body = ('[[points]]\n"platoon.spacing" = 20.0\n'
            '[[points]]\n"platoon.spacing" = 700.0\n'      # longer than the circuit: fails
            '[[points]]\n"simulation.max_time" = 5.0\n'    # ends before the lap: incomplete
            + SHORT)
    result = latcosim("sweep", sweep_file(tmp_path, body), "--workers", "2", "--quiet")
    assert result.returncode == 1, result.stderr
    assert "3 ran, 0 skipped (done before), 1 failed, 1 incomplete" in result.stdout
    summary = pd.read_csv(tmp_path / "out" / "sweep_summary.csv")
    assert list(summary.columns[:2]) == ["platoon.spacing", "simulation.max_time"]
    ok = summary[summary["status"] == "ok"]
    assert len(ok) == 3 and np.isfinite(ok["l2_e_lat"]).all()
    assert (ok["platoon.spacing"] == 20.0).all() and (ok["simulation.max_time"] == 0.0).all()
    failed = summary[summary["status"] == "failed"]
    assert len(failed) == 1 and failed.iloc[0]["platoon.spacing"] == 700.0
    assert "longer than the circuit" in failed.iloc[0]["error"]
    incomplete = summary[summary["status"] == "incomplete"]
    assert len(incomplete) >= 1 and "time limit" in incomplete.iloc[0]["error"]
    stderr = (tmp_path / "out" / "runs" / failed.iloc[0]["hash"] / "stderr.txt").read_text()
    assert "longer than the circuit" in stderr

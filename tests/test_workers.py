"""sweep and fit on several processes and on a Dask cluster: the same bytes out as one
worker, whatever the split; a cluster worker killed mid-sweep still leaves every row
exactly once. The cluster is a real LocalCluster (a scheduler in this process, each
worker a process of its own), reached by `avoidctl ... --scheduler ADDRESS` as a user
reaches one."""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import random
import select
import signal
import socket
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from test_fit import TRUE, make_trials, overrides_of, write_table

from conftest import EXAMPLES, run_cli
from harness import start

distributed = pytest.importorskip("distributed")
dask = pytest.importorskip("dask")

GRID = ["--param", "friend.tolerance=0.6:1.2:0.2", "--param", "decay=0.5,0.7,0.9"]  # 4 x 3


def walk(path: Path, frames: int, seed: int) -> Path:
    """A hand wandering near and far, with blank readings now and then."""
    rng = random.Random(seed)
    d, lines = 200.0, []
    for _ in range(frames):
        d = min(max(d + rng.gauss(0, 8), 3.0), 400.0)
        lines.append("" if rng.random() < 0.02 else f"{d:.1f}")
    path.write_text("distance_cm\n" + "\n".join(lines) + "\n")
    return path


@pytest.fixture(scope="module")
def cluster() -> Iterator[Any]:
    """Two worker processes, one thread each, and a scheduler in this process."""
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
    ) as local:
        yield local


def sweep(*args: str, cwd: Path) -> str:
    done = run_cli("sweep", *args, "-r", "friend", *GRID, cwd=cwd)
    assert done.returncode == 0, done.stderr
    return done.stdout


def test_sweep_writes_the_same_bytes_on_any_number_of_workers_and_a_cluster(
    tmp_path: Path, cluster: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    logs = [
        str(EXAMPLES / "friend_hand_stays.csv"),
        str(walk(tmp_path / "walk.csv", 3000, seed=1)),
        str(EXAMPLES / "approach_retreat_glitches.csv"),
    ]
    one = sweep(*logs, "--workers", "1", cwd=tmp_path)
    rows = list(csv.DictReader(io.StringIO(one)))
    assert (
        len(rows) == 12 * 3
        and len({(r["friend.tolerance"], r["decay"], r["log"]) for r in rows}) == 36
    )
    assert len({r["first_avoid_frame"] for r in rows}) > 2, "combinations that differ"
    assert sweep(*logs, "--workers", "2", cwd=tmp_path) == one
    # one log: its combinations cut in three slices, put back in order
    single = sweep(logs[1], "--workers", "1", cwd=tmp_path)
    assert sweep(logs[1], "--workers", "3", cwd=tmp_path) == single
    assert sweep(logs[1], "--workers", "5", "--json", cwd=tmp_path) == sweep(
        logs[1], "--workers", "1", "--json", cwd=tmp_path
    )
    assert sweep(*logs, "--scheduler", cluster.scheduler_address, cwd=tmp_path) == one
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", cluster.scheduler_address)
    assert sweep(logs[1], cwd=tmp_path) == single


def test_fit_gives_the_same_result_on_any_number_of_workers_and_a_cluster(
    tmp_path: Path, cluster: Any
) -> None:
    # 21 trials: on 2 workers a task sweeps 2 logs (21 // (2 x TASKS_A_WORKER)), the last 1
    trials = [
        *make_trials(tmp_path, 11, overrides_of(TRUE), seed=3, participant="P1"),
        *make_trials(tmp_path, 10, overrides_of(TRUE), seed=4, participant="P2"),
    ]
    write_table(tmp_path / "trials.csv", trials)
    args = ["fit", "trials.csv", "-r", "friend", "--params", "tolerance,decay", "--grid", "36"]
    args += ["--bootstrap", "20", "--per-participant", "--json"]

    def fit(*more: str) -> dict[str, Any]:
        done = run_cli(*args, *more, cwd=tmp_path)
        assert done.returncode == 0, done.stderr
        found: dict[str, Any] = json.loads(done.stdout)
        return found

    one = fit("--workers", "1")
    assert [p["participant"] for p in one["per_participant"]] == ["P1", "P2"]
    assert fit("--workers", "2") == one
    assert fit("--scheduler", cluster.scheduler_address) == one


def test_a_cluster_worker_killed_mid_sweep_leaves_every_row_once(tmp_path: Path) -> None:
    """The worker killed is one running the sweep's tasks and holding the only copy of
    the data they share (the logs and the grid). The scheduler's memory manager, run
    here every 50 ms (a user's runs every 2 s), drops the copies no waiting task needs, so
    a lone copy is what a cluster has whenever few tasks wait."""
    logs = [str(walk(tmp_path / f"walk{i}.csv", 40_000, seed=i)) for i in range(4)]
    expected = sweep(*logs, "--workers", "1", cwd=tmp_path)
    with (
        dask.config.set({"distributed.scheduler.active-memory-manager.interval": "50ms"}),
        distributed.LocalCluster(
            n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0"
        ) as local,
        distributed.Client(local) as client,
    ):
        command = [sys.executable, "-m", "avoidctl", "sweep", *logs, "-r", "friend", *GRID]
        proc = subprocess.Popen(
            [*command, "--scheduler", local.scheduler_address],
            cwd=tmp_path,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        worker = lone_holder(client, proc)
        pid = client.run(os.getpid, workers=[worker])[worker]
        os.kill(pid, signal.SIGKILL)
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == 0, err
        stories = client.run_on_scheduler(_processing_counts)
    assert out == expected  # every row once, in order
    assert max(stories.values()) >= 2, f"no task ran again after the kill: {stories}"


def lone_holder(client: Any, proc: subprocess.Popen[str], timeout_s: float = 60) -> str:
    """The address of the one worker holding the data the sweep's tasks need, while
    one of those tasks runs."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        assert proc.poll() is None, "the sweep ended before its shared data had one copy"
        holder = client.run_on_scheduler(_lone_holder)
        if holder is not None:
            return str(holder)
        time.sleep(0.01)
    raise AssertionError("the sweep's shared data never had only one copy")


def _lone_holder(dask_scheduler: Any) -> str | None:
    """The worker with the only copy of data a running sweep task depends on."""
    for ts in dask_scheduler.tasks.values():
        if str(ts.key).startswith("_on_worker") and ts.state == "processing":
            for dep in ts.dependencies:
                if dep.state == "memory" and len(dep.who_has) == 1:
                    [ws] = dep.who_has
                    return str(ws.address)
    return None


def _processing_counts(dask_scheduler: Any) -> dict[str, int]:
    """How many times each of the sweep's tasks was handed to a worker."""
    counts: dict[str, int] = {}
    for key, _start, finish, *_ in dask_scheduler.transition_log:
        if str(key).startswith("_on_worker") and finish == "processing":
            counts[str(key)] = counts.get(str(key), 0) + 1
    return counts


def test_scheduler_without_the_extra_says_which_to_install() -> None:
    hide = "import sys; sys.modules['distributed'] = None; from avoidctl.cli import main; main()"
    log = str(EXAMPLES / "friend_hand_stays.csv")
    args = ["sweep", log, "-r", "friend", "--param", "decay=0.5", "--scheduler", "tcp://x:8786"]
    done = subprocess.run(
        [sys.executable, "-c", hide, *args], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 2
    assert done.stderr.strip() == (
        "avoidctl: error: --scheduler needs the distributed package: "
        "pip install 'avoidctl[cluster]'"
    )


def test_workers_and_scheduler_mistakes_are_one_line(tmp_path: Path) -> None:
    log = str(EXAMPLES / "friend_hand_stays.csv")
    both = run_cli(
        "sweep", log, "-r", "friend", *GRID, "--workers", "2", "--scheduler", "tcp://a:1"
    )
    assert both.returncode == 2 and "--workers and --scheduler" in both.stderr
    nobody = run_cli("sweep", log, "-r", "friend", *GRID, "--scheduler", "tcp://127.0.0.1:9")
    assert nobody.returncode == 2 and len(nobody.stderr.strip().splitlines()) == 1
    assert "--scheduler tcp://127.0.0.1:9: nothing answers at 127.0.0.1:9" in nobody.stderr
    many = ["--param", "decay=0.1:0.9:0.0001", "--param", "friend.tolerance=0.5:1.4:0.1"]
    big = run_cli("sweep", log, "-r", "friend", "--workers", "64", "--memory-budget", "64", *many)
    assert (
        big.returncode == 2 and "with 64 workers" in big.stderr and "fewer --workers" in big.stderr
    )


def test_a_sweep_too_small_to_spread_still_runs_on_the_cluster_it_is_given(
    tmp_path: Path, cluster: Any
) -> None:
    """One combination over one log is one task: on this machine's cores it would run
    here, but the user gave a cluster (whose workers may be batch jobs still queued),
    so it runs there."""
    log = str(EXAMPLES / "friend_hand_stays.csv")
    one = ["sweep", log, "-r", "friend", "--param", "decay=0.7"]
    ran = len(_processing_counts(cluster.scheduler))
    done = run_cli(*one, "--scheduler", cluster.scheduler_address, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert len(_processing_counts(cluster.scheduler)) == ran + 1
    assert done.stdout == run_cli(*one, "--workers", "1", cwd=tmp_path).stdout


class Service:
    """A TCP service on this machine that is not a Dask scheduler: it greets each
    connection with ``greeting`` (nothing: it reads and never answers)."""

    def __init__(self, greeting: bytes) -> None:
        self.listening = socket.create_server(("127.0.0.1", 0))
        self.address = f"tcp://127.0.0.1:{self.listening.getsockname()[1]}"
        self.held: list[socket.socket] = []
        threading.Thread(target=self._serve, args=(greeting,), daemon=True).start()

    def _serve(self, greeting: bytes) -> None:
        with contextlib.suppress(OSError):  # closed: the test is over
            while True:
                conn, _ = self.listening.accept()
                self.held.append(conn)
                conn.sendall(greeting)

    def close(self) -> None:
        for conn in [*self.held, self.listening]:
            conn.close()


@pytest.mark.parametrize(
    ("given", "said"),
    [
        ("nonsense", "--scheduler nonsense: not a scheduler's address: expected tcp://HOST:PORT"),
        ("192.0.2.1", "--scheduler 192.0.2.1: not a scheduler's address"),
        ("http://127.0.0.1:8787", "that is a web address; a Dask scheduler's is tcp://HOST:PORT"),
        (b"SSH-2.0-OpenSSH_9.6\r\n", "is not a Dask scheduler (it greets with 'SSH-2.0-')"),
        (b"", "accepts a connection but does not answer as a Dask scheduler"),
    ],
    ids=["no port", "a host alone", "a dashboard's", "ssh", "silent"],
)
def test_an_address_that_is_no_schedulers_is_one_line_and_no_wait(
    tmp_path: Path, given: str | bytes, said: str
) -> None:
    """Dask's client tried a malformed address anyway and stalled the exit 20 s with a
    traceback, read an ssh greeting as a length of exabytes, and waited for ever on a
    service that never answers (a dashboard's port, a web server)."""
    service = Service(given) if isinstance(given, bytes) else None
    address = service.address if service is not None else str(given)
    log = str(EXAMPLES / "friend_hand_stays.csv")
    try:
        done = run_cli("sweep", log, "-r", "friend", *GRID, "--scheduler", address)
    finally:
        if service is not None:
            service.close()
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and said in done.stderr, done.stderr


def test_a_scheduler_from_the_environment_is_named_as_the_variable(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("DASK_SCHEDULER_ADDRESS", "tcp://127.0.0.1:9")
    log = str(EXAMPLES / "friend_hand_stays.csv")
    done = run_cli("sweep", log, "-r", "friend", *GRID)
    assert done.returncode == 2
    assert done.stderr.startswith(
        "avoidctl: error: DASK_SCHEDULER_ADDRESS=tcp://127.0.0.1:9 (unset it, or give "
        "--workers N, to run here): nothing answers at 127.0.0.1:9"
    ), done.stderr


def test_a_cluster_with_no_workers_yet_says_its_work_waits_for_them(tmp_path: Path) -> None:
    """A scheduler whose workers have not come (batch jobs still queued): the work waits
    for them, as Dask's does, and the user is told so rather than left at a silent wait."""
    log = str(EXAMPLES / "friend_hand_stays.csv")
    with distributed.LocalCluster(n_workers=0, dashboard_address=":0") as empty:
        proc = start(
            ["sweep", log, "-r", "friend", *GRID, "--scheduler", empty.scheduler_address], tmp_path
        )
        try:  # nothing said in a minute (a silent wait): no line, and the test fails
            said = select.select([proc.stderr], [], [], 60)[0]
            line = proc.stderr.readline() if said else ""
        finally:
            proc.kill()
            proc.wait(timeout=60)
    assert line == (
        f"avoidctl: note: the cluster at {empty.scheduler_address} has no workers yet: its "
        "work waits for them (Ctrl-C stops it)\n"
    )


def test_a_budget_too_small_for_the_clusters_workers_says_how_to_have_fewer(
    tmp_path: Path, cluster: Any
) -> None:
    """--workers cannot be given with --scheduler: the way to fewer copies is the
    cluster's own."""
    log = str(EXAMPLES / "friend_hand_stays.csv")
    many = ["--param", "decay=0.1:0.9:0.0001", "--param", "friend.tolerance=0.5:1.4:0.1"]
    args = ["sweep", log, "-r", "friend", *many, "--memory-budget", "64"]
    big = run_cli(*args, "--scheduler", cluster.scheduler_address, cwd=tmp_path)
    assert big.returncode == 2 and "with 2 workers" in big.stderr
    assert "or run the cluster's workers with fewer threads (dask worker --nthreads)" in big.stderr
    assert "--workers" not in big.stderr


def test_a_scheduler_lost_mid_sweep_ends_it_in_one_line_and_no_file(tmp_path: Path) -> None:
    """The scheduler is a process of its own, killed while the sweep's tasks run: the
    command ends with one line of its own (not pages of Dask's log), and the output
    file is not left behind, whole or in part."""
    logs = [str(walk(tmp_path / f"walk{i}.csv", 40_000, seed=i)) for i in range(4)]
    port = socket.create_server(("127.0.0.1", 0))
    address = f"tcp://127.0.0.1:{port.getsockname()[1]}"
    port.close()
    dask_cli = [sys.executable, "-m", "distributed.cli.dask_scheduler"]
    scheduler = subprocess.Popen(
        [*dask_cli, "--port", address.rsplit(":", 1)[1], "--dashboard-address", ":0"],
        stderr=subprocess.DEVNULL,
    )
    worker = None
    try:
        with distributed.Client(address, timeout="60s") as client:
            worker = subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1"],
                stderr=subprocess.DEVNULL,
            )
            client.wait_for_workers(1, timeout=60)
            out = tmp_path / "rows.csv"
            proc = start(
                ["sweep", *logs, "-r", "friend", *GRID, "--scheduler", address, "-o", str(out)],
                tmp_path,
            )
            deadline = time.monotonic() + 60
            while not any(client.processing().values()) and time.monotonic() < deadline:
                time.sleep(0.01)
            scheduler.kill()
            _, err = proc.communicate(timeout=120)
    finally:
        for process in (scheduler, worker):
            if process is not None:
                process.kill()
                process.wait()
    assert proc.returncode == 2
    assert err == (
        f"avoidctl: error: lost the connection to the cluster's scheduler at {address} "
        "mid-run (stopped, or its machine unreachable)\n"
    )
    assert not out.exists() and not (tmp_path / "rows.csv.partial").exists()

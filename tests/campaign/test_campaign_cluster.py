"""Campaigns on a Ray cluster (issue 22): joining one by address, losing a worker node mid-run, and an address that
does not answer.

The cluster is two Ray nodes on this machine (``ray.cluster_utils.Cluster``: a head and one added node, one CPU
each), joined through ``run_tasks(..., address=cluster.address)``, the code path the campaigns use. It runs with
token authentication off and a private ``RAY_TMPDIR``, so that it neither needs a token in ``~/.ray`` nor leaves its
address where another program's ``ray.init()`` on this machine would find it.
"""

from __future__ import annotations

import json
import os
import pathlib
import shutil
import socket
import sys
import tempfile
import threading
import time

import pytest
import ray
from ray.cluster_utils import Cluster

from wbc.campaign.backends import CONNECT_TIMEOUT_S, run_tasks
from wbc.campaign.runner import run_campaign
from wbc.cli import main
from wbc.errors import ClusterUnreachableError, ConfigError

# Ray's workers cannot import this module (pytest puts tests/ on the path of this process only): send its functions by
# value, as Ray does for the functions of a script's __main__.
ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])

#: [s] each task's sleep: long enough that a task is surely running on the added node when it is removed
TASK_S = 1.0


def sleepy(item: tuple[int, str]) -> tuple[int, str]:
    """Sleeps TASK_S and returns ``(i * i, node id)``, leaving ``start-<i>-<pid>`` (holding the node id) in the item's
    folder as it starts and ``done-<i>-<pid>`` as it ends, so that the test sees where each attempt ran."""
    i, folder = item
    node = ray.get_runtime_context().get_node_id()
    tag = f"{i}-{os.getpid()}"
    (pathlib.Path(folder) / f"start-{tag}").write_text(node)
    time.sleep(TASK_S)
    (pathlib.Path(folder) / f"done-{tag}").write_text(node)
    return i * i, node


def timed_trial(seed: int) -> dict:
    """A campaign trial of 0.2 s of computing "simulating" 2 s of robot time."""
    time.sleep(0.2)
    return {"success": True, "sim_time_s": 2.0, "wall_time_s": 0.2}


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def cluster():
    """A running Ray head of one CPU on this machine (the tests add and remove worker nodes)."""
    tmp = tempfile.mkdtemp(prefix="wbcray", dir="/tmp")   # short: Ray's socket paths must stay under 108 bytes
    saved = os.environ.get("RAY_TMPDIR")
    os.environ["RAY_TMPDIR"] = tmp
    c = Cluster(initialize_head=True, head_node_args={"num_cpus": 1}, enable_token_auth=False)
    try:
        yield c
    finally:
        if ray.is_initialized():
            ray.shutdown()
        c.shutdown()
        if saved is None:
            os.environ.pop("RAY_TMPDIR", None)
        else:
            os.environ["RAY_TMPDIR"] = saved
        shutil.rmtree(tmp, ignore_errors=True)


@pytest.mark.slow
def test_a_lost_worker_node_costs_only_its_running_tasks(cluster, tmp_path):
    """Two nodes of one CPU; the added node is killed while it runs a task: that task is run again on the head, and
    every item's result arrives exactly once. The driver leaves the cluster running."""
    node = cluster.add_node(num_cpus=1)
    cluster.wait_for_nodes()
    items = [(i, str(tmp_path)) for i in range(8)]
    removed: dict = {}

    def remove_when_busy() -> None:
        """Kill the added node (SIGKILL, no graceful stop) once a task has started on it and not yet finished."""
        deadline = time.monotonic() + 120.0
        while time.monotonic() < deadline:
            for start in tmp_path.glob("start-*"):
                tag = start.name[len("start-"):]
                if start.read_text() == node.node_id and not (tmp_path / f"done-{tag}").exists():
                    cluster.remove_node(node, allow_graceful=False)
                    removed["tag"] = tag
                    return
            time.sleep(0.02)

    killer = threading.Thread(target=remove_when_busy, daemon=True)
    killer.start()
    t0 = time.perf_counter()
    got = list(run_tasks(sleepy, items, backend="ray", address=cluster.address, max_retries=2))
    elapsed = time.perf_counter() - t0
    killer.join(timeout=5.0)
    assert "tag" in removed, "no task was seen running on the added node"
    # every item exactly once, with its own result
    assert sorted(item for item, _ in got) == items
    assert {item[0]: result[0] for item, result in got} == {i: i * i for i in range(8)}
    # the task killed with the node ran again, and finished on the head
    lost = int(removed["tag"].split("-")[0])
    starts = sorted(p.name for p in tmp_path.glob(f"start-{lost}-*"))
    assert len(starts) == 2, starts
    assert not (tmp_path / f"done-{removed['tag']}").exists()
    assert dict(got)[items[lost]][1] == cluster.head_node.node_id
    # only that task was lost: every other item ran once
    assert sum(1 for _ in tmp_path.glob("start-*")) == len(items) + 1
    # the driver disconnected and the cluster runs on
    assert not ray.is_initialized()
    assert cluster.head_node.remaining_processes_alive()
    assert elapsed < 90.0, elapsed                    # 8 tasks of 1 s on 2, then 1, CPUs: about 10 s measured
    print(f"two-node run with a lost node: {elapsed:.1f} s")


@pytest.mark.slow
def test_a_campaign_on_the_cluster_writes_each_trial_once_with_its_worker(cluster, tmp_path):
    path = tmp_path / "results.jsonl"
    recs = run_campaign(timed_trial, range(6), path, backend="ray", address=cluster.address, progress=False)
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    assert sorted(r["seed"] for r in lines) == list(range(6)) and len(recs) == 6
    assert {r["worker"]["host"] for r in lines} == {socket.gethostname()}
    assert os.getpid() not in {r["worker"]["pid"] for r in lines}          # run by the cluster's workers
    assert not ray.is_initialized() and cluster.head_node.remaining_processes_alive()


@pytest.mark.slow
@pytest.mark.subprocess
def test_the_cli_runs_a_campaign_on_the_cluster(cluster, tmp_path):
    """``wbc campaign grid --backend ray --address ADDR``: one real trial, run on the cluster (in a child process,
    as a user would run it), reported with its computing cost and where it ran."""
    import subprocess

    out = tmp_path / "grid"
    cmd = [sys.executable, "-m", "wbc.cli", "campaign", "grid", "--out", str(out), "--max-trials", "1", "--world",
           "nominal", "--backend", "ray", "--address", cluster.address, "--json"]
    proc = subprocess.run(cmd, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    recs = [json.loads(line) for line in (out / "results.jsonl").read_text().splitlines()]
    assert len(recs) == 1 and recs[0]["worker"]["host"] == socket.gethostname()
    summary = json.loads(proc.stdout.strip().splitlines()[-1])
    cost = summary["cost"]
    assert cost["run"] == {"backend": "ray", "workers": 2, "address": cluster.address}
    assert cost["timed"] == 1 and cost["worker_processes"] == 1 and cost["real_time_factor_median"] > 0
    report = (out / "report.md").read_text()
    assert "## Computing cost" in report and f"on the cluster at {cluster.address}" in report


# ---- an address that does not answer ---------------------------------------------------------------------------------

def _refused(address: str):
    t0 = time.perf_counter()
    with pytest.raises(ClusterUnreachableError) as info:
        next(run_tasks(abs, [1, 2], backend="ray", address=address))
    return info.value, time.perf_counter() - t0


def test_a_closed_port_is_refused_by_name_at_once():
    address = f"127.0.0.1:{free_port()}"
    err, took = _refused(address)
    assert address in str(err) and "connection refused" in str(err)
    assert took < CONNECT_TIMEOUT_S                  # measured: about 1 ms
    assert not ray.is_initialized()


def test_a_port_that_is_not_a_ray_head_is_refused_within_the_bound():
    """A server that accepts the connection but never answers (no gRPC greeting): refused after the probe's time."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen()
    held = []
    threading.Thread(target=lambda: held.append(srv.accept()), daemon=True).start()
    address = f"127.0.0.1:{srv.getsockname()[1]}"
    from wbc.campaign.backends import probe_address

    t0 = time.perf_counter()
    with pytest.raises(ClusterUnreachableError, match=f"{address}.*does not answer as a Ray head"):
        probe_address(address, timeout_s=1.0)
    assert 0.9 < time.perf_counter() - t0 < 5.0
    srv.close()


def test_auto_with_no_cluster_is_refused_by_name(monkeypatch, tmp_path):
    """No cluster to find: none named by RAY_ADDRESS, none recorded by `ray start` (an empty Ray temp directory), no
    GCS process (Ray's process scan patched empty: other programs on this machine may run Ray)."""
    import ray._private.services as services

    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    monkeypatch.setenv("RAY_TMPDIR", str(tmp_path))
    monkeypatch.setattr(services, "find_gcs_addresses", lambda: frozenset())
    err, took = _refused("auto")
    assert "'auto'" in str(err) and "no running cluster" in str(err)
    assert took < CONNECT_TIMEOUT_S                  # measured: about 0.5 s (Ray's own lookup)


@pytest.mark.parametrize("address", ["", "6379", "head:", "head:0", "head:99999", "http://head:8265", "local",
                                     "ray://", 6379])
def test_malformed_addresses_are_refused_naming_the_forms(address):
    with pytest.raises(ConfigError, match="auto, HOST:PORT, ray://HOST:PORT"):
        run_tasks(abs, [1], backend="ray", address=address)


def test_an_address_needs_the_ray_backend():
    with pytest.raises(ConfigError, match="only for backend 'ray'"):
        run_tasks(abs, [1], address="auto")


def test_the_cli_refuses_an_unreachable_address_before_any_trial(tmp_path, capsys):
    address = f"127.0.0.1:{free_port()}"
    out = tmp_path / "c"
    t0 = time.perf_counter()
    assert main(["campaign", "grid", "--out", str(out), "--backend", "ray", "--address", address]) == 2
    assert time.perf_counter() - t0 < CONNECT_TIMEOUT_S
    err = capsys.readouterr().err
    assert err.startswith("wbc: error: cannot reach the Ray cluster at") and address in err
    assert "Traceback" not in err and not out.exists()       # refused before anything was written
    assert main(["campaign", "line", "--out", str(out), "--address", "auto"]) == 2
    assert "needs --backend ray" in capsys.readouterr().err


def test_the_cli_hands_the_address_to_every_campaign(monkeypatch, tmp_path, capsys):
    import wbc.campaign.ablation as ablation
    import wbc.campaign.line as line
    import wbc.campaign.strategies as strategies

    seen = {}
    cost = {"timed": 0}

    def fake(name, result):
        def run(*args, **kw):
            seen[name] = (kw["backend"], kw["address"])
            return result
        return run

    monkeypatch.setattr(strategies, "run_strategy_campaign",
                        fake("grid", {"done": 0, "planned": 0, "groups": {}, "cost": cost}))
    monkeypatch.setattr(line, "run_line_campaign",
                        fake("line", {"done": 0, "planned": 0, "rows": [], "breaks": [], "cost": cost}))
    monkeypatch.setattr(ablation, "run_ablation", fake("ablation", {"rows": {}, "cost": cost}))
    for kind in ("grid", "line", "ablation"):
        assert main(["campaign", kind, "--out", str(tmp_path / kind), "--backend", "ray", "--address",
                     "head.example:6379"]) == 0
    assert seen == {k: ("ray", "head.example:6379") for k in ("grid", "line", "ablation")}

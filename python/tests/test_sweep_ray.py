"""Sweeps on Ray: the jobs of a sweep file run as Ray tasks on a local cluster of two worker nodes that
the test starts and stops; the results table equals the local pool's byte for byte, finished jobs are
skipped, and a job that fails is retried and reported by its id."""

import filecmp
import pathlib

import pytest

ray = pytest.importorskip("ray")
from ray.cluster_utils import Cluster  # noqa: E402

from swarmlens import sweep  # noqa: E402

from conftest import ROOT  # noqa: E402

CONFIG = ROOT / "tests" / "data" / "sweep" / "tiny.toml"
TABLES = ["results.csv", "results.json", "results.md"]


@pytest.fixture(scope="module")
def cluster():
    c = Cluster(initialize_head=True, head_node_args={"num_cpus": 0})
    for _ in range(2):
        c.add_node(num_cpus=1)
    ray.init(address=c.address, log_to_driver=False)
    yield c
    ray.shutdown()
    c.shutdown()


def test_ray_sweep_gives_the_local_pools_table(cluster, tmp_path):
    on_ray, local = tmp_path / "ray", tmp_path / "local"
    jobs = sweep.jobs(CONFIG, on_ray)
    assert len(jobs) == 4 and not any(j["done"] for j in jobs)
    lines = []
    path = sweep.run(CONFIG, on_ray, backend="ray", threads_per_job=1, progress=lines.append)
    assert pathlib.Path(path) == on_ray / "results.csv"
    assert all(j["done"] for j in sweep.jobs(CONFIG, on_ray))
    # the jobs ran on both worker nodes; the table is the local pool's, byte for byte
    assert len(lines) == 4
    assert len({line.split(" on node ")[1].split()[0] for line in lines}) == 2
    sweep.run(CONFIG, local, backend="local", workers=2)
    for t in TABLES:
        assert filecmp.cmp(on_ray / t, local / t, shallow=False), t
    # a second run skips every finished job and gathers the same table
    stamps = {j["id"]: (on_ray / "jobs" / j["id"] / "done.json").stat().st_mtime_ns for j in jobs}
    sweep.run(CONFIG, on_ray, backend="ray", progress=None)
    assert stamps == {j["id"]: (on_ray / "jobs" / j["id"] / "done.json").stat().st_mtime_ns for j in jobs}
    assert filecmp.cmp(on_ray / "results.csv", local / "results.csv", shallow=False)


def test_a_failing_job_is_retried_and_reported(cluster, tmp_path):
    out = tmp_path / "sweep"
    jobs = sweep.jobs(CONFIG, out)
    broken = jobs[1]["id"]
    (out / "jobs").mkdir(parents=True)
    (out / "jobs" / broken).write_text("a file where the job's directory goes")
    with pytest.raises(sweep.SweepError) as e:
        sweep.run(CONFIG, out, backend="ray", retries=1, progress=None)
    assert list(e.value.failures) == [broken]
    assert broken in str(e.value)
    done = {j["id"]: j["done"] for j in sweep.jobs(CONFIG, out)}
    assert done == {j["id"]: j["id"] != broken for j in jobs}, "the other jobs finished"


def test_the_module_command_lists_the_jobs_and_refuses_a_missing_file(tmp_path):
    import json
    import subprocess
    import sys

    run = lambda *a: subprocess.run([sys.executable, "-m", "swarmlens.sweep", *map(str, a)],  # noqa: E731
                                    capture_output=True, text=True, cwd=ROOT)
    listed = run(CONFIG, "--out", tmp_path / "s", "--list")
    assert listed.returncode == 0, listed.stderr
    ids = [json.loads(line)["id"] for line in listed.stdout.splitlines()]
    assert ids == [j["id"] for j in sweep.jobs(CONFIG, tmp_path / "s")]
    bad = run(tmp_path / "nosuch.toml", "--out", tmp_path / "s")
    assert bad.returncode == 2
    assert bad.stderr.startswith("error: ") and "nosuch.toml" in bad.stderr

"""Sweeps on Ray: the jobs of a ``swarmlens sweep`` file run as Ray tasks.

    python -m swarmlens.sweep SWEEP.toml --out DIR --backend ray [--address ADDR] [--threads-per-job T]
    python -m swarmlens.sweep SWEEP.toml --out DIR               # the local pool, as `swarmlens sweep`

The Rust side expands the grid and runs each job (its training, then its evaluation, exactly as
``swarmlens sweep --job ID`` does); Python only schedules: one Ray task per unfinished job, each reserving
``--threads-per-job`` CPUs, retried ``--retries`` times when it fails, on a cluster whose workers have this
package installed and see ``--out`` (a shared directory). Finished jobs are skipped, so a sweep resumes
where it stopped. The results table (``results.csv``, ``.json``, ``.md``) is then gathered from the jobs'
outputs and equals the one the local pool writes.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from typing import Optional

from . import _native

__all__ = ["jobs", "run", "SweepError"]


class SweepError(_native.SwarmlensError):
    """Jobs of a sweep failed (after their retries): ``failures`` maps each job's id to its error."""

    def __init__(self, failures: dict[str, str]):
        self.failures = failures
        lines = "; ".join(f"{k}: {v}" for k, v in failures.items())
        super().__init__(f"{len(failures)} job(s) failed: {lines}")


def jobs(config: os.PathLike | str, out: os.PathLike | str) -> list[dict]:
    """The sweep's jobs in their order: ``id``, ``seed``, ``settings``, ``world``, ``done``."""
    return [json.loads(j) for j in _native.sweep_jobs(os.fspath(config), os.fspath(out))]


def _run_job(config: str, out: str, job_id: str, threads: int) -> str:
    """One job on a Ray worker; returns the id of the node that ran it."""
    # the tensor kernels of this worker use the job's threads (what `swarmlens` sets for training)
    os.environ.setdefault("RAYON_NUM_THREADS", str(threads))
    import ray

    from swarmlens import _native as native

    native.sweep_run_job(config, out, job_id, threads)
    return ray.get_runtime_context().get_node_id()


def run(
    config: os.PathLike | str,
    out: os.PathLike | str,
    backend: str = "local",
    address: Optional[str] = None,
    threads_per_job: int = 1,
    workers: Optional[int] = None,
    retries: int = 2,
    progress=print,
) -> str:
    """Run the sweep's unfinished jobs on ``backend`` (``local`` or ``ray``), then gather the table;
    returns the path of ``results.csv``. Raises :class:`SweepError` naming every job that failed."""
    config, out = os.path.abspath(config), os.path.abspath(out)
    if backend == "local":
        w = workers or max(1, (os.cpu_count() or 1) // max(1, threads_per_job))
        return _native.sweep_run_local(config, out, w, threads_per_job)
    if backend != "ray":
        raise _native.SwarmlensError(f"--backend: {backend!r} (local, ray)")
    import ray

    todo = [j for j in jobs(config, out) if not j["done"]]
    started = False
    if not ray.is_initialized():
        ray.init(address=address, log_to_driver=False)
        started = True
    try:
        task = ray.remote(num_cpus=threads_per_job, max_retries=retries, retry_exceptions=True)(_run_job)
        pending = {task.remote(config, out, j["id"], threads_per_job): j["id"] for j in todo}
        failures: dict[str, str] = {}
        t0 = time.perf_counter()
        done = 0
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            for ref in ready:
                job_id = pending.pop(ref)
                try:
                    node = ray.get(ref)
                    done += 1
                    if progress:
                        progress(f"[{done}/{len(todo)}] {job_id} on node {node} ({time.perf_counter() - t0:.0f} s)")
                except Exception as e:  # a job's failure after its retries: reported, the others go on
                    cause = getattr(e, "cause", None) or e
                    failures[job_id] = str(cause).strip().splitlines()[-1] if str(cause).strip() else repr(cause)
        if failures:
            raise SweepError(failures)
    finally:
        if started:
            ray.shutdown()
    return _native.sweep_gather(config, out)


def main(argv: Optional[list[str]] = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m swarmlens.sweep", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("config", help="the sweep file (TOML, as for `swarmlens sweep --config`)")
    ap.add_argument("--out", required=True, help="the sweep's directory (shared by every worker)")
    ap.add_argument("--backend", choices=["local", "ray"], default="local")
    ap.add_argument("--address", help="the Ray cluster's address (default: start a local one, or RAY_ADDRESS)")
    ap.add_argument("--threads-per-job", type=int, default=1, help="CPUs each job reserves and uses")
    ap.add_argument("--workers", type=int, help="local backend: jobs at once (default: cores / threads)")
    ap.add_argument("--retries", type=int, default=2, help="ray backend: retries of a failed job")
    ap.add_argument("--list", action="store_true", help="print the jobs, one JSON line each, and run nothing")
    a = ap.parse_args(argv)
    try:
        if a.list:
            for j in jobs(a.config, a.out):
                print(json.dumps(j))
            return 0
        print(run(a.config, a.out, a.backend, a.address, a.threads_per_job, a.workers, a.retries,
                  progress=lambda s: print(s, file=sys.stderr)))
        return 0
    except _native.SwarmlensError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())

"""Where a sweep's runs execute: local worker processes, or Ray tasks on a cluster.

Both backends run the same function, :func:`coil_lab.experiments.tasks.run_task`,
on a run's spec; the scheduler in :mod:`coil_lab.experiments.sweep` decides
what is ready to run. Each run is pinned to one torch thread.
"""

from __future__ import annotations

import multiprocessing
import os
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

from coil_lab.agents.envs import exit_with_parent
from coil_lab.experiments.tasks import run_task


def _init_worker() -> None:
    exit_with_parent()  # a SIGKILLed sweep leaves no worker behind
    os.environ["OMP_NUM_THREADS"] = "1"
    os.environ["MKL_NUM_THREADS"] = "1"
    try:
        import torch  # noqa: PLC0415 - optional: may be missing

        torch.set_num_threads(1)
    except ImportError:  # pragma: no cover
        pass


def _run(spec: dict, root: str) -> dict:
    _init_worker()

    return run_task(spec, root)


class LocalBackend:
    """``workers`` processes on this machine (default: the number of cores)."""

    name = "local"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = max(1, workers or os.cpu_count() or 1)
        self._pool = ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context("spawn"),
                                         initializer=_init_worker)

    def submit(self, spec: dict, root: str):
        return self._pool.submit(_run, spec, root)

    def wait(self, handles, timeout: float):
        """(finished handles, still running handles)."""
        done, not_done = wait(handles, timeout=timeout, return_when=FIRST_COMPLETED)
        return list(done), list(not_done)

    @staticmethod
    def result(handle) -> dict:
        return handle.result()

    def shutdown(self, cancel: bool = False) -> None:
        if cancel:
            for proc in list(getattr(self._pool, "_processes", {}).values()):
                proc.terminate()
        self._pool.shutdown(wait=not cancel, cancel_futures=cancel)


class RayBackend:
    """Runs as Ray tasks (``ray.init(address=...)``): the same sweep on one machine or a cluster."""

    name = "ray"

    def __init__(self, address: str | None = None, workers: int | None = None) -> None:
        try:
            import ray  # noqa: PLC0415 - optional: may be missing
        except ImportError:
            raise RuntimeError(
                "the Ray backend needs Ray, which is optional: pip install -r requirements-cluster.txt "
                "(or use --backend local)") from None
        self.ray = ray
        if not ray.is_initialized():
            kwargs = {"address": address} if address else {"num_cpus": workers or os.cpu_count() or 1}
            ray.init(include_dashboard=False, log_to_driver=False, **kwargs)
        self.workers = int(workers or ray.cluster_resources().get("CPU", 1))
        self._remote = ray.remote(num_cpus=1, max_retries=0)(_run)

    def submit(self, spec: dict, root: str):
        return self._remote.remote(spec, root)

    def wait(self, handles, timeout: float):
        if not handles:
            return [], []
        done, not_done = self.ray.wait(list(handles), num_returns=1, timeout=timeout)
        return list(done), list(not_done)

    def result(self, handle) -> dict:
        return self.ray.get(handle)

    def shutdown(self, cancel: bool = False) -> None:
        self.ray.shutdown()


def make_backend(name: str, workers: int | None = None, address: str | None = None):
    if name == "local":
        return LocalBackend(workers)
    if name == "ray":
        return RayBackend(address, workers)
    raise ValueError(f"unknown backend {name!r}; expected local or ray")

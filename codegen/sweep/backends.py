"""Where the points of a sweep run: local threads or a Dask cluster."""

from __future__ import annotations

from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, ThreadPoolExecutor
from concurrent.futures import wait as _futures_wait

__all__ = ["DaskBackend", "LocalBackend", "connect", "is_cluster", "run_chunk"]


def run_chunk(task: Callable, points: list[dict]) -> list[dict]:
    """Evaluate ``task`` at each point (the unit of work sent to a thread or a Dask worker)."""
    return [task(dict(p)) for p in points]


class LocalBackend:
    def __init__(self, workers: int):
        self.pool = ThreadPoolExecutor(max_workers=workers, thread_name_prefix="sweep")
        self.slots = 2 * workers

    def submit(self, task, pts):
        return self.pool.submit(run_chunk, task, pts)

    def wait_first(self, futures):
        done, _ = _futures_wait(futures, return_when=FIRST_COMPLETED)
        return done

    def abort(self, futures):
        """Cancel what has not started; wait for the running chunks (they cannot be stopped)."""
        for f in futures:
            f.cancel()
        _futures_wait(futures)

    def close(self):
        self.pool.shutdown(wait=True, cancel_futures=True)


class DaskBackend:
    def __init__(self, client, owned: bool):
        self.client, self.owned = client, owned
        nthreads = sum(client.nthreads().values()) if hasattr(client, "nthreads") else 1
        self.slots = max(2, 2 * nthreads)

    def submit(self, task, pts):
        return self.client.submit(run_chunk, task, pts, pure=False)

    def wait_first(self, futures):
        """The futures that are done, once at least one is (on this client's loop: no default client)."""
        from dask.distributed import as_completed
        first = next(as_completed(futures, loop=self.client.loop))
        return {first} | {f for f in futures if f.done()}

    def abort(self, futures):
        for f in futures:
            if not f.done():
                f.cancel()

    def close(self):
        if self.owned:
            self.client.close()


def is_cluster(obj) -> bool:
    """Whether ``obj`` is a Dask cluster object (``LocalCluster``, ``SpecCluster``, ...)."""
    return hasattr(obj, "scheduler_address") and not hasattr(obj, "submit")


def connect(scheduler, timeout: float):
    """A client for ``scheduler`` (a Client, a cluster or an address) and whether it is ours to close.

    The client is never made the default one: the sweep uses it explicitly.
    """
    try:
        from dask.distributed import Client
    except ImportError:
        raise ImportError("a Dask scheduler needs dask.distributed: pip install 'codegen[dask]'") from None
    if isinstance(scheduler, Client):
        return scheduler, False
    if not isinstance(scheduler, str) and not is_cluster(scheduler):
        raise ValueError("scheduler must be None, a dask.distributed.Client, a cluster (LocalCluster, ...) "
                         f"or an address 'tcp://HOST:PORT', got {type(scheduler).__name__}")
    try:
        client = Client(scheduler, timeout=timeout, set_as_default=False)
    except Exception as e:  # any failure to connect is reported the same way
        raise ConnectionError(f"cannot connect to the Dask scheduler {scheduler!r} within "
                              f"{timeout:g} s: {type(e).__name__}: {e}") from None
    return client, True

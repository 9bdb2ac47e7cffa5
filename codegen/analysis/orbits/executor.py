"""Where independent pieces of an orbit computation run: in turn, on local threads, or on Dask.

The analysis room must not import the sweep room, so this is its own small
map: ``mapper(workers, scheduler)(fn, items) -> [fn(item) ...]`` in order.
Threads pay off where the work releases the GIL (the C collocation assembly
and SuperLU do; the Python around them does not); a Dask ``Client`` (or a
scheduler address) sends each item to a worker process (``fn`` and the items
must pickle: module-level functions and plain data).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor

__all__ = ["check_workers", "mapper"]


def check_workers(workers, scheduler) -> None:
    """ValueError naming ``workers`` / ``scheduler`` when they are not usable."""
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be an integer >= 1, got {workers!r}")
    if scheduler is not None and not (isinstance(scheduler, str) or hasattr(scheduler, "map")):
        raise ValueError(f"scheduler must be a dask.distributed Client or a scheduler address, got "
                         f"{type(scheduler).__name__}")


def mapper(workers: int = 1, scheduler=None) -> Callable[[Callable, Sequence], list]:
    """A map function over the chosen workers (results in the order of the items)."""
    check_workers(workers, scheduler)
    if scheduler is not None:
        def on_dask(fn, items):
            from dask.distributed import Client
            client = scheduler if hasattr(scheduler, "map") else Client(scheduler)
            try:
                return client.gather(client.map(fn, list(items), pure=False))
            finally:
                if client is not scheduler:
                    client.close()
        return on_dask
    if workers == 1:
        return lambda fn, items: [fn(x) for x in items]

    def on_threads(fn, items):
        items = list(items)
        if len(items) <= 1:
            return [fn(x) for x in items]
        with ThreadPoolExecutor(max_workers=min(workers, len(items)), thread_name_prefix="orbits") as ex:
            return list(ex.map(fn, items))
    return on_threads

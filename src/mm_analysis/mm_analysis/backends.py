"""Where the study's trials run (no rclpy): in this process, on a local process pool (the
default with ``--jobs N``), or on a Ray cluster (``--backend ray``: a local instance, or the
cluster at ``--address``). Every backend yields the results in the order of the work, and a
trial is a pure function of its draws, so the same seed gives the same table on each.

Ray is optional (``requirements/study.txt``, never a dependency of the nodes): it is
imported only when asked for. On a cluster every node must have the workspace built and
sourced at the same path (the workers import the trials' packages).
"""

from __future__ import annotations

import logging
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

BACKENDS = ("pool", "ray")


class BackendError(RuntimeError):
    """The backend cannot run (Ray not installed, no cluster at the address)."""


def run_all(fn: Callable[..., Any], work: Sequence[Any], args: tuple, backend: str = "pool",
            jobs: int = 1, address: str | None = None) -> Iterator[tuple[Any, Any]]:
    """``(item, fn(item, *args))`` for every item of ``work``, in order."""
    if backend == "ray":
        yield from _on_ray(fn, work, args, jobs, address)
    elif jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = [(item, pool.submit(fn, item, *args)) for item in work]
            for item, fut in futures:
                yield item, fut.result()
    else:
        for item in work:
            yield item, fn(item, *args)


def _on_ray(fn: Callable[..., Any], work: Sequence[Any], args: tuple, jobs: int,
            address: str | None) -> Iterator[tuple[Any, Any]]:
    try:
        import ray
    except ImportError:
        raise BackendError("--backend ray needs Ray: pip install -r requirements/study.txt "
                           "(ray==2.60.0)") from None
    started = not ray.is_initialized()
    if started:
        try:
            ray.init(address=address, num_cpus=None if address else jobs,
                     include_dashboard=False, log_to_driver=False,
                     logging_level=logging.ERROR, configure_logging=False)
        except (ConnectionError, RuntimeError, ValueError) as exc:
            where = f"at {address}" if address else "locally"
            raise BackendError(f"no Ray cluster {where}: {exc}") from None
    try:
        remote = ray.remote(fn)
        refs = [remote.remote(item, *args) for item in work]
        for item, ref in zip(work, refs, strict=True):
            yield item, ray.get(ref)
    finally:
        if started:
            ray.shutdown()

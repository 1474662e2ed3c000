"""The Dask client of a batch run: an embedded local cluster or an existing scheduler."""

from __future__ import annotations

from typing import Any

from cablekit.errors import CablekitError

__all__ = ["CONNECT_TIMEOUT", "QUIET_CLUSTER", "close", "connect"]

#: Seconds to wait for a scheduler given by its address.
CONNECT_TIMEOUT = 5.0
#: Dask settings of the embedded cluster, which has no dashboard to show what they
#: measure: the event-loop watchdog ticks at 1 Hz instead of 50 Hz, memory is polled at
#: 1 Hz instead of 10 Hz and the system monitor at 0.5 Hz instead of 2 Hz, and the
#: workers' 100 Hz stack profiler is off (an idle 2-worker cluster's client process:
#: 26-32 -> 7-8 ms of CPU per second, which it would take from the workers' cores).
QUIET_CLUSTER = {
    "distributed.admin.tick.interval": "1s",
    "distributed.worker.memory.monitor-interval": "1s",
    "distributed.admin.system-monitor.interval": "2s",
    "distributed.worker.profile.enabled": False,
}


def connect(scheduler: str | None, workers: int) -> Any:
    """A ``distributed.Client``: of the scheduler at ``scheduler``, or of a new local cluster.

    Args:
        scheduler: The address of a running scheduler, ``tcp://HOST:PORT``; ``None``
            starts an embedded LocalCluster of ``workers`` processes with one thread
            each, no dashboard and the :data:`QUIET_CLUSTER` settings (the caller's
            own Dask settings are left as they were). Its workers freeze their
            garbage collector as they close
            (:class:`~cablekit.control.batch.teardown.FreezeAtTeardown`).
        workers: Worker processes of the embedded cluster [-].

    Raises:
        CablekitError: No scheduler answers at ``scheduler`` within
            :data:`CONNECT_TIMEOUT` seconds.
    """
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            return Client(scheduler, timeout=f"{CONNECT_TIMEOUT}s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise CablekitError(
                f"cannot reach the Dask scheduler at {scheduler} within {CONNECT_TIMEOUT:g} s "
                f"({type(exc).__name__}: {exc}); valid: the address of a running scheduler, "
                "tcp://HOST:PORT"
            ) from None
    from cablekit.control.batch.teardown import FreezeAtTeardown

    with dask.config.set(QUIET_CLUSTER):  # read when the scheduler, nannies, workers start
        cluster = LocalCluster(
            n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
        )
        client = Client(cluster)
    client.register_plugin(FreezeAtTeardown())
    return client


def close(client: Any, scheduler: str | None) -> None:
    """Close ``client``, and the embedded cluster (never a cluster given by its address)."""
    cluster = getattr(client, "cluster", None)
    client.close()
    if scheduler is None and cluster is not None:
        cluster.close()

"""Where candidates are evaluated: in this process, or on Dask distributed.

Both take a list of argument tuples for one function and yield ``(index, result)`` as
each evaluation finishes (``run``), or split a list of items into one share per worker,
each share one call of a function of a list (``run_shares``: a generation as one batch per
worker, so the cluster's time goes to the simulation, not to scheduling one task per
candidate).  The Dask executor runs on a LocalCluster it starts (worker
processes of this machine, one thread each: the simulator is numpy on one core) or on
a cluster that already runs (``dask scheduler`` / ``dask worker``), by its address.
"""
import logging
import warnings

__all__ = ['InlineExecutor', 'DaskExecutor']


class InlineExecutor:
    """Evaluates one candidate after the other in this process."""

    description = 'this process'

    @property
    def workers(self):
        return ['local']

    def run(self, function, arguments):
        for index, args in enumerate(arguments):
            yield index, function(*args)

    def run_shares(self, function, items):
        yield from enumerate(function(list(items)))

    def close(self):
        pass


class DaskExecutor:
    """Evaluates candidates as tasks of a Dask ``distributed.Client``, as many at once as
    the cluster has worker threads."""

    def __init__(self, client, cluster=None, description=''):
        self.client = client
        self.cluster = cluster            # ours to close, if we started it
        self.description = description or f'Dask scheduler {client.scheduler.address}'

    @classmethod
    def local(cls, n_workers=2):
        """A LocalCluster of ``n_workers`` processes on this machine (loopback only)."""
        from distributed import Client, LocalCluster
        with warnings.catch_warnings():
            # its status server takes another port when 8787 is taken (another cluster)
            warnings.filterwarnings('ignore', 'Port .* is already in use', UserWarning)
            # CRITICAL: not the workers' chatter as the cluster shuts down; a task's own
            # error still reaches us through its future
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                   host='127.0.0.1', dashboard_address=None,
                                   silence_logs=logging.CRITICAL)
        client = Client(cluster)
        client.wait_for_workers(n_workers)      # every worker takes part from the first trial
        return cls(client, cluster,
                   f'Dask LocalCluster, {n_workers} worker processes ({cluster.scheduler_address})')

    @classmethod
    def connect(cls, address, timeout=10.0):
        """A client of the running scheduler at ``address`` (e.g. tcp://HOST:8786).

        Raises ``ConnectionError`` if it does not answer within ``timeout`` s or has no worker.
        """
        from distributed import Client
        try:
            client = Client(address, timeout=timeout)
        except (OSError, TimeoutError) as exc:
            raise ConnectionError(f'no Dask scheduler at {address}: {exc}') from None
        try:
            client.wait_for_workers(1, timeout=timeout)
        except TimeoutError:
            client.close()
            raise ConnectionError(f'the Dask scheduler at {address} has no worker '
                                  f'(start one: dask worker {address})') from None
        return cls(client, None, f'Dask scheduler {address}')

    @property
    def workers(self):
        """The workers' addresses."""
        return sorted(self.client.scheduler_info()['workers'])

    def run(self, function, arguments):
        from distributed import as_completed
        futures = {self.client.submit(function, *args, pure=False): index
                   for index, args in enumerate(arguments)}
        for future in as_completed(futures):
            yield futures[future], future.result()

    def run_shares(self, function, items):
        """``function(share)`` per worker on contiguous shares of ``items``, one task each
        (as many shares as workers, each asked of its own worker, another one only if that
        one is lost); yields ``(index, result)`` per item."""
        from distributed import as_completed
        items, workers = list(items), self.workers
        count = max(1, min(len(items), len(workers)))
        bounds = [round(i * len(items) / count) for i in range(count + 1)]
        futures = {self.client.submit(function, items[low:high], pure=False,
                                      workers=[worker], allow_other_workers=True): low
                   for low, high, worker in zip(bounds, bounds[1:], workers) if high > low}
        for future in as_completed(futures):
            for offset, result in enumerate(future.result()):
                yield futures[future] + offset, result

    def close(self):
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()

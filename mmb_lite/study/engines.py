"""Where a study's runs go: a local process pool, or a Dask distributed cluster.

Both engines call the same :func:`run_cell` in a worker process. It loads the cell's
scenario (from the text the driver ships: a worker need not have the study's files),
builds the :class:`~mmb_lite.experiment.Experiment` exactly as ``mmb-lite run`` does and
runs it into the run directory the driver named. **Workers write the run directories
themselves**, cycle by cycle, with atomic renames: so a killed worker or driver loses at
most the cycle in flight of each run in flight, a study's files never cross the network
twice, and the driver holds only small outcome records. On a cluster, the output
directory must therefore be on a file system every worker and the driver share (NFS,
Lustre, GPFS, ...); the driver checks that it sees each finished run's files and fails
the run with that advice if it does not.

:class:`LocalPool`  ``--jobs N`` processes on this machine (default: every core).
:class:`DaskCluster`  ``--scheduler ADDRESS`` (a running scheduler) or ``--scheduler local``
    (a ``distributed.LocalCluster`` of ``--jobs`` single-threaded worker processes, on
    loopback, over TLS with temporary credentials: no other local process can use it).
    ``--tls-ca-file/--tls-cert/--tls-key`` are the credentials for a running ``tls://``
    scheduler. Needs the ``[cluster]`` extra (``pip install "mmb-lite[cluster]"``).
"""

from __future__ import annotations

import contextlib
import os
import socket
import stat
import threading
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Iterable, Iterator

from ..errors import ScenarioError

CONNECT_TIMEOUT_S = 6.0       # with start-up and validation, `--scheduler` fails within ~10 s


def run_cell(task: dict) -> dict:
    """Run one cell in this process; never raises for a failed run (it is an outcome)."""
    from ..experiment import Experiment
    from ..runlog import clear_error, write_error
    from ..scenario import loads

    t0 = time.perf_counter()
    out = Path(task["out"])
    # A stale run of this cell (killed, interrupted, failed) is replaced as a whole by the
    # run's own writer, which refuses a directory a live run holds; the sweep's own record
    # of an earlier failure goes first.
    with contextlib.suppress(OSError, ScenarioError):
        clear_error(out)
    outcome = {"id": task["id"], "host": socket.gethostname(), "pid": os.getpid(), "status": "finished",
               "error": "", "run_wall_s": 0.0}
    try:
        sc = loads(task["text"], source=task["source"], overrides=task["overrides"])
        exp = Experiment(sc, backend=task["backend"], seed=task["seed"])
        t1 = time.perf_counter()
        exp.run(out=str(out), quiet=True)
        outcome["run_wall_s"] = time.perf_counter() - t1
    except Exception as exc:            # noqa: BLE001 -- a failed run is recorded, the study goes on
        outcome["status"] = "failed"
        outcome["error"] = f"{type(exc).__name__}: {exc}".splitlines()[0]
        with contextlib.suppress(OSError):     # an unwritable --out: the table still records it
            write_error(out, traceback.format_exc())
    outcome["cell_wall_s"] = time.perf_counter() - t0
    return outcome


def lost(task: dict, why: str) -> dict:
    """The outcome of a run whose worker died under it."""
    return {"id": task["id"], "host": "", "pid": 0, "status": "failed", "error": why,
            "run_wall_s": 0.0, "cell_wall_s": 0.0}


def _watch_driver(pid: int) -> None:
    """Worker initializer: exit when the driver is gone (``kill -9`` of the driver leaves no orphans)."""
    def watch():
        while True:
            time.sleep(1.0)
            try:
                os.kill(pid, 0)
            except ProcessLookupError:
                os._exit(1)
            except PermissionError:
                pass
    threading.Thread(target=watch, daemon=True, name="mmb-lite-driver-watch").start()


class LocalPool:
    """``jobs`` worker processes on this machine, at most ``jobs`` runs in flight.

    A worker that dies (``kill -9``, out of memory) breaks the pool: the runs then in
    flight are recorded as failed, a new pool takes the rest.
    """

    name = "local pool"

    def __init__(self, jobs: int | None = None):
        self.jobs = max(1, int(jobs or os.cpu_count() or 1))

    def __enter__(self) -> "LocalPool":
        return self

    def __exit__(self, *exc) -> None:
        pass

    def describe(self) -> str:
        return f"{self.jobs} local process{'es' if self.jobs > 1 else ''}"

    def _pool(self) -> ProcessPoolExecutor:
        return ProcessPoolExecutor(max_workers=self.jobs, initializer=_watch_driver, initargs=(os.getpid(),))

    def run(self, tasks: Iterable[dict]) -> Iterator[dict]:
        todo = list(tasks)[::-1]
        inflight: dict = {}
        pool = self._pool()
        try:
            while todo or inflight:
                while todo and len(inflight) < self.jobs:
                    t = todo.pop()
                    inflight[pool.submit(run_cell, t)] = t
                done, _ = wait(inflight, return_when=FIRST_COMPLETED)
                finished = [(fut, inflight.pop(fut)) for fut in done]
                broken = any(isinstance(fut.exception(), BrokenProcessPool) for fut, _ in finished)
                # refill the freed workers before the driver reads and tabulates the results,
                # so that no worker waits for the driver
                while not broken and todo and len(inflight) < self.jobs:
                    t = todo.pop()
                    inflight[pool.submit(run_cell, t)] = t
                for fut, t in finished:
                    if isinstance(fut.exception(), BrokenProcessPool):
                        yield lost(t, "the worker process died (killed, or out of memory)")
                    else:
                        yield fut.result()
                if broken:
                    for t in inflight.values():
                        yield lost(t, "the worker process died (killed, or out of memory)")
                    inflight.clear()
                    pool.shutdown(wait=False, cancel_futures=True)
                    pool = self._pool()
        finally:
            pool.shutdown(wait=False, cancel_futures=True)


def _distributed():
    try:
        import distributed
    except ImportError:
        raise ScenarioError("--scheduler", "", "needs Dask distributed: pip install \"mmb-lite[cluster]\"") from None
    return distributed


def _credential_file(source: str, path: str) -> None:
    """Refuse a credentials path that is not a regular file (stat only: a FIFO or a
    device is never opened, so it cannot hang the sweep; a symlink to a file is fine)."""
    try:
        st = os.stat(path)
    except OSError as exc:
        raise ScenarioError(source, "", f"cannot read {path}: {exc.strerror or exc}") from None
    if not stat.S_ISREG(st.st_mode):
        raise ScenarioError(source, "", f"{path} is not a regular file")


def _scheduler_address(address: str) -> str:
    """The address of ``--scheduler``: itself, or the one its scheduler file names ('' if none)."""
    if not address.endswith(".json"):
        return address
    from ..files import FileError, loads_json, read_file

    try:
        info = loads_json(read_file(address, 2**20), address)
    except FileError as exc:
        raise ScenarioError("--scheduler", "", f"{address} is not a Dask scheduler file ({exc.expected})") from None
    if not isinstance(info, dict) or not isinstance(info.get("address"), str) or "://" not in info["address"]:
        raise ScenarioError("--scheduler", "", f"{address} is not a Dask scheduler file (expected a JSON object "
                                               "with the scheduler's \"address\", like tls://host:8786)")
    return info["address"]


def _security(distributed, tls: tuple[str, str, str | None] | None, address: str):
    """The client's ``distributed.Security`` for a running scheduler at ``address``: from
    ``tls`` = (CA file, cert file, key file or None), else from Dask's configuration.
    ``None`` if Dask's configuration names a security loader (Dask then calls it)."""
    import dask

    scheme = (address.split("://", 1)[0] if "://" in address
              else dask.config.get("distributed.comm.default-scheme", "tcp")) if address else ""
    if tls:
        ca, cert, key = tls
        if not ca or not cert:
            raise ScenarioError("--tls-cert" if ca else "--tls-ca-file", "",
                                "give --tls-ca-file and --tls-cert together "
                                "(and --tls-key, unless the cert file holds the key too)")
        for flag, path in (("--tls-ca-file", ca), ("--tls-cert", cert), ("--tls-key", key)):
            if path is not None:
                _credential_file(flag, path)
        if scheme and scheme != "tls":
            raise ScenarioError("--scheduler", "", f"{address} is not a tls:// address: its connections would "
                                "not be encrypted; give the scheduler's tls:// address with the TLS credentials")
        sec = distributed.Security(tls_ca_file=ca, tls_client_cert=cert, tls_client_key=key,
                                   require_encryption=True)
        source = "--tls-cert"
    else:
        if dask.config.get("distributed.client.security-loader", None):
            return None
        source = "Dask's configuration (distributed.comm.tls.*)"
        try:
            sec = distributed.Security()
        except (TypeError, ValueError) as exc:
            raise ScenarioError(source, "", str(exc)) from None
        if scheme and scheme != "tls":
            if sec.require_encryption:
                raise ScenarioError("--scheduler", "", f"Dask's configuration requires encryption "
                                    f"(distributed.comm.require-encryption) and {address} is not a tls:// address")
            return sec
        for key, value in (("distributed.comm.tls.ca-file", sec.tls_ca_file),
                           ("distributed.comm.tls.client.cert", sec.tls_client_cert),
                           ("distributed.comm.tls.client.key", sec.tls_client_key)):
            if value and "\n" not in value:         # a path, not an in-memory PEM
                _credential_file(key, value)
        if scheme == "tls" and not (sec.tls_ca_file and sec.tls_client_cert):
            raise ScenarioError("--scheduler", "", f"{address} is a TLS scheduler: give the cluster's credentials "
                                "with --tls-ca-file, --tls-cert and --tls-key (or distributed.comm.tls.* in "
                                "Dask's configuration)")
    try:
        sec.get_connection_args("client")       # loads the files: a bad one is bad input, not a lost scheduler
    except (OSError, ValueError) as exc:        # ssl.SSLError is an OSError
        raise ScenarioError(source, "", f"cannot load the TLS credentials ({type(exc).__name__}: {exc})") from None
    return sec


class DaskCluster:
    """Runs on a Dask distributed cluster: ``address`` of a running scheduler
    (``tcp://host:8786``, or a ``dask-jobqueue`` cluster's ``scheduler_address``), the
    path of a scheduler file (``dask scheduler --scheduler-file PATH.json``), or
    ``"local"`` for a ``LocalCluster`` of ``jobs`` single-threaded worker processes on
    loopback. Dask reschedules the run of a worker that dies.

    Security: the local cluster listens on 127.0.0.1 only, over TLS with credentials made
    for it in memory (``Security.temporary()``), so that no other process can submit code
    to its workers. For a running scheduler, ``tls`` is ``(ca_file, cert_file, key_file)``
    (``--tls-ca-file/--tls-cert/--tls-key``; the key may be ``None`` if the cert file holds
    it); without it, Dask's own configuration (``distributed.comm.tls.*``) is used."""

    name = "Dask"

    def __init__(self, address: str, jobs: int | None = None, timeout: float = CONNECT_TIMEOUT_S,
                 tls: tuple[str, str, str | None] | None = None):
        self.address, self.jobs, self.timeout, self.tls = address, jobs, timeout, tls
        self.cluster = self.client = self.security = None

    def __enter__(self) -> "DaskCluster":
        import logging

        distributed = _distributed()
        if self.address == "local":
            if self.tls:
                raise ScenarioError("--tls-cert", "", "--scheduler local makes its own temporary credentials; "
                                    "--tls-ca-file/--tls-cert/--tls-key are for a running tls:// scheduler")
            try:
                self.security = distributed.Security.temporary()
            except ImportError:
                raise ScenarioError("--scheduler", "", "local needs the cryptography package for its TLS "
                                    "credentials: pip install \"mmb-lite[cluster]\"") from None
            import dask

            n = max(1, int(self.jobs or os.cpu_count() or 1))
            # the scheduler always serves HTTP (health, metrics) beside its TLS port: no routes,
            # on a free loopback port, so it tells nobody anything and two users never collide
            with dask.config.set({"distributed.scheduler.http.routes": [], "distributed.worker.http.routes": []}):
                self.cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                                        host="127.0.0.1", protocol="tls", security=self.security,
                                                        dashboard_address="127.0.0.1:0", scheduler_kwargs={"dashboard": False},
                                                        silence_logs=logging.ERROR)
            self.client = distributed.Client(self.cluster, security=self.security)
        else:
            address = _scheduler_address(self.address)      # a scheduler file is read here, bounded
            self.security = _security(distributed, self.tls, address)
            try:
                self.client = distributed.Client(address=address, timeout=f"{self.timeout}s", security=self.security)
            except (OSError, TimeoutError, ValueError, RuntimeError) as exc:
                hint = ("; with TLS, check that the certificates are the cluster's (signed by the CA that "
                        "its scheduler trusts)" if self.security is not None and self.security.tls_ca_file else "")
                raise ScenarioError("--scheduler", "", f"cannot reach a Dask scheduler at {self.address} "
                                    f"within {self.timeout:.0f} s ({type(exc).__name__}: {exc}){hint}") from None
        return self

    def __exit__(self, *exc) -> None:
        if self.client is not None:
            self.client.close()
        if self.cluster is not None:
            self.cluster.close()

    def describe(self) -> str:
        n = len(self.client.scheduler_info().get("workers", {})) if self.client else 0
        where = "a local Dask cluster" if self.address == "local" else f"Dask scheduler {self.address}"
        return f"{where} ({n} workers)"

    def run(self, tasks: Iterable[dict]) -> Iterator[dict]:
        distributed = _distributed()
        tasks = list(tasks)
        token = f"{os.getpid()}-{time.time_ns()}"
        futures = {self.client.submit(run_cell, t, key=f"mmb-lite-{t['id']}-{token}", pure=False): t
                   for t in tasks}
        try:
            for fut in distributed.as_completed(futures):
                try:
                    yield fut.result()
                except Exception as exc:    # noqa: BLE001 -- KilledWorker, a lost connection, ...
                    yield lost(futures[fut], f"{type(exc).__name__}: {exc}".splitlines()[0])
        finally:
            for fut in futures:
                fut.cancel()

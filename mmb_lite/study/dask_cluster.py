"""``--scheduler``: the runs of a study on a Dask distributed cluster — a running scheduler
(its address or scheduler file, with the TLS credentials of the client) or a local cluster
on loopback over TLS with temporary credentials. Needs the ``[cluster]`` extra."""

from __future__ import annotations

import os
import stat
import time
from typing import Any, Callable, Iterable, Iterator

from ..errors import ScenarioError
from .worker import lost, run_cell

CONNECT_TIMEOUT_S = 6.0       # how long a client waits for a running scheduler (--scheduler ADDRESS), s


def _distributed():
    """The ``distributed`` package; :class:`ScenarioError` naming the extra if it is not installed."""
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
        self.cluster: Any = None             # the local cluster (address local), once opened
        self.client: Any = None              # a distributed.Client, once opened
        self.security: Any = None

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
        return f"{where} ({n} worker{'' if n == 1 else 's'})"

    def run(self, tasks: Iterable[dict], work: Callable[[dict], dict] | None = None) -> Iterator[dict]:
        """The outcome of ``work(task)`` (default :func:`run_cell`) for every task, as they finish."""
        distributed = _distributed()
        work = work or run_cell
        tasks = list(tasks)
        token = f"{os.getpid()}-{time.time_ns()}"
        futures = {self.client.submit(work, t, key=f"mmb-lite-{t['id']}-{token}", pure=False): t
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

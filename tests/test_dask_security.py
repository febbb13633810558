"""`--scheduler local` is a TLS cluster on loopback that only its own driver can use
(a trust boundary); `--tls-ca-file/--tls-cert/--tls-key` take a real cluster's
credentials, and bad ones are bad input (exit 2, one `error:` line).

One LocalCluster of one worker serves the module (closed after it: an idle cluster's
processes keep taking CPU). A sweep runs on it as a client with its credentials given as
files, and gives the local pool's results. Each refused connection is followed by
a check that a canary function never ran; the positive control (the cluster's own
credentials run the same canary) shows the canary would have been seen.
"""

import csv
import gc
import importlib.util
import json
import os
import socket
import ssl

import pytest

if importlib.util.find_spec("distributed") is None:       # imported by the tests that run, not at collection
    pytest.skip("distributed is not installed", allow_module_level=True)

from mmb_lite import cli                                    # noqa: E402
from mmb_lite.study.engines import DaskCluster              # noqa: E402

from helpers import ROOT                                   # noqa: E402


def _canary_of(path):
    """A task that leaves a file behind (a closure: shipped by value, no import on the worker)."""
    target = str(path)

    def canary():
        with open(target, "w") as fh:
            fh.write("ran")
        return os.getpid()

    return canary


def _submit(address, path, **client_kwargs):
    import distributed

    with distributed.Client(address, timeout="2s", **client_kwargs) as client:
        return client.submit(_canary_of(path), pure=False).result(timeout=10)


def _forget_failed_clients():
    """Close a Client that failed in its constructor now: its __del__ would otherwise run
    whenever the collector next does, possibly in the start-up of the next Client's IO loop,
    where it waits for the lock that start-up holds (a 10 s stall, then an AssertionError)."""
    gc.collect()


pytestmark = pytest.mark.xdist_group("dask")      # one test process starts the cluster they share


@pytest.fixture(scope="module")
def local():
    with DaskCluster("local", jobs=1) as dc:       # a worker is two processes (it and its nanny)
        yield dc


@pytest.fixture(scope="module")
def own():
    """Credentials of another party: a self-signed certificate and key of its own."""
    import distributed

    return distributed.Security.temporary()


def test_the_local_cluster_listens_on_loopback_over_tls_only(local):
    addr = local.cluster.scheduler_address
    assert addr.startswith("tls://127.0.0.1:")
    assert local.client.scheduler.address == addr
    workers = local.client.scheduler_info()["workers"]
    assert len(workers) == 1
    for waddr, info in workers.items():
        assert waddr.startswith("tls://127.0.0.1:")
        assert info["nanny"].startswith("tls://127.0.0.1:")
    assert local.security.require_encryption


def test_the_local_schedulers_http_server_serves_nothing_on_a_loopback_port(local):
    """Dask always starts an HTTP server beside the scheduler: it listens on loopback, on a
    port of its own (not the shared 8787), and answers every page with 404."""
    import urllib.error
    import urllib.request

    port = local.cluster.scheduler.http_server.port
    assert port != 8787
    for page in ("/", "/health", "/metrics", "/info/main/workers.html", "/status"):
        with pytest.raises(urllib.error.HTTPError) as exc:
            urllib.request.urlopen(f"http://127.0.0.1:{port}{page}", timeout=5)
        assert exc.value.code == 404, page


def test_a_client_with_the_clusters_credentials_runs_code(local, tmp_path):
    canary = tmp_path / "ran"
    pid = _submit(local.cluster.scheduler_address, canary, security=local.security)
    assert canary.read_text() == "ran" and pid != os.getpid()       # it ran, in a worker process


def test_a_client_without_the_clusters_credentials_cannot_run_code(local, own, tmp_path):
    addr = local.cluster.scheduler_address
    canary = tmp_path / "ran"
    # no credentials at all (Dask's default configuration)
    with pytest.raises((TypeError, OSError)):
        _submit(addr, canary)
    _forget_failed_clients()
    # a certificate of its own, trusting the cluster's: the scheduler must refuse it
    import distributed

    intruder = distributed.Security(tls_ca_file=local.security.tls_ca_file, tls_client_cert=own.tls_client_cert,
                                    tls_client_key=own.tls_client_key, require_encryption=True)
    with pytest.raises(OSError):          # the scheduler's alert, or the connection it closed
        _submit(addr, canary, security=intruder)
    _forget_failed_clients()
    assert not canary.exists()


def test_the_scheduler_refuses_plain_tcp_and_unknown_certificates(local, own, tmp_path):
    host, port = local.cluster.scheduler_address.removeprefix("tls://").rsplit(":", 1)
    # plaintext (a Dask frame's first bytes): the TLS listener resets or closes the connection
    with socket.create_connection((host, int(port)), timeout=3) as s:
        s.sendall(b"\x02" + b"\x00" * 63)
        try:
            assert s.recv(100) == b""
        except ConnectionResetError:
            pass

    def handshake(cert_pem, key_pem):
        """A TLS client that does not check the server, presenting this certificate:
        True if the connection is still open 0.5 s after the handshake."""
        ctx = ssl.SSLContext(ssl.PROTOCOL_TLS_CLIENT)
        ctx.check_hostname, ctx.verify_mode = False, ssl.CERT_NONE
        (tmp_path / "c.pem").write_text(cert_pem)
        (tmp_path / "k.pem").write_text(key_pem)
        ctx.load_cert_chain(tmp_path / "c.pem", tmp_path / "k.pem")
        with socket.create_connection((host, int(port)), timeout=3) as raw, \
                ctx.wrap_socket(raw, server_hostname="dask-internal") as s:
            s.settimeout(0.5)
            try:
                return s.recv(1) != b""          # the scheduler speaks only when spoken to
            except TimeoutError:
                return True
            except (ssl.SSLError, ConnectionResetError):
                return False

    assert not handshake(own.tls_client_cert, own.tls_client_key)
    assert handshake(local.security.tls_client_cert, local.security.tls_client_key)     # the control


def _csv(path):
    with open(path, newline="") as fh:
        return [{k: v for k, v in r.items() if not k.startswith("wall")} for r in csv.DictReader(fh)]


def test_a_sweep_on_a_running_tls_cluster_gives_the_local_pools_results(local, tmp_path):
    """The sweep as a client of a running cluster, its credentials as PEM files (what
    --tls-ca-file/--tls-cert/--tls-key take of a real cluster's): two cells on its worker
    (tests/test_sweep.py's slow --scheduler local test runs them one per worker)."""
    sec, pem = local.security, {}
    for name, text in (("ca", sec.tls_ca_file), ("cert", sec.tls_client_cert), ("key", sec.tls_client_key)):
        pem[name] = tmp_path / f"{name}.pem"
        pem[name].write_text(text)
    address = local.cluster.scheduler_address
    sweep = ["sweep", str(ROOT / "scenarios/paper_exp1.toml"), "--seeds", "3", "--grid", "protocol.epochs=1,2",
             "--set", "protocol.max_cycles=2", "--set", "protocol.t_max_s=3", "--jobs", "1", "--quiet"]
    assert cli.main([*sweep, "--out", str(tmp_path / "pool")]) == 0
    assert cli.main([*sweep, "--out", str(tmp_path / "dask"), "--scheduler", address, "--tls-ca-file", str(pem["ca"]),
                     "--tls-cert", str(pem["cert"]), "--tls-key", str(pem["key"])]) == 0
    for table in ("results.csv", "cycles.csv"):
        dask = _csv(tmp_path / "dask" / table)
        assert len(dask) >= 2 and dask == _csv(tmp_path / "pool" / table)
    engine = json.loads((tmp_path / "dask" / "study.json").read_text())["engine"]
    assert engine == f"Dask scheduler {address} (1 worker)"


def _sweep(tmp_path, *extra):
    return cli.main(["sweep", str(ROOT / "scenarios/paper_exp1.toml"), "--seeds", "1", "--out", str(tmp_path / "x"),
                     "--quiet", "--set", "protocol.epochs=2", "--set", "protocol.max_cycles=2", *extra])


@pytest.fixture
def creds(tmp_path, own):
    """Real PEM files (the same self-signed certificate as CA and client certificate)."""
    (tmp_path / "ca.pem").write_text(own.tls_ca_file)
    (tmp_path / "key.pem").write_text(own.tls_client_key)
    return str(tmp_path / "ca.pem"), str(tmp_path / "ca.pem"), str(tmp_path / "key.pem")


@pytest.mark.parametrize("case, scheduler, message", [
    ("missing ca", "tls://127.0.0.1:1", "--tls-ca-file: cannot read "),
    ("fifo key", "tls://127.0.0.1:1", "--tls-key: "),
    ("not pem", "tls://127.0.0.1:1", "--tls-cert: cannot load the TLS credentials"),
    ("tcp", "tcp://127.0.0.1:1", "is not a tls:// address"),
    ("local", "local", "--scheduler local makes its own temporary credentials"),
    ("no scheduler", None, "are for a running Dask scheduler"),
    ("tls without", "tls://127.0.0.1:1", "is a TLS scheduler: give the cluster's credentials"),
])
def test_bad_tls_options_are_one_error_line_and_exit_2(tmp_path, capsys, creds, case, scheduler, message):
    ca, cert, key = creds
    if case == "missing ca":
        ca = str(tmp_path / "no-such-ca.pem")
    elif case == "fifo key":
        key = str(tmp_path / "fifo")
        os.mkfifo(key)                  # opening it would block: it must be refused unopened
    elif case == "not pem":
        cert = str(tmp_path / "junk.pem")
        (tmp_path / "junk.pem").write_text("not a certificate\n")
    extra = ["--scheduler", scheduler] if scheduler else []
    if case != "tls without":
        extra += ["--tls-ca-file", ca, "--tls-cert", cert, "--tls-key", key]
    code = _sweep(tmp_path, *extra)
    err = capsys.readouterr().err
    assert code == 2 and err.startswith("error: ") and err.count("\n") == 1, err
    assert message in err, err
    if case == "fifo key":
        assert "is not a regular file" in err
    assert not (tmp_path / "x").exists()

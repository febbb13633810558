"""The facts of the machine a run or a timing was made on (host, cores, CPU, load), and
the busy and stolen CPU time of the whole machine: what a timing needs beside it to be
read (was the machine quiet?)."""

from __future__ import annotations

import contextlib
import os
import platform
import socket


def _proc_stat() -> tuple[float, float] | None:
    try:
        with open("/proc/stat", encoding="ascii") as fh:
            f = fh.readline().split()
        user, nice, system, _idle, _iowait, irq, softirq, steal = (int(v) for v in f[1:9])
        tick = os.sysconf("SC_CLK_TCK")
        return (user + nice + system + irq + softirq + steal) / tick, steal / tick
    except (OSError, ValueError, IndexError):
        return None


def busy_cpu_seconds() -> float | None:
    """CPU seconds the whole machine has spent busy since boot (Linux ``/proc/stat``), or
    None elsewhere. The difference over a measurement, less the measurement's own CPU time,
    is what other processes (and the hypervisor) took: the check that a timing was made on
    a quiet machine."""
    t = _proc_stat()
    return None if t is None else t[0]


def stolen_cpu_seconds() -> float | None:
    """CPU seconds a virtual machine's hypervisor gave to others since boot (``steal`` of
    ``/proc/stat``), or None where unknown: time the machine's cores were not there at all."""
    t = _proc_stat()
    return None if t is None else t[1]


def machine() -> dict:
    """The facts of this machine a timing needs beside it."""
    try:
        load = [round(v, 2) for v in os.getloadavg()]
    except OSError:
        load = None
    cpu = platform.processor() or ""
    with contextlib.suppress(OSError), open("/proc/cpuinfo", encoding="utf-8") as fh:
        cpu = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), cpu)
    return {"host": socket.gethostname(), "cpus": os.cpu_count(), "cpu": cpu, "platform": platform.platform(),
            "python": platform.python_version(), "load_average": load}

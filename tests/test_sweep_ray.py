"""The sweep on Ray: each run a task, crashes and hangs recorded as on the process pool, the
same table as the pool's, and every socket Ray listens on bound to 127.0.0.1.

A Ray head is started by this module on this machine, loopback only, for the tests that
need a cluster address; ``--ray local`` starts its own. Which sockets Ray's processes listen
on is read from ``/proc/net/{tcp,tcp6,udp,udp6}``, matched to the processes by inode.
"""

from __future__ import annotations

import csv
import importlib.util
import io
import ipaddress
import os
import subprocess
import sys
import time
from collections.abc import Iterator
from functools import partial
from pathlib import Path
from typing import Any

import pytest
from test_sweep_parallel import FOAM_BRICK, faulty, quick

from experiments import sweep, sweep_ray, sweep_table

TESTS = Path(__file__).resolve().parent
RH8D = [sys.executable, "-m", "experiments.command"]
needs_ray = pytest.mark.skipif(importlib.util.find_spec("ray") is None,
                               reason="the cluster extra is not installed (bash "
                               "scripts/bootstrap installs it)")
#: Two real runs: the foam brick in both its grasps at its own friction, by the synergy law.
SELECTION = ["--objects", "foam_brick", "--frictions", "1.0", "--controllers", "synergy"]

Listener = tuple[str, str, ipaddress.IPv4Address | ipaddress.IPv6Address, int]


def descendants(root: int) -> set[int]:
    """``root`` and every process under it."""
    children: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            children.setdefault(int(stat.rpartition(")")[2].split()[1]), []).append(
                int(entry.name))
    found, todo = set(), [root]
    while todo:
        pid = todo.pop()
        found.add(pid)
        todo += children.get(pid, [])
    return found


def _address(field: str) -> tuple[ipaddress.IPv4Address | ipaddress.IPv6Address, int]:
    """``/proc/net``'s ``ADDR:PORT`` (the address in 32-bit words of host byte order)."""
    hex_address, _, hex_port = field.partition(":")
    raw = bytes.fromhex(hex_address)
    ordered = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))
    return ipaddress.ip_address(ordered), int(hex_port, 16)


def listeners(pids: set[int]) -> set[Listener]:
    """(process name, protocol, address, port) of each TCP socket in LISTEN and each UDP
    socket that the processes hold."""
    owner: dict[int, int] = {}
    for pid in pids:
        try:
            fds = list(Path(f"/proc/{pid}/fd").iterdir())
        except OSError:
            continue
        for fd in fds:
            try:
                target = os.readlink(fd)
            except OSError:
                continue
            if target.startswith("socket:["):
                owner[int(target[8:-1])] = pid
    found: set[Listener] = set()
    for protocol in ("tcp", "tcp6", "udp", "udp6"):
        for line in Path(f"/proc/net/{protocol}").read_text().splitlines()[1:]:
            fields = line.split()
            inode = int(fields[9])
            if inode in owner and (protocol.startswith("udp") or fields[3] == "0A"):
                try:
                    name = Path(f"/proc/{owner[inode]}/comm").read_text().strip()
                except OSError:
                    name = "?"
                found.add((name, protocol, *_address(fields[1])))
    return found


def on_loopback(address: ipaddress.IPv4Address | ipaddress.IPv6Address) -> bool:
    mapped = address.ipv4_mapped if isinstance(address, ipaddress.IPv6Address) else None
    return address.is_loopback or (mapped is not None and mapped.is_loopback)


def test_the_listener_check_reads_each_sockets_address() -> None:
    import socket

    # Two loopback addresses (nothing here may listen elsewhere), and IPv6 where there is.
    with socket.socket() as first, socket.socket() as second, \
            socket.socket(socket.AF_INET6) as six:
        for sock, address in ((first, "127.0.0.1"), (second, "127.0.0.2"), (six, "::1")):
            sock.bind((address, 0))
            sock.listen()
        expected = {(ipaddress.ip_address(sock.getsockname()[0]), sock.getsockname()[1])
                    for sock in (first, second, six)}
        found = {(address, port) for _, _, address, port in listeners({os.getpid()})}
    assert expected <= found
    assert not on_loopback(ipaddress.ip_address("0.0.0.0"))
    assert not on_loopback(ipaddress.ip_address("::"))
    assert not on_loopback(ipaddress.ip_address("192.0.2.2"))
    assert on_loopback(ipaddress.ip_address("::ffff:127.0.0.1"))


def test_without_ray_the_option_is_one_line_that_says_how_to_install_it() -> None:
    code = ("import sys; sys.modules['ray'] = None\n"  # as if the extra were not installed
            "from experiments.command import main\n"
            "sys.exit(main(['sweep', '--ray', 'local', '--objects', 'foam_brick']))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=120, check=False)
    assert result.returncode == 2 and result.stdout == ""
    (line,) = result.stderr.splitlines()
    assert line.startswith("rh8d sweep: error: argument --ray: Ray is not installed")
    assert line.endswith("pip install rh8d-sdk[cluster]")


@needs_ray
def test_an_unreachable_cluster_is_one_line_and_leaves_the_table_alone(tmp_path: Path) -> None:
    import socket

    with socket.socket() as sock:  # a port nothing listens on once it is closed
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    (tmp_path / "sweep.csv").write_text("before\n")
    result = subprocess.run([*RH8D, "sweep", *SELECTION, "--ray", f"127.0.0.1:{port}",
                             "--out", str(tmp_path)], capture_output=True, text=True,
                            timeout=120, check=False)
    assert result.returncode == 1 and result.stdout == ""
    (line,) = result.stderr.splitlines()
    assert line.startswith(f"rh8d sweep: no Ray cluster reachable at 127.0.0.1:{port}: ")
    assert (tmp_path / "sweep.csv").read_text() == "before\n"


def test_addresses_on_this_machine_are_kept_on_loopback() -> None:
    for address in ("local", "127.0.0.1:6379", "localhost:6379", "[::1]:6379", "127.0.0.2:1"):
        assert sweep_ray.on_this_machine(address), address
    for address in ("10.0.0.5:6379", "head.example.org:6379", "ray://head:10001", "auto"):
        assert not sweep_ray.on_this_machine(address), address


@pytest.fixture(scope="module")
def ray_head() -> Iterator[tuple[Any, str]]:
    """A Ray head in this process, on loopback only; Ray and its GCS address."""
    saved = dict(os.environ)
    os.environ.update(sweep_ray.LOCAL_ENVIRONMENT)  # before Ray is imported
    # Ray's workers import this module's runs by name, as the pool's do.
    os.environ["PYTHONPATH"] = os.pathsep.join(filter(None, [str(TESTS),
                                                             saved.get("PYTHONPATH")]))
    import ray

    ray.init(address="local", _node_ip_address="127.0.0.1", include_dashboard=False,
             num_cpus=2, log_to_driver=False, logging_level="WARNING")
    # Both workers started and the sweep imported, so that a run's time is the run's.
    warm_up = ray.remote(num_cpus=1)(sweep.run_measured)
    ray.get([warm_up.remote(quick, case, TESTS) for case in FOAM_BRICK[:4]])
    try:
        yield ray, ray.get_runtime_context().gcs_address
    finally:
        ray.shutdown()
        os.environ.clear()
        os.environ.update(saved)


def _assert_all_on_loopback(found: set[Listener], expected: set[str]) -> None:
    assert {name for name, *_ in found} >= expected, found  # the check saw Ray's servers
    elsewhere = {entry for entry in found if not on_loopback(entry[2])}
    assert not elsewhere, f"listening off loopback: {sorted(map(str, elsewhere))}"


@needs_ray
@pytest.mark.slow
def test_ray_tasks_record_crashes_and_hangs_and_ray_stays_on_loopback(
        ray_head: tuple[Any, str], tmp_path: Path) -> None:
    ray, address = ray_head
    assert address.startswith("127.0.0.1:")
    runner = partial(sweep_ray.run_ray, address=address, run_timeout_s=20.0, run=faulty)
    rows = sweep.run_sweep(FOAM_BRICK, tmp_path, stream=io.StringIO(), runner=runner)
    errors = {(r["grasp_type"], r["controller"]): str(r["error"]) for r in rows}
    assert errors.pop(("pinch", "open_loop_tight")).startswith("WorkerCrashedError: ")
    assert errors.pop(("pinch", "open_loop_loose")).startswith("WorkerCrashedError: ")
    assert errors.pop(("pinch", "per_finger")) == "timed out: no result after 20 s, task cancelled"
    assert set(errors.values()) == {""}
    assert [sweep_table.key(r) for r in rows] == [c.key for c in FOAM_BRICK]
    assert ray.is_initialized()  # the test's own Ray is left running for the next test
    _assert_all_on_loopback(listeners(descendants(os.getpid())), {"gcs_server", "raylet"})


def _watched(argv: list[str], out: Path, timeout_s: float = 300.0) -> set[Listener]:
    """Run ``argv`` to its end; every socket that it and the processes under it listened on
    meanwhile, read every 0.2 s."""
    out.mkdir(parents=True)
    with (out / "stdout").open("w") as stdout, (out / "stderr").open("w") as stderr:
        process = subprocess.Popen(argv, stdout=stdout, stderr=stderr)
        found: set[Listener] = set()
        deadline = time.monotonic() + timeout_s
        while process.poll() is None:
            found |= listeners(descendants(process.pid))
            if time.monotonic() > deadline:
                process.kill()
            time.sleep(0.2)
    assert process.returncode == 0, (out / "stderr").read_text()
    return found


def _table(out: Path) -> list[dict[str, str]]:
    with (out / "sweep.csv").open() as f:
        rows = list(csv.DictReader(f))
    for row in rows:
        assert float(row.pop("wall_s")) > 0
    return rows


@needs_ray
@pytest.mark.slow
def test_the_sweep_on_a_cluster_and_on_ray_local_gives_the_pools_table(
        ray_head: tuple[Any, str], tmp_path: Path) -> None:
    _, address = ray_head
    _watched([*RH8D, "sweep", *SELECTION, "--workers", "2", "--out", str(tmp_path / "pool")],
             tmp_path / "pool")
    on_cluster = _watched([*RH8D, "sweep", *SELECTION, "--ray", address,
                           "--out", str(tmp_path / "cluster")], tmp_path / "cluster")
    local = _watched([*RH8D, "sweep", *SELECTION, "--ray", "local",
                      "--out", str(tmp_path / "local")], tmp_path / "local")
    pool = _table(tmp_path / "pool")
    assert [(r["object"], r["grasp_type"]) for r in pool] == [("foam_brick", "pinch"),
                                                              ("foam_brick", "tripod")]
    assert _table(tmp_path / "cluster") == pool
    assert _table(tmp_path / "local") == pool
    _assert_all_on_loopback(on_cluster, {"python"})  # the driver's own server
    _assert_all_on_loopback(local, {"gcs_server", "raylet"})

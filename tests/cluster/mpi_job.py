"""`mpirun -n N frameless serve --mpi` on loopback, for the cluster tests and the scaling
benchmark: oversubscribed (ranks x threads may exceed the cores), no core binding, Open MPI's
shared-memory transport and its control channel on the loopback interface only."""
import os
import re
import shutil
import signal
import subprocess
import time
import urllib.request

from conftest import BUILD


def mpirun_command(ranks):
    mpirun = shutil.which("mpirun")
    if not mpirun:
        raise AssertionError("mpirun missing: run deploy/install-deps.sh (openmpi-bin)")
    # --bind-to none: Open MPI would pin each rank to one core, where its render threads, its
    # network thread (rank 0) and its link thread then queue behind each other (measured: a
    # client got 10 deltas a second instead of 96).
    return [mpirun, "-n", str(ranks), "--oversubscribe", "--bind-to", "none", "--mca", "btl", "self,vader",
            "--mca", "oob_tcp_if_include", "lo", "--mca", "btl_tcp_if_include", "lo"]


def mpi_environment():
    env = dict(os.environ)
    if os.geteuid() == 0:  # Open MPI refuses root unless told: CI and this machine run tests as root
        env.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    return env


class MpiServer:
    """The job; .port, .http, .ws as LiveServer; rank_pid(r) the process of rank r."""

    def __init__(self, ranks, *args, threads=1, width=96, height=64, timeout=60):
        self.ranks = ranks
        self.process = subprocess.Popen(
            [*mpirun_command(ranks), str(BUILD / "bin" / "frameless"), "serve", "--mpi", "--port", "0", "--bind",
             "127.0.0.1", "--threads", str(threads), "--width", str(width), "--height", str(height), *map(str, args)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=mpi_environment(), start_new_session=True)
        deadline = time.monotonic() + timeout
        line = ""
        while time.monotonic() < deadline:
            line = self.process.stdout.readline()
            if not line or "http://" in line:
                break
        match = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
        if not match:
            self.kill()
            raise RuntimeError(f"the MPI job did not start: {line!r} {self.process.stderr.read()}")
        self.url_line = line
        self.port = int(match.group(1))
        self.http = f"http://127.0.0.1:{self.port}"
        self.ws = f"ws://127.0.0.1:{self.port}/ws"

    def metrics(self):
        values = {}
        with urllib.request.urlopen(self.http + "/metrics", timeout=10) as r:
            for line in r.read().decode().splitlines():
                if line and not line.startswith("#"):
                    name, value = line.rsplit(" ", 1)
                    values[name] = float(value)
        return values

    def rank_pid(self, rank, timeout=30):
        """The pid of rank `rank` (Open MPI tells each process its rank in its environment)."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for pid in subprocess.run(["pgrep", "-P", str(self.process.pid)], capture_output=True,
                                      text=True).stdout.split():
                try:
                    environ = open(f"/proc/{pid}/environ", "rb").read().split(b"\0")
                except OSError:
                    continue
                if f"OMPI_COMM_WORLD_RANK={rank}".encode() in environ:
                    return int(pid)
            time.sleep(0.05)
        raise AssertionError(f"no process of rank {rank}")

    def stop(self, timeout=30):
        """SIGTERM to rank 0, which closes its clients and tells every rank to stop; returns
        mpirun's exit code (0 when every rank finished cleanly). SIGTERM to mpirun itself stops
        the job too, but mpirun then reports the job as killed (exit 1) whatever the ranks did."""
        if self.process.poll() is None:
            os.kill(self.rank_pid(0), signal.SIGTERM)
            try:
                self.process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.kill()
        return self.process.returncode

    def kill(self):
        if self.process.poll() is None:
            os.killpg(self.process.pid, signal.SIGKILL)
            self.process.wait()

"""A live `frameless serve` on a free loopback port, for the service tests."""
import re
import resource
import signal
import subprocess
import time
import urllib.error
import urllib.request

from conftest import BUILD


class LiveServer:
    def __init__(self, *args, width=96, height=64, threads=2, fd_limit=None, env=None):
        def limit_fds():
            if fd_limit:
                resource.setrlimit(resource.RLIMIT_NOFILE, (fd_limit, fd_limit))
        self.process = subprocess.Popen(
            [str(BUILD / "bin" / "frameless"), "serve", "--port", "0", "--bind", "127.0.0.1", "--width", str(width),
             "--height", str(height), "--threads", str(threads), *map(str, args)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=limit_fds, env=env)
        line = self.process.stdout.readline()
        match = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
        if not match:
            self.process.kill()
            raise RuntimeError(f"server did not start: {line!r} {self.process.stderr.read()}")
        self.port = int(match.group(1))
        self.http = f"http://127.0.0.1:{self.port}"
        self.ws = f"ws://127.0.0.1:{self.port}/ws"

    def get(self, path, headers=None):
        request = urllib.request.Request(self.http + path, headers=headers or {})
        with urllib.request.urlopen(request, timeout=10) as r:
            return r.status, r.read().decode()

    def wait_for_metrics(self, condition, timeout=30, path="/metrics", headers=None):
        """Polls /metrics until condition(values) holds; returns the values (asserts on time-out)."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                values = self.metrics(path, headers)
            except urllib.error.HTTPError as e:  # 503 while connections are still being given back
                assert e.code == 503 and time.monotonic() < deadline, e
                continue
            if condition(values):
                return values
            assert time.monotonic() < deadline, f"metrics never met the condition: {values}"
            time.sleep(0.05)

    def metrics(self, path="/metrics", headers=None):
        values = {}
        for line in self.get(path, headers)[1].splitlines():
            if line and not line.startswith("#"):
                name, value = line.rsplit(" ", 1)
                values[name] = float(value)
        return values

    def stop(self, sig=signal.SIGTERM, timeout=15):
        if self.process.poll() is None:
            self.process.send_signal(sig)
            try:
                self.process.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        return self.process.returncode

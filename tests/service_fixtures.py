"""A live `frameless serve` on a free loopback port, for the service tests."""
import re
import signal
import subprocess
import time
import urllib.request

from conftest import BUILD


class LiveServer:
    def __init__(self, *args, width=96, height=64, threads=2):
        self.process = subprocess.Popen(
            [str(BUILD / "bin" / "frameless"), "serve", "--port", "0", "--bind", "127.0.0.1", "--width", str(width),
             "--height", str(height), "--threads", str(threads), *map(str, args)],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.process.stdout.readline()
        match = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
        if not match:
            self.process.kill()
            raise RuntimeError(f"server did not start: {line!r} {self.process.stderr.read()}")
        self.port = int(match.group(1))
        self.http = f"http://127.0.0.1:{self.port}"
        self.ws = f"ws://127.0.0.1:{self.port}/ws"

    def get(self, path):
        with urllib.request.urlopen(self.http + path, timeout=10) as r:
            return r.status, r.read().decode()

    def metrics(self):
        values = {}
        for line in self.get("/metrics")[1].splitlines():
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

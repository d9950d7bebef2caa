"""A live `frameless serve` on a free loopback port, for the service tests."""
import asyncio
import re
import resource
import signal
import subprocess
import time
import urllib.error
import urllib.request

from websockets.asyncio.client import connect

from conftest import BUILD
from frameless_client import protocol as p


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


class Client:
    """A minimal viewer: hello, then deltas applied to a framebuffer and acknowledged."""

    def __init__(self, ws, hello):
        self.ws, self.hello = ws, hello
        self.fb = p.Framebuffer(hello["width"], hello["height"])
        self.deltas, self.texts = [], []
        self.camera_seq = 0

    async def send_camera(self, nudge=0.0):
        """The hello's camera, its eye moved nudge along x (the server renders it afresh)."""
        c = self.hello["camera"]
        self.camera_seq += 1
        await self.ws.send(p.camera(self.camera_seq, time.monotonic() * 1000, [c["eye"][0] + nudge, *c["eye"][1:]],
                                    c["look_at"], c["up"], c["fov"]))

    @classmethod
    async def open(cls, url, encoding="raw", session=None):
        ws = await connect(url + (f"?session={session}" if session else ""), max_size=p.MAX_DELTA_BYTES)
        await ws.send(p.hello(encoding=encoding))
        hello = p.parse_server_message(await asyncio.wait_for(ws.recv(), 10))
        assert hello["type"] == "hello"
        return cls(ws, hello)

    async def pump(self, seconds, ack=True, steer=False):
        """Receives for `seconds`, acknowledging each delta; returns the deltas received. A
        converged View sends nothing more: steer moves the camera every 50 ms so it renders on."""
        got = []
        deadline = time.monotonic() + seconds
        next_camera = time.monotonic()
        while (left := deadline - time.monotonic()) > 0:
            if steer and time.monotonic() >= next_camera:
                await self.send_camera(0.01 * (self.camera_seq % 2))
                next_camera = time.monotonic() + 0.05
            m = await next_message(self, min(left, 0.05) if steer else left)
            if m is None:
                if steer:
                    continue
                break
            if isinstance(m, bytes):
                d = p.decode_delta(m)
                if (d.width, d.height) != (self.fb.width, self.fb.height):
                    self.fb = p.Framebuffer(d.width, d.height)
                self.fb.apply(d)
                got.append(d)
                if ack:
                    await self.ws.send(p.ack(d.sequence))
            else:
                msg = p.parse_server_message(m)
                self.texts.append(msg)
                if msg["type"] == "hello":
                    self.fb = p.Framebuffer(msg["width"], msg["height"])
        self.deltas += got
        return got


async def next_message(holder, timeout):
    """The next message of holder.ws, or None after `timeout`. A timed-out receive is kept for
    the next call, never cancelled: cancelling one mid-message breaks the websockets client."""
    pending = getattr(holder, "pending", None) or asyncio.ensure_future(holder.ws.recv())
    done, _ = await asyncio.wait({pending}, timeout=timeout)
    if not done:
        holder.pending = pending
        return None
    holder.pending = None
    return pending.result()


def run(coro):
    return asyncio.run(asyncio.wait_for(coro, 120))

#!/usr/bin/env python3
"""The figures issue 10 asks for, measured against a live `frameless serve` on loopback (a
measurement, not a test: make test does not run it). Bounded in count and time, loopback only.

  .venv/bin/python tests/load/abuse_figures.py [--reconnects 1000] [--width 1280 --height 720]

Prints one JSON object: RSS, fds and threads before and after N reconnects (each a hello and
one delta), the leak check of bad clients (sessions and Views left), and how long SIGTERM takes
with a client that stopped reading."""
import argparse
import asyncio
import json
import os
import pathlib
import re
import signal
import subprocess
import sys
import time
import urllib.request

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "client"))
from frameless_client import protocol as p  # noqa: E402
from websockets.asyncio.client import connect  # noqa: E402


def start(width, height):
    proc = subprocess.Popen([str(ROOT / "build" / "bin" / "frameless"), "serve", "--port", "0", "--threads", "2",
                             "--width", str(width), "--height", str(height)],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    port = int(re.search(r":(\d+)/", proc.stdout.readline()).group(1))
    return proc, port


def process_figures(pid):
    status = open(f"/proc/{pid}/status").read()
    rss = int(re.search(r"VmRSS:\s+(\d+)", status).group(1)) // 1024
    return {"rss_mib": rss, "fds": len(os.listdir(f"/proc/{pid}/fd")), "threads": len(os.listdir(f"/proc/{pid}/task"))}


def metrics(port):
    text = urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics", timeout=10).read().decode()
    return {k: float(v) for k, v in re.findall(r"^(frameless_\w+) (\S+)$", text, re.M)}


def settle(port, timeout=30):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = metrics(port)
        if m["frameless_sessions_active"] == 0 and m["frameless_views_active"] == 0:
            return m
        time.sleep(0.05)
    return metrics(port)


async def one_client(url):
    # close_timeout: a bound, not what this measures (the server answers a close once its message in flight is sent).
    async with connect(url, max_size=p.MAX_DELTA_BYTES, close_timeout=1) as ws:
        await ws.send(p.hello())
        while not isinstance(await asyncio.wait_for(ws.recv(), 30), bytes):
            pass


async def bad_clients(url):
    async def binary():
        async with connect(url) as ws:
            await ws.send(p.hello())
            await ws.recv()
            await ws.send(b"\x00")
            try:
                while True:
                    await asyncio.wait_for(ws.recv(), 10)
            except Exception:
                pass
    await asyncio.gather(*(binary() for _ in range(10)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--reconnects", type=int, default=1000)
    ap.add_argument("--width", type=int, default=1280)
    ap.add_argument("--height", type=int, default=720)
    a = ap.parse_args()
    proc, port = start(a.width, a.height)
    url = f"ws://127.0.0.1:{port}/ws"
    out = {"size": f"{a.width}x{a.height}"}
    try:
        asyncio.run(one_client(url))
        settle(port)
        out["before"] = process_figures(proc.pid)
        t0 = time.monotonic()
        async def four():
            await asyncio.gather(*(one_client(url) for _ in range(4)))
        for i in range(0, a.reconnects, 4):
            asyncio.run(asyncio.wait_for(four(), 120))
        out["reconnect_seconds"] = round(time.monotonic() - t0, 1)
        m = settle(port)
        out["after"] = process_figures(proc.pid)
        out["after_sessions_views"] = [m["frameless_sessions_active"], m["frameless_views_active"]]
        asyncio.run(asyncio.wait_for(bad_clients(url), 120))
        m = settle(port)
        out["after_10_binary_frame_clients"] = {"sessions": m["frameless_sessions_active"],
                                                "views": m["frameless_views_active"], **process_figures(proc.pid)}

        async def stalled_then_sigterm():
            ws = await connect(url, max_size=p.MAX_DELTA_BYTES)
            await ws.send(p.hello())
            await ws.recv()
            ws.transport.pause_reading()
            deadline = time.monotonic() + 30
            while metrics(port)["frameless_deltas_sent_total"] < 3 and time.monotonic() < deadline:
                await asyncio.sleep(0.05)
            t = time.monotonic()
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=30)
            ws.transport.abort()
            return time.monotonic() - t
        out["sigterm_with_stalled_client_s"] = round(asyncio.run(stalled_then_sigterm()), 3)
        out["exit_code"] = proc.returncode
    finally:
        if proc.poll() is None:
            proc.kill()
    print(json.dumps(out))


if __name__ == "__main__":
    main()

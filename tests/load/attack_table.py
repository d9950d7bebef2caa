#!/usr/bin/env python3
"""Issue 10's attacks, probed against one `frameless` binary, for a before/after table (a
measurement, not a test). Every probe targets only 127.0.0.1, is bounded in count and time, and
stops by itself.

  .venv/bin/python tests/load/attack_table.py BINARY [--web-root DIR --vendor-root DIR]

Prints one JSON object, one member per attack."""
import argparse
import asyncio
import http.client
import json
import os
import pathlib
import re
import resource
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "client"))
sys.path.insert(0, str(ROOT / "tests"))
from frameless_client import protocol as p  # noqa: E402
from hostile_inputs import MESH_FILES, SPHERE_SET_FILES, IMAGE_FILES  # noqa: E402
from websockets.asyncio.client import connect  # noqa: E402

CAMERA = {"type": "camera", "seq": 1, "time": 0, "eye": [0, 1.6, 6.2], "look_at": [0, 0.8, 0], "up": [0, 1, 0],
          "fov": 40}


class Server:
    def __init__(self, binary, *args, fd_limit=None, width=1280, height=720):
        def limit():
            if fd_limit:
                resource.setrlimit(resource.RLIMIT_NOFILE, (fd_limit, fd_limit))
        self.proc = subprocess.Popen([binary, "serve", "--port", "0", "--threads", "2", "--width", str(width),
                                      "--height", str(height), *args],
                                     stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=limit)
        self.port = int(re.search(r":(\d+)/", self.proc.stdout.readline()).group(1))
        self.ws = f"ws://127.0.0.1:{self.port}/ws"

    def rss_mib(self):
        return int(re.search(r"VmRSS:\s+(\d+)", open(f"/proc/{self.proc.pid}/status").read()).group(1)) // 1024

    def metric(self, name):
        text = urllib.request.urlopen(f"http://127.0.0.1:{self.port}/metrics", timeout=10).read().decode()
        m = re.search(rf"^{name} (\S+)$", text, re.M)
        return float(m.group(1)) if m else None

    def stop(self):
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGTERM)
            try:
                self.proc.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        return self.proc.stderr.read()


def raw_get(port, target):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    c.putrequest("GET", target, skip_accept_encoding=True)
    c.endheaders()
    r = c.getresponse()
    body = r.read()
    return r.status, body


def file_read(binary):
    s = Server(binary)
    try:
        out = {}
        for target in ("//etc/passwd", "/vendor//etc/passwd", "///etc/passwd", "//proc/self/environ"):
            status, body = raw_get(s.port, target)
            out[target] = f"{status}, {len(body)} bytes" + (", the file" if b"root:" in body or b"PATH=" in body else "")
        return out
    finally:
        s.stop()


def origin(binary):
    s = Server(binary)

    async def go():
        try:
            ws = await connect(s.ws, origin="https://evil.example")
            await ws.close()
            return "accepted"
        except Exception as e:
            return f"refused ({getattr(getattr(e, 'response', None), 'status_code', e)})"
    try:
        return asyncio.run(asyncio.wait_for(go(), 30))
    finally:
        s.stop()


def bind_without_token(binary):
    proc = subprocess.Popen([binary, "serve", "--bind", "0.0.0.0", "--port", "0", "--width", "64", "--height", "64"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        if "serving" in line:
            return "started without a token"
        proc.wait(timeout=30)
        return f"exit {proc.returncode}: {proc.stderr.read().strip()[:100]}"
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGTERM)
            proc.wait(timeout=15)


def binary_frame_leak(binary):
    s = Server(binary)

    async def one():
        ws = await connect(s.ws, max_size=p.MAX_DELTA_BYTES)
        await ws.send(p.hello())
        while not isinstance(await asyncio.wait_for(ws.recv(), 30), bytes):
            pass
        await ws.send(b"\x00\x01")
        try:
            while True:
                await asyncio.wait_for(ws.recv(), 10)
        except Exception:
            pass
    try:
        before = s.rss_mib()

        async def ten():
            await asyncio.gather(*(one() for _ in range(10)))
        asyncio.run(asyncio.wait_for(ten(), 120))
        time.sleep(3)  # a measurement: let whatever cleanup there is happen
        return {"rss_before_mib": before, "rss_after_mib": s.rss_mib(),
                "sessions_active_after": s.metric("frameless_sessions_active"),
                "views_active_after": s.metric("frameless_views_active")}
    finally:
        s.stop()


def emfile(binary):
    s = Server(binary, "--max-connections", "1000", "--max-connections-per-address", "1000", fd_limit=64,
               width=64, height=64) if "--max-connections" in subprocess.run(
        [binary, "serve", "--help"], capture_output=True, text=True).stdout else Server(binary, fd_limit=64, width=64,
                                                                                        height=64)
    held = []
    try:
        for _ in range(120):
            held.append(socket.create_connection(("127.0.0.1", s.port), timeout=10))
        time.sleep(3)  # a measurement window: how much does the listener log meanwhile
        for sock in held:
            sock.close()
        held = []
        time.sleep(0.5)
        try:
            healthy = urllib.request.urlopen(f"http://127.0.0.1:{s.port}/healthz", timeout=10).status
        except Exception as e:
            healthy = str(e)
    finally:
        for sock in held:
            sock.close()
        log = s.stop()
    return {"accept_log_lines_in_3_s": log.count("accept:"), "log_bytes": len(log), "healthz_after": healthy}


def loaders(binary):
    out = {}
    camera = {"eye": [0, 0, 5], "look_at": [0, 0, 0]}
    with tempfile.TemporaryDirectory() as d:
        d = pathlib.Path(d)
        cases = {}
        for name in ("ply_index_out_of_range", "ply_binary_header_ascii_body", "ply_cut_in_header"):
            file, data = MESH_FILES[name]
            (d / f"{name}.ply").write_bytes(data)
            cases[name] = {"type": "mesh", "file": f"{name}.ply", "material": "m"}
        for name in ("sphere_at_1e38", "sphere_count_wraps"):
            (d / f"{name}.bin").write_bytes(SPHERE_SET_FILES[name])
            cases[name] = {"type": "sphere_set", "file": f"{name}.bin", "material": "m"}
        os.mkfifo(d / "fifo.bin")
        cases["fifo_sphere_set"] = {"type": "sphere_set", "file": "fifo.bin", "material": "m"}
        cases["dev_zero_sphere_set"] = {"type": "sphere_set", "file": "/dev/zero", "material": "m"}
        (d / "big.png").write_bytes(IMAGE_FILES["png_30000_square"])
        for name, obj in cases.items():
            doc = {"camera": camera, "materials": {"m": {"type": "diffuse"}},
                   "lights": [{"type": "point", "position": [2, 3, 4]}], "objects": [obj]}
            (d / "s.json").write_text(json.dumps(doc))
            out[name] = run_render(binary, d / "s.json", d)
        doc = {"camera": camera, "textures": {"t": {"type": "image", "file": "big.png"}},
               "materials": {"m": {"type": "diffuse", "texture": "t"}},
               "lights": [{"type": "point", "position": [2, 3, 4]}],
               "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"}]}
        (d / "s.json").write_text(json.dumps(doc))
        out["png_30000_square"] = run_render(binary, d / "s.json", d, memory_mib=4096)
        patch = "32\n" + ("3 3\n" + "".join(f"{i % 4} {i // 4} 0\n" for i in range(16))) * 32
        (d / "t.bpt").write_text(patch)
        doc["objects"] = [{"type": "bezier_patches", "file": "t.bpt", "tessellate": 1024, "material": "m"}]
        doc.pop("textures")
        doc["materials"] = {"m": {"type": "diffuse"}}
        (d / "s.json").write_text(json.dumps(doc))
        out["tessellate_1024"] = run_render(binary, d / "s.json", d, memory_mib=4096)
    return out


def run_render(binary, scene, d, memory_mib=None):
    def limit():
        if memory_mib:  # so the old binary's runaway allocation cannot take the machine
            resource.setrlimit(resource.RLIMIT_AS, (memory_mib << 20, memory_mib << 20))
    t = time.monotonic()
    try:
        r = subprocess.run([binary, "render", str(scene), "-o", str(d / "o.png"), "--width", "16", "--height", "16"],
                           capture_output=True, text=True, timeout=15, preexec_fn=limit)
    except subprocess.TimeoutExpired:
        return "hung (killed after 15 s)"
    lines = r.stderr.strip().splitlines()
    what = {-11: "SIGSEGV", -6: "SIGABRT", -9: "SIGKILL"}.get(r.returncode, f"exit {r.returncode}")
    return f"{what} in {time.monotonic() - t:.1f} s, {len(lines)} stderr lines" + (
        f": {lines[-1][-90:]}" if lines and r.returncode > 0 else "")


def camera_flood(binary):
    args = ["--max-messages-per-second", "1000000", "--max-message-burst", "10000000"] if "--max-messages" in \
        subprocess.run([binary, "serve", "--help"], capture_output=True, text=True).stdout else []
    s = Server(binary, *args, width=320, height=240)

    async def go():
        steerer = await connect(s.ws + "?session=flood", max_size=p.MAX_DELTA_BYTES)
        await steerer.send(p.hello())
        await steerer.recv()
        watcher = await connect(s.ws + "?session=flood", max_size=p.MAX_DELTA_BYTES)
        await watcher.send(p.hello())
        await watcher.recv()
        for i in range(5000):
            await steerer.send(json.dumps({**CAMERA, "seq": i + 1, "fov": 30 + i % 20}))
        try:
            deadline = time.monotonic() + 5
            while time.monotonic() < deadline:
                m = await asyncio.wait_for(watcher.recv(), 5)
                if isinstance(m, bytes):
                    await watcher.send(p.ack(p.decode_delta(m).sequence))
            return "the watcher streams on"
        except Exception as e:
            code = getattr(getattr(e, "rcvd", None), "code", None)
            return f"the watcher was closed ({code})" if code else f"the watcher: {type(e).__name__}"
    try:
        return asyncio.run(asyncio.wait_for(go(), 60))
    finally:
        s.stop()


def resize_stall(binary):
    s = Server(binary, width=320, height=240)

    async def go():
        resizer = await connect(s.ws + "?session=big", max_size=p.MAX_DELTA_BYTES)
        await resizer.send(p.hello())
        await resizer.recv()
        other = await connect(s.ws + "?session=small", max_size=p.MAX_DELTA_BYTES)
        await other.send(p.hello())
        await other.recv()
        gaps, last = [], time.monotonic()

        async def pump(seconds):
            nonlocal last
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                m = await asyncio.wait_for(other.recv(), 30)
                if isinstance(m, bytes):
                    now = time.monotonic()
                    gaps.append(now - last)
                    last = now
                    await other.send(p.ack(p.decode_delta(m).sequence))
        await pump(1)
        gaps.clear()
        for i in range(10):
            w, h = (3840, 2160) if i % 2 == 0 else (1920, 1080)
            await resizer.send(p.settings(width=w, height=h))
        await pump(8)
        return round(max(gaps) * 1000)
    try:
        return {"other_session_longest_gap_ms": asyncio.run(asyncio.wait_for(go(), 120))}
    finally:
        s.stop()


def sigterm_stalled(binary):
    s = Server(binary, width=640, height=480)

    async def go():
        ws = await connect(s.ws, max_size=p.MAX_DELTA_BYTES)
        await ws.send(p.hello())
        await ws.recv()
        ws.transport.pause_reading()
        await asyncio.sleep(2)  # long enough for the socket buffers to fill
        t = time.monotonic()
        s.proc.send_signal(signal.SIGTERM)
        s.proc.wait(timeout=30)
        ws.transport.abort()
        return round(time.monotonic() - t, 2)
    try:
        return {"seconds": asyncio.run(asyncio.wait_for(go(), 60)), "exit": s.proc.returncode}
    finally:
        s.stop()


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("binary")
    ap.add_argument("--only", nargs="*", help="probe names to run (default: all)")
    a = ap.parse_args()
    out = {}
    for probe in (file_read, origin, bind_without_token, binary_frame_leak, emfile, loaders, camera_flood,
                  resize_stall, sigterm_stalled):
        if a.only and probe.__name__ not in a.only:
            continue
        try:
            out[probe.__name__] = probe(a.binary)
        except Exception as e:
            out[probe.__name__] = f"probe failed: {type(e).__name__}: {e}"
        print(json.dumps({probe.__name__: out[probe.__name__]}), file=sys.stderr, flush=True)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()

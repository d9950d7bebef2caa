"""The service as an attacker meets it, over loopback: files outside the list, other Origins,
missing and wrong tokens, every kind of bad client (each must leave no session or View
behind), connection, session, memory and message-rate limits with their refusals, a full
descriptor table, and one client's flood or resizes against its neighbours. Every loop is
bounded in count and time; every wait is on a condition."""
import asyncio
import http.client
import json
import os
import pathlib
import shutil
import signal
import socket
import subprocess
import time

import pytest
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed, InvalidStatus

from conftest import BUILD, ROOT
from frameless_client import protocol as p
from service_fixtures import LiveServer

TOKEN = "test-token-0123456789"
CAMERA = {"type": "camera", "seq": 1, "time": 0, "eye": [0, 1.6, 6.2], "look_at": [0, 0.8, 0], "up": [0, 1, 0],
          "fov": 40}


def run(coro):
    return asyncio.run(asyncio.wait_for(coro, 120))


def raw_get(port, target, method="GET"):
    """One request with the target sent exactly as given (no client-side normalising)."""
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=10)
    c.putrequest(method, target, skip_accept_encoding=True)
    c.endheaders()
    r = c.getresponse()
    body = r.read()
    c.close()
    return r.status, body


async def open_client(url, session=None, token=None, hello_token=None, origin=None):
    q = [f"session={session}"] if session else []
    if token:
        q.append(f"token={token}")
    ws = await connect(url + ("?" + "&".join(q) if q else ""), max_size=p.MAX_DELTA_BYTES, origin=origin)
    await ws.send(p.hello(token=hello_token))
    return ws


async def recv_until(ws, want, timeout=20):
    """Messages until want(message) holds; returns it (asserts on time-out)."""
    deadline = time.monotonic() + timeout
    while True:
        m = await asyncio.wait_for(ws.recv(), max(0.01, deadline - time.monotonic()))
        if want(m):
            return m


def is_hello(m):
    return isinstance(m, str) and json.loads(m)["type"] == "hello"


async def close_code(ws, timeout=20):
    """Reads until the server closes; returns its close code."""
    try:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            await asyncio.wait_for(ws.recv(), deadline - time.monotonic())
    except ConnectionClosed as e:
        return e.rcvd.code if e.rcvd else None
    raise AssertionError("the server did not close the connection")


def no_sessions_left(m):
    return m["frameless_sessions_active"] == 0 and m["frameless_views_active"] == 0 and \
        m["frameless_clients_connected"] == 0


@pytest.fixture
def server():
    s = LiveServer("--hello-timeout", "1")
    yield s
    s.stop()


# --- files ---------------------------------------------------------------------------------

ESCAPES = ["//etc/passwd", "///etc/passwd", "/vendor//etc/passwd", "//proc/self/environ", "/../../etc/passwd",
           "/js/../../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "/%2F%2Fetc%2Fpasswd", "/..%2f..%2fetc%2fpasswd",
           "/vendor/../../../etc/passwd", "/vendor/fzstd/package.json", "/js/..%5c..%5cetc%5cpasswd",
           "/index.html%00.js", "/tests/protocol.test.mjs", "/client/web/index.html", "http://127.0.0.1/etc/passwd",
           "/./index.html", "/js/app.js/", "/js//app.js", "/.git/config", "/CMakeLists.txt"]


def test_01_nothing_outside_the_list_is_served(server):
    for target in ESCAPES:
        status, body = raw_get(server.port, target)
        assert status in (400, 404), f"{target}: {status} {body[:80]!r}"
        assert b"root:" not in body and b"PATH=" not in body, target
    status, body = raw_get(server.port, "/js/app.js")
    assert status == 200 and b"import" in body
    status, body = raw_get(server.port, "/js/app.js", method="HEAD")
    assert status == 200 and body == b""
    for method in ("POST", "PUT", "DELETE", "OPTIONS", "TRACE"):
        assert raw_get(server.port, "/", method=method)[0] == 405, method


def test_02_links_in_the_web_root_are_not_followed(tmp_path):
    web = tmp_path / "web"
    shutil.copytree(ROOT / "client" / "web", web, ignore=shutil.ignore_patterns("tests"))
    (web / "style.css").unlink()
    (web / "style.css").symlink_to("/etc/passwd")
    s = LiveServer("--web-root", web)
    try:
        status, body = raw_get(s.port, "/style.css")
        assert status == 404 and b"root:" not in body
        assert raw_get(s.port, "/")[0] == 200
    finally:
        s.stop()
    log = s.process.stderr.read()
    assert "/style.css" in log and "symbolic link" in log, log


# --- who may connect -----------------------------------------------------------------------

def test_03_other_origins_are_refused(server):
    async def go():
        with pytest.raises(InvalidStatus) as e:
            await connect(server.ws, origin="https://evil.example")
        assert e.value.response.status_code == 403
        with pytest.raises(InvalidStatus) as e:  # DNS rebinding: the Host is the attacker's name
            await connect(server.ws, origin=f"http://evil.example:{server.port}",
                          additional_headers={"Host": f"evil.example:{server.port}"})
        assert e.value.response.status_code == 403
        ws = await open_client(server.ws, origin=f"http://127.0.0.1:{server.port}")
        await recv_until(ws, is_hello)
        await ws.close()
    run(go())
    assert server.metrics()["frameless_handshakes_refused_total"] >= 2


def test_04_allow_origin_lists_the_pages_that_may_connect():
    s = LiveServer("--allow-origin", "https://viz.example.org")
    try:
        async def go():
            ws = await open_client(s.ws, origin="https://viz.example.org")
            await recv_until(ws, is_hello)
            await ws.close()
            with pytest.raises(InvalidStatus) as e:
                await connect(s.ws, origin=f"http://127.0.0.1:{s.port}")
            assert e.value.response.status_code == 403
        run(go())
    finally:
        s.stop()


def test_05_a_token_is_needed_in_the_url_or_the_hello():
    s = LiveServer("--token", TOKEN)
    try:
        async def go():
            ws = await open_client(s.ws, token=TOKEN)
            await recv_until(ws, is_hello)
            await ws.close()
            ws = await open_client(s.ws, hello_token=TOKEN)
            await recv_until(ws, is_hello)
            await ws.close()
            for hello_token in (None, TOKEN[:-1] + "X", TOKEN + "0", ""):
                ws = await open_client(s.ws, hello_token=hello_token)
                assert await close_code(ws) == 1008, hello_token
            with pytest.raises(InvalidStatus) as e:
                await connect(s.ws + "?token=wrong-token-0123456789")
            assert e.value.response.status_code == 401
        run(go())
        with pytest.raises(Exception):
            s.get("/metrics")
        assert "frameless_sessions_active" in s.get("/metrics", {"Authorization": f"Bearer {TOKEN}"})[1]
        assert "frameless_sessions_active" in s.get(f"/metrics?token={TOKEN}")[1]
        assert s.get("/healthz")[0] == 200
    finally:
        s.stop()


def test_06_serving_beyond_loopback_needs_a_token(tmp_path):
    binary = str(BUILD / "bin" / "frameless")
    r = subprocess.run([binary, "serve", "--bind", "0.0.0.0", "--port", "0"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "--token" in lines[0] and "--insecure-no-token" in lines[0], r.stderr
    r = subprocess.run([binary, "serve", "--token", "short"], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "--token" in r.stderr, r
    env = dict(os.environ, FRAMELESS_TOKEN=TOKEN)
    s = LiveServer(env=env)  # the token from the environment
    try:
        async def go():
            ws = await open_client(s.ws)
            assert await close_code(ws) == 1008
        run(go())
    finally:
        s.stop()


# --- bad clients leave nothing behind ------------------------------------------------------

BAD_CLIENTS = [
    ("binary_frame", [b"\x00\x01"], 1003),
    ("binary_before_hello", None, 1003),
    ("invalid_json", ["{nope"], 1007),
    ("not_an_object", ["[1]"], 1007),
    ("second_hello", [p.hello()], 1008),
    ("bad_version", None, 1008),
    ("too_big", ["x" * (70 * 1024)], 1009),
    ("no_hello", None, 1008),
]


def test_07_every_kind_of_bad_client_leaves_no_session_or_view(server):
    async def bad(kind, after_hello, code):
        ws = await connect(server.ws + "?session=shared", max_size=p.MAX_DELTA_BYTES)
        if kind == "binary_before_hello":
            await ws.send(b"\x00")
        elif kind == "bad_version":
            await ws.send(json.dumps({"type": "hello", "version": 99}))
        elif kind != "no_hello":
            await ws.send(p.hello())
            await recv_until(ws, is_hello)
            for m in after_hello:
                await ws.send(m)
        got = await close_code(ws)
        assert got == code, f"{kind}: closed with {got}, expected {code}"

    async def dropped():
        # A client that vanishes mid-stream without a close frame.
        ws = await open_client(server.ws, session="shared")
        await recv_until(ws, lambda m: isinstance(m, bytes))
        ws.transport.abort()

    async def go():
        for _ in range(3):
            await asyncio.gather(*(bad(*c) for c in BAD_CLIENTS), dropped())
    run(go())
    m = server.wait_for_metrics(no_sessions_left)
    assert m["frameless_connections_open"] <= 1, m  # the /metrics request itself


def test_08_a_thousand_connections_come_and_go(server):
    def figures():
        """(fds, threads) once they hold still: the server closes its side of the last HTTP
        request (the metrics poll) a moment after the client, so one sample may catch it."""
        seen, same, deadline = None, 0, time.monotonic() + 30
        while same < 10 and time.monotonic() < deadline:
            now = (len(os.listdir(f"/proc/{server.process.pid}/fd")), len(os.listdir(f"/proc/{server.process.pid}/task")))
            same = same + 1 if now == seen else 0
            seen = now
            time.sleep(0.05)
        return seen

    async def one():
        ws = await open_client(server.ws)
        await recv_until(ws, lambda m: isinstance(m, bytes))
        await ws.close()

    async def go():
        for _ in range(25):  # 200 reconnects, 8 at a time
            await asyncio.gather(*(one() for _ in range(8)))
    run(one())
    server.wait_for_metrics(no_sessions_left)
    before = figures()
    run(go())
    server.wait_for_metrics(no_sessions_left)
    after = figures()
    assert after == before, f"fds and threads before {before}, after {after}"


# --- limits --------------------------------------------------------------------------------

def test_09_connections_per_address_are_limited_with_a_503():
    s = LiveServer("--max-connections-per-address", "4")
    try:
        # One I/O thread accepts in order, so the fifth is accepted after the four.
        idle = [socket.create_connection(("127.0.0.1", s.port)) for _ in range(4)]
        extra = socket.create_connection(("127.0.0.1", s.port), timeout=10)
        reply = extra.recv(4096).decode()
        assert reply.startswith("HTTP/1.1 503") and "4 connections from your address" in reply, reply
        extra.close()
        for sock in idle:
            sock.close()
        m = s.wait_for_metrics(lambda m: m["frameless_connections_open"] <= 1)
        assert m['frameless_connections_refused_total{limit="per_address"}'] >= 1
    finally:
        s.stop()


def test_10_a_full_descriptor_table_backs_off_and_recovers():
    s = LiveServer("--max-connections", "1000", "--max-connections-per-address", "1000", fd_limit=64)
    try:
        held = []
        for _ in range(120):  # past the descriptor limit: the rest wait in the listen backlog
            held.append(socket.create_connection(("127.0.0.1", s.port), timeout=10))
        # The server keeps failing to accept until descriptors come back; then it serves again.
        deadline = time.monotonic() + 3
        while time.monotonic() < deadline and s.process.poll() is None:
            time.sleep(0.1)
        for sock in held:
            sock.close()
        assert s.get("/healthz")[0] == 200
        assert s.metrics()["frameless_accept_errors_total"] > 0
    finally:
        s.stop()
    log = s.process.stderr.read()
    assert log.count("accept:") < 20, f"{log.count('accept:')} accept lines: the listener spun"


def test_11_sessions_and_view_memory_are_limited():
    s = LiveServer("--max-sessions", "2", "--max-view-memory", "64")
    try:
        async def go():
            a = await open_client(s.ws)
            await recv_until(a, is_hello)
            b = await open_client(s.ws, session="named")
            await recv_until(b, is_hello)
            c = await open_client(s.ws)
            assert await close_code(c) == 1013
            joined = await open_client(s.ws, session="named")  # an existing session is no new one
            await recv_until(joined, is_hello)
            await a.send(p.settings(width=3840, height=2160, alpha=0.5))
            err = json.loads(await recv_until(a, lambda m: isinstance(m, str) and json.loads(m)["type"] == "error"))
            assert err["code"] == "limit" and "--max-view-memory" in err["message"], err
            for ws in (a, b, joined):
                await ws.close()
        run(go())
        s.wait_for_metrics(no_sessions_left)
        m = s.metrics()
        assert m["frameless_sessions_refused_total"] == 1 and m["frameless_resizes_refused_total"] == 1, m
    finally:
        s.stop()


def test_12_a_flooding_client_is_closed_and_its_neighbour_streams_on():
    s = LiveServer("--max-messages-per-second", "100", "--max-message-burst", "100")
    try:
        async def go():
            flooder = await open_client(s.ws, session="both")
            await recv_until(flooder, is_hello)
            neighbour = await open_client(s.ws, session="both")
            await recv_until(neighbour, is_hello)
            for i in range(400):
                try:
                    await flooder.send(json.dumps({**CAMERA, "seq": i + 1}))
                except ConnectionClosed:
                    break
            assert await close_code(flooder) == 1008
            # The neighbour was not closed and still gets deltas after the flood (it steers, so
            # the converged View renders again).
            for k in range(3):
                await neighbour.send(json.dumps({**CAMERA, "seq": 1000 + k, "eye": [0.01 * k, 1.6, 6.2]}))
                d = await recv_until(neighbour, lambda m: isinstance(m, bytes))
                await neighbour.send(p.ack(p.decode_delta(d).sequence))
            await neighbour.close()
        run(go())
        assert s.metrics()["frameless_clients_rate_limited_total"] == 1
    finally:
        s.stop()


def test_13_a_camera_flood_never_fills_a_neighbours_queue():
    # No rate limit here: the forwarded cameras themselves must not pile up for a client that
    # reads slowly (each kind keeps only its newest unsent message).
    s = LiveServer("--max-messages-per-second", "1000000", "--max-message-burst", "10000000")
    try:
        async def go():
            steerer = await open_client(s.ws, session="both")
            await recv_until(steerer, is_hello)
            # The watcher's kernel buffers are kept small, so what the server cannot send waits in
            # the server (where only the newest camera may wait), not in the kernel.
            sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 4096)
            sock.connect(("127.0.0.1", s.port))
            watcher = await connect(s.ws + "?session=both", sock=sock, max_size=p.MAX_DELTA_BYTES, max_queue=4)
            await watcher.send(p.hello())
            await recv_until(watcher, is_hello)
            flood = 20000
            for i in range(flood):  # the watcher reads nothing meanwhile
                await steerer.send(json.dumps({**CAMERA, "seq": i + 1, "fov": 30 + i % 20}))
            await steerer.send(p.ack(1_000_000))  # an error reply marks the end of the flood
            await recv_until(steerer, lambda m: isinstance(m, str) and json.loads(m)["type"] == "error")
            cameras = 0
            deadline = time.monotonic() + 10
            while time.monotonic() < deadline:
                try:
                    m = await asyncio.wait_for(watcher.recv(), 1)
                except asyncio.TimeoutError:
                    break
                if isinstance(m, str) and json.loads(m)["type"] == "camera":
                    cameras += 1
                    last = json.loads(m)
                elif isinstance(m, bytes):
                    await watcher.send(p.ack(p.decode_delta(m).sequence))
            assert 0 < cameras < flood and last["seq"] == flood, (cameras, last)
            await watcher.close()
            await steerer.close()
        run(go())
    finally:
        s.stop()


def test_14_resizes_in_one_session_do_not_stall_another():
    s = LiveServer()
    try:
        async def go():
            resizer = await open_client(s.ws, session="big")
            await recv_until(resizer, is_hello)
            other = await open_client(s.ws, session="small")
            await recv_until(other, is_hello)
            hellos = []

            async def read_resizer():
                async for m in resizer:
                    if isinstance(m, bytes):
                        await resizer.send(p.ack(p.decode_delta(m).sequence))
                    elif is_hello(m):
                        hellos.append(json.loads(m))
                        if hellos[-1]["width"] == 1920:
                            return
            reader = asyncio.ensure_future(read_resizer())
            for i in range(10):
                w, h = (3840, 2160) if i % 2 == 0 else (1920, 1080)
                await resizer.send(p.settings(width=w, height=h))
            # While the resizer's Views are built, the other session's deltas keep coming.
            got = 0
            deadline = time.monotonic() + 90
            while not reader.done() and time.monotonic() < deadline:
                # It steers, so its View renders on instead of resting.
                await other.send(json.dumps({**CAMERA, "seq": got + 1, "eye": [0.01 * (got % 2), 1.6, 6.2]}))
                d = await recv_until(other, lambda m: isinstance(m, bytes))
                await other.send(p.ack(p.decode_delta(d).sequence))
                got += 1
            await asyncio.wait_for(reader, 90)
            assert got >= 2, f"the other session got {got} deltas while the resizer's Views were built"
            assert (hellos[-1]["width"], hellos[-1]["height"]) == (1920, 1080)
            assert len(hellos) <= 3, f"coalesced: {[(h['width'], h['height']) for h in hellos]}"
            await resizer.close()
            await other.close()
        run(go())
        s.wait_for_metrics(no_sessions_left)
    finally:
        s.stop()


def test_15_sigterm_with_a_stalled_client_ends_cleanly():
    s = LiveServer(width=640, height=480)
    async def stall():
        ws = await open_client(s.ws)
        await recv_until(ws, is_hello)
        ws.transport.pause_reading()  # never reads again: its TCP window fills
        s.wait_for_metrics(lambda m: m["frameless_deltas_sent_total"] >= 2)
        return ws
    async def go():
        ws = await stall()
        assert s.stop(signal.SIGTERM, timeout=30) == 0
        ws.transport.abort()
    run(go())


def test_16_a_message_of_megabytes_is_closed_1009_with_its_reason_and_dropped_as_it_comes():
    """The size limit is the server's own check, read in parts: a 24 MiB frame (its header says
    so at once) gets close 1009 with the reason, its bytes are read and dropped, not kept, and a
    neighbour streams on."""
    s = LiveServer()
    try:
        async def go():
            neighbour = await open_client(s.ws)
            await recv_until(neighbour, is_hello)
            big = await connect(s.ws, max_size=p.MAX_DELTA_BYTES, write_limit=2 ** 26)
            sender = asyncio.ensure_future(big.send("x" * (24 << 20)))
            with pytest.raises(ConnectionClosed) as closed:
                while True:
                    await asyncio.wait_for(big.recv(), 30)
            assert closed.value.rcvd is not None and closed.value.rcvd.code == 1009, closed.value
            assert closed.value.rcvd.reason == "a message over 65536 bytes", closed.value.rcvd.reason
            sender.cancel()
            await neighbour.send(json.dumps({**CAMERA, "seq": 1, "eye": [0.01, 1.6, 6.2]}))
            await recv_until(neighbour, lambda m: isinstance(m, bytes))
            await neighbour.close()
        run(go())
        status = (pathlib.Path("/proc") / str(s.process.pid) / "status").read_text()
        rss_kib = int(next(l for l in status.splitlines() if l.startswith("VmHWM")).split()[1])
        assert rss_kib < 200 * 1024, f"peak RSS {rss_kib} KiB: the big message was buffered"
    finally:
        s.stop()


def test_17_view_memory_is_what_protocol_md_says():
    """PROTOCOL.md: a 128x128 frameless session takes 3.2 MB (193 bytes a pixel and 64 KiB), so four fit in 13 MiB and a fifth
    does not (1013), and /metrics counts what the document's formula gives."""
    s = LiveServer("--max-view-memory", "13", width=128, height=128)
    try:
        async def go():
            clients = []
            for k in range(4):
                ws = await open_client(s.ws, session=f"s{k}")
                await recv_until(ws, is_hello)
                clients.append(ws)
            counted, documented = s.metrics()["frameless_view_memory_bytes"], 4 * (193 * 128 * 128 + 64 * 1024)
            assert abs(counted - documented) < 0.003 * documented, (counted, documented)
            fifth = await open_client(s.ws, session="s4")
            assert await close_code(fifth) == 1013
            for ws in clients:
                await ws.close()
        run(go())
    finally:
        s.stop()

"""The service end to end over loopback: handshake, deltas that reassemble the still image,
flow control with a stalled client, sessions, bad input with the right close codes while
another client keeps streaming, metrics and clean shutdown. Every loop is bounded in time."""
import asyncio
import io
import json
import math
import signal
import subprocess
import time

import numpy as np
import pytest
from PIL import Image
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

from conftest import BUILD, ROOT
from frameless_client import protocol as p
from frameless_client import warp
from service_fixtures import Client, LiveServer, next_message, run

W, H = 96, 64


@pytest.fixture
def server():
    s = LiveServer(width=W, height=H)
    yield s
    s.stop()


def still_image(tmp_path, camera=None):
    """`frameless render` of the built-in scene at the service's size, as an RGB array."""
    out = tmp_path / "still.png"
    args = [str(BUILD / "bin" / "frameless"), "render", "-o", str(out), "--width", str(W), "--height", str(H)]
    subprocess.run(args, check=True, capture_output=True)
    return np.asarray(Image.open(out).convert("RGB"))


class Bare:
    def __init__(self, ws):
        self.ws = ws


def test_01_healthz_metrics_and_the_page(server):
    assert server.get("/healthz") == (200, "ok\n")
    status, page = server.get("/")
    assert status == 200 and "<canvas" in page and "js/app.js" in page
    status, module = server.get("/vendor/fzstd/esm/index.mjs")
    assert status == 200 and "export" in module
    m = server.metrics()
    for name in ("frameless_pixels_updated_total", "frameless_deltas_sent_total", "frameless_clients_connected",
                 "frameless_camera_updates_total", "frameless_coalesced_chunk_updates_total",
                 'frameless_encoded_bytes_sent_total{encoding="zstd"}'):
        assert name in m, name
    with pytest.raises(Exception):
        server.get("/../../etc/passwd")
    import urllib.error
    import urllib.request
    with pytest.raises(urllib.error.HTTPError) as e:
        urllib.request.urlopen(urllib.request.Request(server.http + "/healthz", method="POST", data=b"x"), timeout=10)
    assert e.value.code == 405 and e.value.headers["Allow"] == "GET, HEAD"


@pytest.mark.parametrize("encoding", ["raw", "zstd", "jpeg"])
def test_02_deltas_reassemble_the_still_image(server, tmp_path, encoding):
    want = still_image(tmp_path)

    async def go():
        c = await Client.open(server.ws, encoding)
        assert c.hello["width"] == W and c.hello["encodings"] == ["raw", "zstd", "jpeg"]
        await c.pump(1.5)
        assert c.deltas and all(d.encoding == encoding for d in c.deltas)
        await c.ws.close()
        return c.fb.pixels

    got = run(go()).astype(int)
    diff = np.abs(got - want.astype(int))
    if encoding == "jpeg":
        assert diff.mean() < 6, f"jpeg mean error {diff.mean():.2f}"
    else:
        assert diff.max() == 0, f"lossless encodings reproduce the still image exactly; max diff {diff.max()}"


def test_03_stalled_client_gets_no_more_than_max_unacked_and_loses_nothing(server, tmp_path):
    want = still_image(tmp_path)

    async def go():
        stalled = await Client.open(server.ws)
        other = await Client.open(server.ws)
        # The stalled one never acks: after max_unacked deltas the server stops sending to it.
        first = await stalled.pump(1.0, ack=False)
        assert 1 <= len(first) <= stalled.hello["max_unacked"], len(first)
        # Its View keeps changing (it steers) and the other client streams on as usual (steering
        # too, so its View renders on).
        before = len(other.deltas)
        await asyncio.gather(stalled.pump(1.0, ack=False, steer=True), other.pump(1.0, steer=True))
        stopped_at = len(stalled.deltas)
        assert stopped_at <= stalled.hello["max_unacked"], "no deltas past max_unacked"
        assert len(other.deltas) - before >= 5, "a stalled client does not slow the others"
        # Its window (bytes and count) is full: however its View changes, nothing more comes.
        await stalled.pump(0.5, ack=False, steer=True)
        assert len(stalled.deltas) == stopped_at, f"{len(stalled.deltas) - stopped_at} deltas past a full window"
        # Resuming: one ack, and what changed meanwhile arrives; the image is complete.
        await stalled.send_camera(0.0)  # back to the scene's camera
        await stalled.ws.send(p.ack(stalled.deltas[-1].sequence))
        await stalled.pump(1.0)
        assert len(stalled.deltas) > stopped_at
        return stalled.fb.pixels

    assert np.array_equal(run(go()), want), "the resumed client's image equals the still image"


def test_04_camera_moves_the_image_and_latency_is_echoed(server):
    async def go():
        c = await Client.open(server.ws)
        await c.pump(0.8)
        before = c.fb.pixels.copy()
        cam = c.hello["camera"]
        t0 = time.monotonic() * 1000
        await c.ws.send(p.camera(1, t0, [cam["eye"][0] + 1.5, cam["eye"][1], cam["eye"][2]], cam["look_at"],
                                 cam["up"], cam["fov"]))
        got = await c.pump(1.5)
        reflecting = [d for d in got if d.camera_sequence >= 1]
        assert reflecting, "deltas reflect the new camera"
        assert reflecting[0].camera_client_time == pytest.approx(t0), "the client's own time is echoed"
        assert not np.array_equal(c.fb.pixels, before), "the image changed"
        await c.ws.close()

    run(go())


def test_04b_stats_report_the_link_the_server_measured_from_the_acks(server):
    """stats.link (PROTOCOL.md, "stats"): the rate and round trip come from this client's acks,
    what is in flight stays within the window, and the HUDs' text shows them."""
    from frameless_client.viewer import link_text

    async def go():
        c = await Client.open(server.ws, encoding="zstd")
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline:
            await c.pump(0.5, steer=True)
            links = [t["link"] for t in c.texts if t["type"] == "stats" and t["link"]["rate_mbit_per_s"]]
            if links:
                return links[-1]
        raise AssertionError(f"no stats with a measured link in 30 s: {[t for t in c.texts if t['type'] == 'stats']}")

    link = run(go())
    assert link["rate_mbit_per_s"] > 0 and link["min_rtt_ms"] > 0, link
    assert 0 <= link["in_flight_bytes"] and link["window_bytes"] >= link["delta_budget_bytes"] > 0, link
    assert set(link) >= {"rate_mbit_per_s", "min_rtt_ms", "in_flight_bytes", "window_bytes", "delta_budget_bytes",
                         "probing"}, link

    class Seen:  # what a viewer's Stream holds
        server_stats, last_encoding = {"type": "stats", "link": link}, "zstd"
    text = link_text(Seen())
    assert f"link est. {link['rate_mbit_per_s']:g} Mbit/s" in text and f"RTT {link['min_rtt_ms']:g} ms" in text, text
    assert text.endswith("| zstd"), text


def test_04c_lossy_while_moving_on_a_slow_link_then_every_tile_exact_at_rest(server, tmp_path):
    """lossy_while_moving (PROTOCOL.md, "settings"): through a link too slow for zstd while the
    camera orbits, the server sends JPEG; once the camera stands, every tile comes again in the
    client's own encoding, and the picture is exactly `frameless render` of that camera."""
    from frameless_client.link import Link, LinkSpec
    want = still_image(tmp_path)

    async def go():
        link = await Link(LinkSpec.parse("2/2/20"), "127.0.0.1", server.port).start()
        try:
            c = await Client.open(f"ws://127.0.0.1:{link.port}/ws", encoding="zstd")
            await c.ws.send(p.settings(lossy_while_moving=True))
            await c.pump(1.0)
            # Orbit for 2 s at 60 Hz: every tile changes faster than 2 Mbit/s carries zstd.
            hello_camera = c.hello["camera"]
            start = time.monotonic()
            while time.monotonic() - start < 2.0:
                c.camera_seq += 1
                a = 2.0 * (time.monotonic() - start)
                eye = [hello_camera["eye"][0] + math.sin(a), *hello_camera["eye"][1:]]
                await c.ws.send(p.camera(c.camera_seq, time.monotonic() * 1000, eye, hello_camera["look_at"],
                                         hello_camera["up"], hello_camera["fov"]))
                await c.pump(1 / 60)
            moving = list(c.deltas)
            await c.send_camera(0.0)  # back to the scene's own camera, and stand
            deadline = time.monotonic() + 60
            while time.monotonic() < deadline and not np.array_equal(c.fb.pixels, want):
                await c.pump(0.25)
            # The next stats message (once a second) says no tile is left lossy.
            seen = len(c.texts)
            while time.monotonic() < deadline and not any(t["type"] == "stats" for t in c.texts[seen:]):
                await c.pump(0.25)
            return moving, c
        finally:
            await link.stop()

    moving, c = run(go())
    encodings = {d.encoding for d in moving}
    assert "jpeg" in encodings, f"no JPEG while moving on a 2 Mbit/s link: {encodings}"
    assert np.array_equal(c.fb.pixels, want), \
        f"at rest the picture is exact: {int((c.fb.pixels != want).any(axis=2).sum())} pixels differ"
    assert c.deltas[-1].encoding == "zstd", "the refinement comes in the client's own encoding"
    stats = [t for t in c.texts if t["type"] == "stats"]
    assert stats and stats[-1]["link"]["lossy_tiles"] == 0, stats[-1:]
    # The quality the stream chose is reported with JPEG, from the policy's ladder, and only then.
    for s in stats:
        link = s["link"]
        if link["encoding"] == "jpeg":
            assert link["jpeg_quality"] in (35, 50, 65, 80, 90), link
        else:
            assert link["jpeg_quality"] is None, link


def test_05_shared_sessions_share_camera_and_view_separate_ones_do_not(server):
    async def go():
        a = await Client.open(server.ws, session="demo")
        b = await Client.open(server.ws, session="demo")
        c = await Client.open(server.ws, session="other")
        assert a.hello["session"] == b.hello["session"] == "demo" and c.hello["session"] == "other"
        cam = a.hello["camera"]
        await a.ws.send(p.camera(1, 0.0, [2.0, 2.0, 5.0], cam["look_at"], cam["up"], cam["fov"]))
        await asyncio.gather(a.pump(1.5), b.pump(1.5), c.pump(1.5))
        forwarded = [t for t in b.texts if t["type"] == "camera"]
        assert forwarded and forwarded[-1]["eye"] == [2.0, 2.0, 5.0], "b is told a steered"
        assert not [t for t in c.texts if t["type"] == "camera"], "another session is not"
        assert np.array_equal(a.fb.pixels, b.fb.pixels), "one View for the session"
        assert not np.array_equal(a.fb.pixels, c.fb.pixels)
        m = server.metrics()
        assert m["frameless_sessions_active"] == 2 and m["frameless_clients_connected"] == 3
        for x in (a, b, c):
            await x.ws.close()

    run(go())
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline and server.metrics()["frameless_sessions_active"] != 0:
        time.sleep(0.05)
    assert server.metrics()["frameless_sessions_active"] == 0, "sessions end with their last client"


def test_06_settings_change_resolution_and_blend(server):
    async def go():
        c = await Client.open(server.ws, session="res")
        await c.ws.send(p.settings(width=48, height=32, alpha=0.5, jitter=True, encoding="zstd"))
        await c.pump(1.5)
        replies = [t for t in c.texts if t["type"] == "settings"]
        assert replies and replies[-1]["width"] == 48 and replies[-1]["alpha"] == 0.5
        assert replies[-1]["jitter"] is True and replies[-1]["encoding"] == "zstd"
        assert any(t["type"] == "hello" and t["width"] == 48 for t in c.texts), "a new hello for the new size"
        assert c.deltas[-1].width == 48 and c.deltas[-1].encoding == "zstd"
        await c.ws.close()

    run(go())


CAMERA_OK = {"type": "camera", "seq": 1, "time": 0, "eye": [0, 1, 5], "look_at": [0, 0, 0], "up": [0, 1, 0], "fov": 40}

# (name, what to send after the hello, expected: error code to reply, or close code)
BAD_AFTER_HELLO = [
    ("unknown_type", json.dumps({"type": "teleport"}), ("error", "unknown_type")),
    ("no_type", json.dumps({"seq": 1}), ("error", "unknown_type")),
    ("missing_field", json.dumps({k: v for k, v in CAMERA_OK.items() if k != "fov"}), ("error", "bad_field", "fov")),
    ("wrong_type", json.dumps({**CAMERA_OK, "eye": "here"}), ("error", "bad_field", "eye")),
    ("nan", json.dumps({**CAMERA_OK, "fov": float("nan")}), ("close", 1007)),
    ("infinite", json.dumps({**CAMERA_OK, "eye": [1e999, 0, 0]}).replace("Infinity", "1e999"), ("close", 1007)),
    ("absurd_fov", json.dumps({**CAMERA_OK, "fov": 400}), ("error", "bad_field", "fov")),
    ("geometry_not_boolean", json.dumps({"type": "settings", "geometry": "yes"}), ("error", "bad_field", "geometry")),
    ("absurd_eye", json.dumps({**CAMERA_OK, "eye": [1e30, 0, 0]}), ("error", "bad_field", "eye")),
    ("up_parallel", json.dumps({**CAMERA_OK, "up": [0, -1, -5]}), ("error", "bad_field", "up")),
    ("negative_seq", json.dumps({**CAMERA_OK, "seq": -3}), ("error", "bad_field", "seq")),
    ("bad_alpha", json.dumps({"type": "settings", "alpha": 0}), ("error", "bad_field", "alpha")),
    ("bad_reproject", json.dumps({"type": "settings", "reproject": "yes"}), ("error", "bad_field", "reproject")),
    ("huge_size", json.dumps({"type": "settings", "width": 100000, "height": 10}), ("error", "bad_field", "width")),
    ("unknown_member", json.dumps({**CAMERA_OK, "zoom": 2}), ("error", "bad_field", "zoom")),
    ("ack_unsent", json.dumps({"type": "ack", "seq": 999999}), ("error", "bad_state")),
    ("invalid_json", "{not json", ("close", 1007)),
    ("not_an_object", "[1, 2, 3]", ("close", 1007)),
    ("binary", b"\x00\x01binary", ("close", 1003)),
    ("oversized", json.dumps({"type": "camera", "pad": "x" * 70000}), ("close", 1009)),
    ("second_hello", p.hello(), ("close", 1008)),
]


async def expect_outcome(ws, expected):
    deadline = time.monotonic() + 10
    holder = ws if hasattr(ws, "ws") else Bare(ws)  # a Client keeps its pending receive
    while time.monotonic() < deadline:
        try:
            m = await next_message(holder, deadline - time.monotonic())
            if m is None:
                break
        except ConnectionClosed as e:
            assert expected[0] == "close", f"closed with {e.rcvd.code if e.rcvd else None}, expected {expected}"
            assert e.rcvd is not None and e.rcvd.code == expected[1], f"close code {e.rcvd and e.rcvd.code}"
            return
        if isinstance(m, str):
            msg = json.loads(m)
            if msg["type"] == "error":
                assert expected[0] == "error", f"error reply {msg}, expected {expected}"
                assert msg["code"] == expected[1], msg
                if len(expected) > 2:
                    assert msg.get("field") == expected[2], msg
                return
    pytest.fail(f"neither an error nor a close within 10 s (expected {expected})")


@pytest.mark.parametrize("case", BAD_AFTER_HELLO, ids=[c[0] for c in BAD_AFTER_HELLO])
def test_07_bad_input_gets_an_error_or_the_right_close_while_others_stream(server, case):
    name, message, expected = case

    async def go():
        watcher = await Client.open(server.ws)
        await watcher.pump(0.3, steer=True)
        bad = await connect(server.ws, max_size=p.MAX_DELTA_BYTES)
        await bad.send(p.hello())
        await bad.recv()
        before = len(watcher.deltas)
        await asyncio.gather(bad.send(message), watcher.pump(0.2, steer=True))
        await asyncio.gather(expect_outcome(bad, expected), watcher.pump(0.8, steer=True))
        assert len(watcher.deltas) > before, "the other client kept receiving deltas"
        if expected[0] == "error":
            # The connection stays usable after an error reply.
            await bad.send(json.dumps(CAMERA_OK))
            await bad.send(p.ack(1))
        await bad.close()
        await watcher.ws.close()

    run(go())


@pytest.mark.parametrize("first", [json.dumps(CAMERA_OK), json.dumps({"type": "ack", "seq": 1}),
                                   json.dumps({"type": "hello", "version": 99})],
                         ids=["camera_before_hello", "ack_before_hello", "wrong_version"])
def test_08_messages_before_the_hello_close_1008(server, first):
    async def go():
        ws = await connect(server.ws)
        await ws.send(first)
        await expect_outcome(ws, ("close", 1008))

    run(go())


HANDSHAKES = [v for v in json.loads((ROOT / "proto" / "vectors" / "vectors.json").read_text())["vectors"]
              if v["kind"] == "handshake"]


@pytest.mark.parametrize("v", HANDSHAKES, ids=[v["file"] for v in HANDSHAKES])
def test_08b_a_refused_first_message_closes_with_its_code_and_reason(server, v):
    """proto/vectors' handshake cases: the close code, and the reason saying what failed (empty
    only where the WebSocket layer refuses the frame itself: a text frame that is not UTF-8)."""
    data = (ROOT / "proto" / "vectors" / v["file"]).read_bytes()

    async def go():
        ws = await connect(server.ws, max_size=p.MAX_DELTA_BYTES)
        if v["frame"] == "binary":
            await ws.send(data)
        elif v["file"].endswith(".bin"):
            await ws.send(data, text=True)  # bytes as a text frame: not UTF-8
        else:
            await ws.send(data.decode().rstrip("\n"))
        with pytest.raises(ConnectionClosed) as closed:
            while True:
                await asyncio.wait_for(ws.recv(), 10)
        got = closed.value.rcvd
        assert got is not None and got.code == v["close"], f"closed with {got}"
        if v["reason"]:
            assert v["reason"] in got.reason, f"reason {got.reason!r}, expected {v['reason']!r}"
        else:
            assert got.reason == "", got.reason

    run(go())
    assert server.get("/healthz") == (200, "ok\n"), "the server goes on"


def test_09_bad_session_names_are_refused_before_the_upgrade(server):
    async def go():
        for name in ("has space", "x" * 65, "semi;colon", ""):
            with pytest.raises(Exception):
                await connect(server.ws + "?session=" + name)

    run(go())
    assert server.process.poll() is None, "the server is still up"


def test_10_clean_shutdown_closes_clients_with_1001(server):
    async def go():
        c = await Client.open(server.ws)
        await c.pump(0.3)
        server.process.send_signal(signal.SIGINT)
        await expect_outcome(c, ("close", 1001))

    run(go())
    assert server.process.wait(timeout=15) == 0, "threads joined and a normal exit"


def test_11_sync_mode_streams_whole_frames_equal_to_the_still_image(tmp_path):
    sync = LiveServer("--mode", "sync", width=W, height=H)
    try:
        async def go():
            c = await Client.open(sync.ws, "zstd")
            assert c.hello["mode"] == "sync"
            await c.pump(1.5)
            assert c.deltas
            await c.ws.close()
            return c.fb.pixels

        assert np.array_equal(run(go()), still_image(tmp_path))
    finally:
        assert sync.stop() == 0


@pytest.mark.parametrize("mode", ["frameless", "sync"])
def test_12_moving_balls_keep_streaming_under_a_still_camera(mode):
    """Dynamic objects move while the service renders: with the camera still, the picture a
    client holds keeps changing, in both modes, and only where the balls are."""
    bouncing = LiveServer(ROOT / "scenes" / "bouncing.json", "--mode", mode, width=W, height=H)
    try:
        async def go():
            c = await Client.open(bouncing.ws, "zstd")
            await c.pump(1.0)
            first = c.fb.pixels.copy()
            await c.pump(0.35)  # a fifth of the gold ball's bounce period or so
            second = c.fb.pixels.copy()
            await c.ws.close()
            return first, second

        first, second = run(go())
        changed = np.abs(first.astype(int) - second.astype(int)).max(axis=2) > 8
        assert 0.01 < changed.mean() < 0.6, f"{changed.mean():.2%} of the pixels changed"
        # The top rows are sky above every ball's path: they stay.
        assert not changed[:4].any(), "pixels changed where no ball ever is"
    finally:
        assert bouncing.stop() == 0


def test_13_geometry_goes_to_the_client_that_asks_and_warps_back_to_the_still_image(server, tmp_path):
    """A client asking for geometry gets every pixel's depth and camera, and its points, warped
    to the camera they were traced with, give back the still image exactly; a neighbour in the
    same session that did not ask gets plain deltas. For a camera moved since, the warped picture
    is nearer that view than the unwarped one."""
    want = still_image(tmp_path)

    async def go():
        a = await Client.open(server.ws, "zstd", session="geo")
        b = await Client.open(server.ws, "zstd", session="geo")
        await a.ws.send(p.settings(geometry=True))
        await asyncio.gather(a.pump(1.5), b.pump(1.5))
        assert any(t["type"] == "settings" and t.get("geometry") is True for t in a.texts), a.texts
        assert any(t["type"] == "settings" and t.get("geometry") is False for t in b.texts), b.texts
        with_geometry = [d for d in a.deltas if d.geometry is not None]
        assert with_geometry, "geometry deltas after asking"
        assert all(d.geometry is None for d in b.deltas), "the neighbour did not ask"
        assert np.array_equal(a.fb.pixels, want) and np.array_equal(b.fb.pixels, want)
        assert np.all(np.any(a.fb.points != 0, axis=2)), "every pixel has a point once converged"
        camera = a.hello["camera"]
        assert np.array_equal(warp.warp(a.fb.pixels, a.fb.points, camera), want)
        # A camera the user just moved to, before any pixel of it arrived: what the client has,
        # warped to it, is nearer the new still image than what it has unwarped.
        moved = {**camera, "eye": [camera["eye"][0] + 0.4, *camera["eye"][1:]]}
        await a.ws.close()
        await b.ws.close()
        return a.fb.pixels.copy(), a.fb.points.copy(), moved

    pixels, points, moved = run(go())
    cameras, out = tmp_path / "moved.json", tmp_path / "moved.rgb"
    cameras.write_text(json.dumps({"cameras": [{k: moved[k] for k in ("eye", "look_at", "up", "fov")}]}))
    subprocess.run([str(BUILD / "bin" / "frameless"), "render", "--camera-path", str(cameras), "-o", str(out),
                    "--width", str(W), "--height", str(H)], check=True, capture_output=True)
    target = np.fromfile(out, dtype=np.uint8).reshape(H, W, 3).astype(float)
    rms = lambda image: float(np.sqrt(np.mean((image.astype(float) - target) ** 2)))
    assert rms(warp.warp(pixels, points, moved)) < rms(pixels), (rms(warp.warp(pixels, points, moved)), rms(pixels))


def scene_server(*extra):
    return LiveServer(str(ROOT / "scenes"), *extra, width=W, height=H)


async def wait_for_text(client, kind, seconds=60, steer=False):
    """Pumps until a text message of this type arrives; returns it."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        seen = len(client.texts)
        await client.pump(0.2, steer=steer)
        for t in client.texts[seen:]:
            if t["type"] == kind:
                return t
    raise AssertionError(f"no {kind} message in {seconds} s: {[t['type'] for t in client.texts]}")


def test_14_a_session_switches_scenes_by_name_and_both_clients_follow(tmp_path):
    """serve a folder: the hello lists its scenes (default first); a scene message switches the
    whole session, both its clients get the new scene's hello and its still picture; an unknown
    name or a path is refused with what is served, and the session goes on unchanged."""
    s = scene_server()
    try:
        async def go():
            a = await Client.open(s.ws, "zstd", session="pick")
            b = await Client.open(s.ws, "zstd", session="pick")
            names = a.hello["scenes"]
            assert names[0] == "default" and "bouncing" in names and "knot" in names, names
            assert a.hello["scene"]["name"] == "default"
            assert a.hello["scene"]["camera"]["fov"] == a.hello["camera"]["fov"]
            for bad in ("knto", "../scenes/knot.json", "/etc/passwd"):
                await a.ws.send(p.scene(bad))
                error = await wait_for_text(a, "error")
                assert error["for"] == "scene" and error["field"] == "name", error
                if bad == "knto":
                    assert "did you mean \"knot\"" in error["message"] and "default, " in error["message"], error
                a.texts.clear()
            await a.ws.send(p.scene("knot"))
            hellos = await asyncio.gather(wait_for_text(a, "hello"), wait_for_text(b, "hello"))
            for h in hellos:
                assert h["scene"]["name"] == "knot" and (h["width"], h["height"]) == (W, H), h
            await asyncio.gather(a.pump(1.5), b.pump(1.5))
            await a.ws.close()
            await b.ws.close()
            return hellos[0], a.fb.pixels.copy(), b.fb.pixels.copy()

        hello, pixels_a, pixels_b = run(go())
        out = tmp_path / "knot.png"
        subprocess.run([str(BUILD / "bin" / "frameless"), "render", str(ROOT / "scenes" / "knot.json"), "-o", str(out),
                        "--width", str(W), "--height", str(H)], check=True, capture_output=True)
        want = np.asarray(Image.open(out).convert("RGB"))
        assert np.array_equal(pixels_a, want), f"max diff {np.abs(pixels_a.astype(int) - want).max()}"
        assert np.array_equal(pixels_b, want)
        # "knto" and "knot"; the paths were refused by the message check before any lookup.
        assert s.metrics()["frameless_scene_switches_total"] == 2
    finally:
        assert s.stop() == 0


def test_15_a_still_equals_frameless_render_of_its_camera(server, tmp_path):
    """A still at 4 spp of the view a client steered to is `frameless render --spp 4` of the
    camera its metadata names, byte for byte; progress is reported on the way."""
    async def go():
        c = await Client.open(server.ws, "zstd")
        await c.send_camera(0.3)
        await c.pump(0.5)
        got = []
        await c.ws.send(p.still(4))
        deadline = time.monotonic() + 60
        while not got and time.monotonic() < deadline:
            m = await next_message(c, 0.5)
            if isinstance(m, bytes) and p.is_still(m):
                got.append(p.decode_still(m))
            elif isinstance(m, bytes):
                await c.ws.send(p.ack(p.decode_delta(m).sequence))
            elif m is not None:
                c.texts.append(p.parse_server_message(m))
        await c.ws.close()
        return got, c.texts, c.hello

    got, texts, hello = run(go())
    assert got, f"no still in 60 s: {texts}"
    still = got[0]
    meta = still.metadata
    assert (meta["width"], meta["height"], meta["samples"], meta["scene"]) == (W, H, 4, "default"), meta
    assert abs(meta["camera"]["eye"][0] - (hello["camera"]["eye"][0] + 0.3)) < 1e-5, (meta, hello["camera"])
    camera = tmp_path / "camera.json"
    camera.write_text(json.dumps({k: meta["camera"][k] for k in ("eye", "look_at", "up", "fov")}))
    out = tmp_path / "render.png"
    subprocess.run([str(BUILD / "bin" / "frameless"), "render", "--camera", str(camera), "--spp", "4", "-o", str(out),
                    "--width", str(W), "--height", str(H), "--time", str(meta["scene_time"])], check=True,
                   capture_output=True)
    assert np.array_equal(np.asarray(Image.open(io.BytesIO(still.png)).convert("RGB")),
                          np.asarray(Image.open(out).convert("RGB")))
    assert meta["rays"] >= W * H * 4 and meta["seconds"] > 0


def test_15b_a_still_of_moving_balls_is_rendered_at_exactly_the_scene_time_it_reports(tmp_path):
    """On `bouncing` the scene clock runs: the still's pixels are `frameless render --time T` at
    the T its metadata reports, byte for byte (the clock is read once for both)."""
    server = LiveServer(ROOT / "scenes" / "bouncing.json", width=W, height=H)
    try:
        async def go():
            c = await Client.open(server.ws, "zstd")
            await c.pump(0.3)
            stills = []
            for _ in range(2):
                await c.ws.send(p.still(1))
                got = None
                deadline = time.monotonic() + 60
                while got is None and time.monotonic() < deadline:
                    m = await next_message(c, 0.5)
                    if isinstance(m, bytes) and p.is_still(m):
                        got = p.decode_still(m)
                    elif isinstance(m, bytes):
                        await c.ws.send(p.ack(p.decode_delta(m).sequence))
                assert got is not None, "no still in 60 s"
                stills.append(got)
            await c.ws.close()
            return stills

        stills = run(go())
    finally:
        server.stop()
    assert stills[0].metadata["scene_time"] != stills[1].metadata["scene_time"], "the clock runs"
    for k, still in enumerate(stills):
        meta = still.metadata
        camera = tmp_path / "camera.json"
        camera.write_text(json.dumps({key: meta["camera"][key] for key in ("eye", "look_at", "up", "fov")}))
        out = tmp_path / f"render{k}.png"
        subprocess.run([str(BUILD / "bin" / "frameless"), "render", str(ROOT / "scenes" / "bouncing.json"), "--camera",
                        str(camera), "--spp", "1", "-o", str(out), "--width", str(W), "--height", str(H), "--time",
                        repr(meta["scene_time"])], check=True, capture_output=True)
        got = np.asarray(Image.open(io.BytesIO(still.png)).convert("RGB")).astype(int)
        want = np.asarray(Image.open(out).convert("RGB")).astype(int)
        assert np.array_equal(got, want), f"still {k} at {meta['scene_time']!r}: max diff {np.abs(got - want).max()}"


def test_16_still_abuse_is_refused_and_a_client_leaving_mid_still_harms_no_one(server):
    """Too many samples for the size, a second still while one renders, and a client that
    leaves with its still unfinished: errors for the first two, the still dropped for the last;
    a bystander streams on throughout."""
    async def go():
        bystander = await Client.open(server.ws, "zstd")
        c = await Client.open(server.ws, "zstd")
        await c.ws.send(json.dumps({"type": "still", "samples": 257}))
        assert (await wait_for_text(c, "error"))["field"] == "samples"
        c.texts.clear()
        # 96x64 at 256 spp is within 2^25 samples: taken; a second one while it renders is not.
        await c.ws.send(p.still(256))
        await c.ws.send(p.still(1))
        error = await wait_for_text(c, "error")
        assert error["code"] == "bad_state" and error["for"] == "still", error
        progress = await wait_for_text(c, "still_progress")
        assert 0 <= progress["rows_done"] <= progress["rows"] == H, progress
        await c.ws.close()  # its still is dropped
        got = await bystander.pump(1.0, steer=True)
        assert got, "the bystander streams on"
        # A new client gets a still at once: the dropped one no longer holds the renderer.
        d = await Client.open(server.ws, "zstd")
        await d.ws.send(p.still(1))
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            m = await next_message(d, 0.5)
            if isinstance(m, bytes) and p.is_still(m):
                break
            if isinstance(m, bytes):
                await d.ws.send(p.ack(p.decode_delta(m).sequence))
        else:
            raise AssertionError("no still for the next client")
        await d.ws.close()
        await bystander.ws.close()

    run(go())
    values = server.wait_for_metrics(lambda v: v["frameless_stills_rendered_total"] >= 1)
    assert values["frameless_stills_refused_total"] == 1, values


def test_16b_a_still_asked_for_with_the_hello_before_the_view_exists_is_refused():
    """A still sent right behind the hello, while the new session's 1280x720 View is still being
    built off the network thread: refused with bad_state (it once dereferenced the missing View),
    and the server goes on."""
    big = LiveServer(width=1280, height=720)
    try:
        async def go():
            firsts = []
            for _ in range(5):
                async with connect(big.ws, max_size=p.MAX_DELTA_BYTES) as eager:
                    await eager.send(p.hello(encoding="zstd"))
                    await eager.send(p.still(1))
                    firsts.append(p.parse_server_message(await asyncio.wait_for(eager.recv(), 30)))
            return firsts

        firsts = run(go())
        assert all(m["type"] in ("hello", "error") for m in firsts), firsts
        refused = [m for m in firsts if m["type"] == "error"]
        assert refused and all(m["code"] == "bad_state" and m["for"] == "still" for m in refused), firsts
        assert big.get("/healthz")[0] == 200, "the server goes on"
    finally:
        assert big.stop() == 0


def test_17_isovalues_move_the_isosurface_for_the_session_and_bad_ones_are_refused(tmp_path):
    """serve scenes/iso.json: the hello describes its volume; isovalues of the wrong count, out of
    the volume's values, of the wrong type or sent during a scene switch are refused (the rest of
    the message applies), a burst of valid ones is taken, and both clients of the session end on
    the picture `frameless render --isovalue` gives, while a client of another session keeps the
    scene's own isovalue."""
    iso = LiveServer(str(ROOT / "scenes" / "iso.json"), str(ROOT / "scenes" / "default.json"), width=W, height=H)
    try:
        async def go():
            a = await Client.open(iso.ws, "zstd", session="vol")
            b = await Client.open(iso.ws, "zstd", session="vol")
            other = await Client.open(iso.ws, "zstd", session="elsewhere")
            volumes = a.hello["scene"]["volumes"]
            assert len(volumes) == 1 and volumes[0]["isovalue"] == 0.5, volumes
            assert 0 <= volumes[0]["min"] < 0.01 and volumes[0]["max"] == 1, volumes
            assert a.hello["settings"]["isovalues"] == [0.5], a.hello["settings"]
            for bad, path in (([0.2, 0.3], "/isovalues:"), ([1.5], "/isovalues/0:"), ([-1], "/isovalues/0:")):
                await a.ws.send(p.settings(isovalues=bad, alpha=0.5))
                deadline = time.monotonic() + 30
                while not {"error", "settings"} <= {t["type"] for t in a.texts}:
                    assert time.monotonic() < deadline, a.texts
                    await a.pump(0.2)
                error = next(t for t in a.texts if t["type"] == "error")
                assert (error["code"], error["for"], error["field"]) == ("bad_field", "settings", "isovalues"), error
                assert path in error["message"], error
                settings = next(t for t in a.texts if t["type"] == "settings")
                assert settings["alpha"] == 0.5 and settings["isovalues"] == [0.5], settings
                a.texts.clear()
            await a.ws.send(json.dumps({"type": "settings", "isovalues": ["high"]}))
            assert (await wait_for_text(a, "error"))["field"] == "isovalues"
            await a.ws.send(json.dumps({"type": "settings", "isovalues": [0.5] * 9}))
            assert (await wait_for_text(a, "error"))["field"] == "isovalues"
            a.texts.clear()
            # A slider dragged fast: 200 values in a burst, the last one wins.
            for k in range(200):
                await a.ws.send(p.settings(isovalues=[0.3 + 0.001 * (k % 50)]))
            await a.ws.send(p.settings(isovalues=[0.35], alpha=1.0))
            for c in (a, b):
                deadline = time.monotonic() + 30
                while not any(t["type"] == "settings" and t["isovalues"] == [0.35] and t["alpha"] == 1.0
                              for t in c.texts):
                    assert time.monotonic() < deadline, "no settings with the last isovalue"
                    await c.pump(0.2)
            await asyncio.gather(a.pump(2.0), b.pump(2.0), other.pump(2.0))
            pictures = a.fb.pixels.copy(), b.fb.pixels.copy(), other.fb.pixels.copy()
            # During a switch, isovalues are refused with bad_state.
            await a.ws.send(p.scene("default"))
            await a.ws.send(p.settings(isovalues=[0.4]))
            error = await wait_for_text(a, "error")
            assert error["code"] in ("bad_state", "bad_field"), error  # bad_field once the switch is shown
            for c in (a, b, other):
                await c.ws.close()
            return pictures

        pixels_a, pixels_b, pixels_other = run(go())
        render = lambda out, *extra: subprocess.run(
            [str(BUILD / "bin" / "frameless"), "render", str(ROOT / "scenes" / "iso.json"), "-o", str(out),
             "--width", str(W), "--height", str(H), *extra], check=True, capture_output=True)
        render(tmp_path / "at035.png", "--isovalue", "0.35")
        render(tmp_path / "own.png")
        want = np.asarray(Image.open(tmp_path / "at035.png").convert("RGB"))
        own = np.asarray(Image.open(tmp_path / "own.png").convert("RGB"))
        assert not np.array_equal(want, own), "0.35 must look different from 0.5"
        assert np.array_equal(pixels_a, want), f"max diff {np.abs(pixels_a.astype(int) - want).max()}"
        assert np.array_equal(pixels_b, want)
        assert np.array_equal(pixels_other, own), "another session keeps the scene's isovalue"
        assert iso.get("/healthz")[0] == 200
    finally:
        assert iso.stop() == 0


def test_18_a_server_still_loading_answers_healthz_503_and_closes_hellos_with_1013(tmp_path):
    """A scene that takes seconds to load (the crack at 10 million spheres): the port answers at
    once, /healthz says 503 "loading" (frameless_loading 1) and a client's hello gets close 1013
    (try again later) until the scene is served; then /healthz is 200 and the same client's
    retry streams."""
    import socket
    import urllib.error
    import urllib.request
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    process = subprocess.Popen([str(BUILD / "bin" / "frameless"), "serve", "--port", str(port), "--threads", "2",
                                "--width", str(W), "--height", str(H), str(ROOT / "scenes" / "full-scale" / "crack.json"),
                                "--sphere-count", "10000000"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        def healthz():
            try:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/healthz", timeout=5) as r:
                    return r.status, r.read().decode()
            except urllib.error.HTTPError as e:
                return e.code, e.read().decode()
            except OSError:
                return None, ""  # not listening yet

        seen = []
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            status, body = healthz()
            if status is not None and (not seen or seen[-1][0] != status):
                seen.append((status, body))
            if status == 503 and len(seen) == 1:
                with urllib.request.urlopen(f"http://127.0.0.1:{port}/metrics", timeout=5) as r:
                    assert "frameless_loading 1" in r.read().decode()

                async def hello_while_loading():
                    async with connect(f"ws://127.0.0.1:{port}/ws", max_size=p.MAX_DELTA_BYTES) as ws:
                        await ws.send(p.hello(encoding="zstd"))
                        try:
                            await asyncio.wait_for(ws.recv(), 30)
                        except ConnectionClosed as e:
                            return e.rcvd.code, e.rcvd.reason
                    return None, None
                code, reason = run(hello_while_loading())
                # The load may end between /healthz and the hello: then it is served.
                assert (code, "loading" in (reason or "")) in ((1013, True), (None, False)), (code, reason)
            if status == 200:
                break
            time.sleep(0.02)  # the polling interval
        assert [s for s, _ in seen] == [503, 200], seen
        assert seen[0][1] == "loading\n", seen
        assert "serving \"crack\"" in process.stdout.readline()

        async def stream():
            c = await Client.open(f"ws://127.0.0.1:{port}/ws", "zstd")
            got = await c.pump(1.0)
            await c.ws.close()
            return got
        assert run(stream()), "once served, clients stream"
    finally:
        process.send_signal(signal.SIGINT)
        assert process.wait(60) == 0


def read_frame(sock, buf):
    """One WebSocket frame from a raw socket: (fin, opcode, payload, the rest of the bytes)."""
    import struct

    def need(n):
        nonlocal buf
        while len(buf) < n:
            data = sock.recv(65536)
            assert data, "the server closed the TCP connection"
            buf += data

    need(2)
    fin, op, length, header = bool(buf[0] & 0x80), buf[0] & 0x0F, buf[1] & 0x7F, 2
    if length == 126:
        need(4)
        length, header = struct.unpack(">H", buf[2:4])[0], 4
    elif length == 127:
        need(10)
        length, header = struct.unpack(">Q", buf[2:10])[0], 10
    need(header + length)
    return fin, op, bytes(buf[header:header + length]), buf[header + length:]


def test_19_each_delta_is_one_frame_and_a_client_that_closes_mid_stream_gets_the_servers_close():
    """PROTOCOL.md, "Connection" and "Close codes": a delta is one unfragmented binary frame; a
    client that closes while deltas stream gets the server's close frame back. (In 4 KiB
    fragments, a delta of 320x240 raw pixels was 57 frames; the websockets client stops reading
    past 16 unread frames, so after its own close it never reached the server's answer and ended
    at its close timeout, 19 closes of 20.)"""
    import base64
    import os
    import socket
    import struct
    s = LiveServer(width=320, height=240)
    try:
        sock = socket.create_connection(("127.0.0.1", s.port), timeout=30)
        key = base64.b64encode(os.urandom(16)).decode()
        sock.sendall(f"GET /ws HTTP/1.1\r\nHost: 127.0.0.1:{s.port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                     f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n\r\n".encode())
        buf = b""
        while b"\r\n\r\n" not in buf:
            buf += sock.recv(4096)
        buf = buf[buf.index(b"\r\n\r\n") + 4:]
        def send_text(text):  # a masked text frame, as clients send
            data, mask = text.encode(), os.urandom(4)
            length = bytes([0x80 | len(data)]) if len(data) < 126 else bytes([0x80 | 126]) + struct.pack(">H", len(data))
            sock.sendall(b"\x81" + length + mask + bytes(c ^ mask[i % 4] for i, c in enumerate(data)))

        send_text(p.hello(encoding="raw"))
        deltas = []  # (fin, opcode, bytes) of each binary or continuation frame, until one over 4 KiB
        for _ in range(500):
            fin, op, payload, buf = read_frame(sock, buf)
            if op in (0, 2):
                deltas.append((fin, op, len(payload)))
                assert (fin, op) == (True, 2), f"a delta's frame: {deltas}"
                delta = p.decode_delta(payload)
                assert (delta.width, delta.height) == (320, 240)
                send_text(p.ack(delta.sequence))
                if len(payload) > 4096:
                    break
        assert deltas and deltas[-1][2] > 4096, f"no delta over one 4 KiB fragment came: {deltas}"
        sock.close()

        async def close_after_first_delta():
            async with connect(s.ws, max_size=p.MAX_DELTA_BYTES, close_timeout=10) as ws:
                await ws.send(p.hello(encoding="raw"))
                while not isinstance(await asyncio.wait_for(ws.recv(), 30), bytes):
                    pass
                await ws.close()
                return ws.protocol.close_rcvd

        for round_ in range(5):
            answer = run(close_after_first_delta())
            assert answer is not None and answer.code == 1000, f"round {round_}: no close frame from the server"
        s.wait_for_metrics(lambda m: m["frameless_sessions_active"] == 0)
    finally:
        s.stop()

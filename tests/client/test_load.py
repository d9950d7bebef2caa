"""frameless-load against a live server: 4 clients for 5 s give non-zero rates, sane latencies
and exit 0, with the JSON and plot it promises; a viewer killed mid-stream next to them does
not disturb their figures."""
import json
import os
import signal
import subprocess
import sys
import time

import pytest

from conftest import ROOT
from service_fixtures import LiveServer

LOAD = ROOT / ".venv" / "bin" / "frameless-load"


@pytest.fixture
def server():
    s = LiveServer(width=128, height=96)
    yield s
    s.stop()


def run_load(server, tmp_path, *extra):
    out = tmp_path / "load.json"
    r = subprocess.run([str(LOAD), server.ws, "--clients", "4", "--duration", "5", "--json", str(out), *extra],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    return json.loads(out.read_text()), r.stdout


@pytest.mark.parametrize("mode", ["shared", "separate"])
def test_01_four_clients_for_five_seconds(server, tmp_path, mode):
    result, stdout = run_load(server, tmp_path, "--session-mode", mode, "--motion", "orbit", "--plot",
                              str(tmp_path / "load.png"))
    total = result["total"]
    assert total["deltas_per_s"] > 0 and total["pixels_per_s"] > 0 and total["bytes_per_s"] > 0
    assert total["connection_failures"] == 0 and total["close_codes"] == []
    lat = total["latency_ms"]
    assert lat["p50"] is not None and 0 < lat["p50"] <= lat["p95"] <= lat["p99"] < 5000, lat
    assert len(result["clients"]) == 4
    for c in result["clients"]:
        assert c["connected"] and c["error"] is None
        assert c["deltas_per_s"] > 0 and c["pixels_per_s"] > 0
        assert c["latency_ms"]["p50"] is not None
    sessions = {c["session"] for c in result["clients"]}
    assert len(sessions) == (1 if mode == "shared" else 4)
    assert "total" in stdout and "connection failures: 0" in stdout
    assert (tmp_path / "load.png").stat().st_size > 1000
    # The server's own figures over the window, from /metrics: it rendered while the clients orbited.
    assert result["server"]["render_pixels_per_s"] > 0 and "mpi_ranks" not in result["server"], result["server"]
    assert "server: rendered" in stdout


VICTIM = """
import asyncio, sys
from websockets.asyncio.client import connect
from frameless_client import protocol as p
async def main():
    async with connect(sys.argv[1], max_size=p.MAX_DELTA_BYTES) as ws:
        await ws.send(p.hello())
        async for m in ws:
            if isinstance(m, bytes):
                await ws.send(p.ack(p.decode_delta(m).sequence))
                print("delta", flush=True)
asyncio.run(main())
"""


def test_02_a_client_killed_mid_stream_does_not_disturb_the_others(server, tmp_path):
    victim = subprocess.Popen([sys.executable, "-c", VICTIM, server.ws], stdout=subprocess.PIPE, text=True,
                              env={**os.environ, "PYTHONPATH": str(ROOT / "client")})
    assert victim.stdout.readline().strip() == "delta", "the victim streams"
    # Orbiting, so every client's View renders all along (a still one converges and goes quiet).
    load = subprocess.Popen([str(LOAD), server.ws, "--clients", "4", "--duration", "5", "--motion", "orbit", "--json",
                             str(tmp_path / "load.json")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(2)
    victim.send_signal(signal.SIGKILL)
    victim.wait(timeout=10)
    out, err = load.communicate(timeout=120)
    assert load.returncode == 0, out + err
    result = json.loads((tmp_path / "load.json").read_text())
    assert result["total"]["connection_failures"] == 0
    rates = [c["deltas_per_s"] for c in result["clients"]]
    assert min(rates) > 0 and max(rates) < 3 * min(rates), f"per-client delta rates {rates}"
    assert server.process.poll() is None, "the server is still up"
    assert server.get("/healthz") == (200, "ok\n")


def test_03_refuses_non_loopback_targets(tmp_path):
    r = subprocess.run([str(LOAD), "ws://192.0.2.1:8080/ws", "--duration", "1"], capture_output=True, text=True,
                       timeout=30)
    assert r.returncode == 2 and "not a loopback address" in r.stderr


def test_04_a_failed_client_fails_the_run_and_the_table_says_so(tmp_path):
    """Against a port nobody serves: exit status 1, the total row 'failed', units in the headers,
    the CSV beside the JSON."""
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    r = subprocess.run([str(LOAD), f"http://127.0.0.1:{port}/", "--clients", "1", "--duration", "0.5", "--warmup",
                        "0", "--csv", str(tmp_path / "load.csv")], capture_output=True, text=True, timeout=60)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "1 client," in r.stdout and "lat p50 ms" in r.stdout and "Mbit/s" in r.stdout, r.stdout
    total = next(line for line in r.stdout.splitlines() if line.strip().startswith("total"))
    assert "failed (1 of 1 clients)" in total, total
    rows = (tmp_path / "load.csv").read_text().splitlines()
    assert rows[0].startswith("client,deltas/s,Mpx/s,MB/s,Mbit/s") and rows[-1].startswith("total,"), rows


def test_05_four_clients_on_one_slow_link_each_get_a_fair_share(tmp_path):
    """Issue 35's sharing: four viewers behind one 4 Mbit/s line (the emulator's shared link),
    each its own session; the link, not the renderer, is the limit. Each client's bytes within
    20% of the mean: one client's flow control does not take another's share."""
    s = LiveServer(width=320, height=240)
    try:
        out = tmp_path / "load.json"
        r = subprocess.run([str(LOAD), s.ws, "--clients", "4", "--duration", "6", "--warmup", "2", "--json", str(out),
                            "--link", "4/1/40", "--shared-link"], capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stdout + r.stderr
        result = json.loads(out.read_text())
    finally:
        s.stop()
    assert result["link"]["shared"] and result["total"]["connection_failures"] == 0, result["total"]
    rates = [c["bytes_per_s"] for c in result["clients"]]
    mean = sum(rates) / len(rates)
    assert all(abs(x / mean - 1) <= 0.2 for x in rates), f"bytes/s per client {rates}, mean {mean:.0f}"
    # Together they fill the line and no more (4 Mbit/s is 500,000 bytes/s).
    assert sum(rates) <= 500_000 * 1.05, rates
    assert all(c["link"] and c["link"]["rate_mbit_per_s"] for c in result["clients"]), "each client's link was measured"


def test_06_exact_times_the_picture_to_frameless_render_and_says_when_it_never_gets_there(tmp_path):
    """--exact (issue 35's "exact within 1 s of the camera stopping", measured): through a link too
    slow for zstd, with JPEG while moving, the client's picture after the camera went home equals
    `frameless render` of the scene pixel for pixel, and the run says how long that took; against
    an image one pixel off, it is never exact (None), not a figure."""
    from PIL import Image
    ref = tmp_path / "ref.png"
    subprocess.run([str(ROOT / "build" / "bin" / "frameless"), "render", "-o", str(ref), "--width", "160",
                    "--height", "120"], check=True, capture_output=True, timeout=120)
    wrong = tmp_path / "wrong.png"
    image = Image.open(ref).convert("RGB")
    image.putpixel((80, 60), tuple((v + 1) % 256 for v in image.getpixel((80, 60))))
    image.save(wrong)
    s = LiveServer(width=160, height=120)
    try:
        results = {}
        for name, path in (("right", ref), ("wrong", wrong)):
            out = tmp_path / f"{name}.json"
            r = subprocess.run([str(LOAD), s.ws, "--clients", "1", "--duration", "2", "--warmup", "0.5",
                                "--geometry", "--lossy-while-moving", "--link", "1/1/20", "--settle", "8",
                                "--exact", str(path), "--json", str(out)], capture_output=True, text=True, timeout=120)
            assert r.returncode == 0, r.stdout + r.stderr
            results[name] = json.loads(out.read_text())
    finally:
        s.stop()
    right, wrong_result = results["right"], results["wrong"]
    assert right["config"]["size"] == [160, 120], right["config"]
    exact = right["clients"][0]["exact_s"]
    assert exact is not None and 0 < exact <= 8, right["clients"][0]
    assert right["total"]["exact_s"] == exact
    assert wrong_result["clients"][0]["exact_s"] is None, wrong_result["clients"][0]
    assert wrong_result["total"]["exact_s"] is None


def test_07_exact_refuses_what_it_cannot_time(tmp_path):
    missing = subprocess.run([str(LOAD), "ws://127.0.0.1:9/ws", "--settle", "2", "--exact", str(tmp_path / "no.png")],
                             capture_output=True, text=True, timeout=60)
    assert missing.returncode == 2 and "--exact" in missing.stderr, missing.stderr
    no_settle = subprocess.run([str(LOAD), "ws://127.0.0.1:9/ws", "--exact", str(tmp_path / "no.png")],
                               capture_output=True, text=True, timeout=60)
    assert no_settle.returncode == 2 and "needs --settle" in no_settle.stderr, no_settle.stderr

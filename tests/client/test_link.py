"""The emulated link of the link benchmark (frameless_client/link.py): its self-test against its
configuration (bounds a link cannot beat, not speed figures), backpressure to a sender whose
receiver stops reading, and frameless-load streaming through it."""
import asyncio
import json
import subprocess

import pytest

from conftest import ROOT
from frameless_client.link import Link, LinkSpec, self_test
from service_fixtures import LiveServer

LOAD = ROOT / ".venv" / "bin" / "frameless-load"


def test_01_a_link_spec_parses_and_bad_ones_are_refused():
    spec = LinkSpec.parse("20/5/50")
    assert (spec.down_mbit, spec.up_mbit, spec.rtt_ms) == (20, 5, 50) and str(spec) == "20/5/50"
    assert spec.buffer_bytes(20) == 20e6 / 8 * 0.05  # one bandwidth-delay product
    for bad in ("20/5", "fast/5/50", "0/5/50", "20/5/-1", "20/5/50/1"):
        with pytest.raises(ValueError):
            LinkSpec.parse(bad)


def test_02_the_self_test_finds_the_configured_link():
    """No faster than configured (a round trip below the RTT or a rate above the link's is a
    broken emulator, whatever the machine's load); and close to it, within what a loaded test
    machine allows (the figures themselves are printed)."""
    r = asyncio.run(self_test(LinkSpec.parse("20/5/50"), seconds=1.0))
    print(json.dumps(r, indent=1))
    assert r["rtt_ms_min"] >= 50.0, r
    assert r["rtt_ms_min"] < 50.0 + 50.0, r
    assert r["down_mbit"] <= 20 * 1.02 and r["up_mbit"] <= 5 * 1.02, r
    assert r["down_mbit"] >= 20 * 0.5 and r["up_mbit"] >= 5 * 0.5, r


def test_03_a_receiver_that_stops_reading_stops_the_sender():
    """Bytes the link accepted while nothing reads at the far end are bounded by its buffer, its
    wire and the sockets' own buffers: the sender's drain blocks instead of the link queueing
    without bound."""
    async def go():
        stalled = asyncio.Event()

        async def never_reads(reader, writer):
            await stalled.wait()
            writer.close()

        far = await asyncio.start_server(never_reads, "127.0.0.1", 0)
        link = await Link(LinkSpec.parse("50/50/20"), "127.0.0.1", far.sockets[0].getsockname()[1]).start()
        _, writer = await asyncio.open_connection("127.0.0.1", link.port)
        sent, chunk = 0, b"x" * 65536
        while sent < (256 << 20):
            writer.write(chunk)
            try:
                await asyncio.wait_for(writer.drain(), 2.0)
            except asyncio.TimeoutError:
                break  # backpressure reached the sender
            sent += len(chunk)
        stalled.set()
        writer.close()
        await link.stop()
        far.close()
        return sent

    sent = asyncio.run(go())
    # 50 Mbit/s x 20 ms is 125 KB of buffer and as much on the wire; loopback sockets buffer a
    # few MB more. 256 MiB getting through would mean no backpressure at all.
    assert sent < (64 << 20), f"{sent} bytes accepted with nobody reading"


def test_04_frameless_load_streams_through_a_link_and_says_so(tmp_path):
    server = LiveServer(width=128, height=96)
    try:
        out = tmp_path / "load.json"
        r = subprocess.run([str(LOAD), server.ws, "--clients", "2", "--duration", "2", "--warmup", "0.5", "--link",
                            "20/5/50", "--json", str(out)], capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stdout + r.stderr
        result = json.loads(out.read_text())
        assert result["link"]["down_mbit"] == 20 and result["link"]["rtt_ms"] == 50, result["link"]
        assert result["total"]["deltas_per_s"] > 0 and result["total"]["connection_failures"] == 0
        # Camera to pixel cannot beat the round trip.
        assert result["total"]["latency_ms"]["p50"] >= 50, result["total"]["latency_ms"]
        assert "through a 20/5 Mbit/s, 50 ms link" in r.stdout
        bad = subprocess.run([str(LOAD), server.ws, "--link", "20/5"], capture_output=True, text=True, timeout=60)
        assert bad.returncode == 2 and "DOWN/UP/RTT" in bad.stderr, bad.stderr
    finally:
        server.stop()

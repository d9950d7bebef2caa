"""Embree's ISA as a test dimension: `frameless render` and a served client under SSE4.2, AVX2 and
the machine's best (whichever of them this CPU runs), each held to the native picture. The unit
tests that trace packets run under the same ISAs from `make test-isas`."""
import asyncio
import os
import re
import subprocess

import numpy as np
import pytest
from PIL import Image

from conftest import BUILD, ROOT
from service_fixtures import Client, LiveServer, run

W, H = 96, 64


def cpu_isas():
    """The ISAs this CPU runs, as `frameless --version` lists them."""
    line = subprocess.run([str(BUILD / "bin" / "frameless"), "--version"], capture_output=True, text=True,
                          check=True).stdout
    match = re.search(r"this CPU runs ([a-z0-9., ]+)\)", line)
    assert match, line
    return [isa.strip() for isa in match.group(1).split(",")]


def dimension():
    isas = cpu_isas()
    wanted = [isa for isa in ("sse4.2", "avx2") if isa in isas]
    if isas[-1] not in wanted:
        wanted.append(isas[-1])
    return wanted


ISAS = dimension()


def env_with(isa):
    env = dict(os.environ)
    env.pop("FRAMELESS_MAX_ISA", None)
    env["FRAMELESS_ISA"] = isa
    return env


def render(tmp_path, name, scene=None, isa=None, extra=()):
    out = tmp_path / f"{name}.png"
    args = [str(BUILD / "bin" / "frameless"), "render", *([str(scene)] if scene else []), "-o", str(out),
            "--width", str(W), "--height", str(H), *extra]
    r = subprocess.run(args, capture_output=True, text=True, env=env_with(isa) if isa else None, timeout=120)
    assert r.returncode == 0, r.stderr
    return np.asarray(Image.open(out).convert("RGB")).astype(int)


def assert_nearly_equal(got, want, what):
    # Embree's kernels for different ISAs may round a hit's last bit differently: a step of 1 in
    # a rare pixel is that; anything more is a wrong packet.
    diff = np.abs(got - want)
    assert diff.max() <= 2 and (diff > 0).mean() < 0.005, (
        f"{what}: max diff {diff.max()}, {(diff > 0).mean():.4%} of values differ")


# Triangles, sphere groups (the project's own kernels), splines and an isosurface (user geometry
# through embree/user_geometry.h), soft shadows: everything that traces packets.
SCENES = [(None, ()), ("spheres.json", ("--sphere-count", "20000")), ("teapot.json", ()), ("iso.json", ()),
          ("knot.json", ("--shadows", "approximate"))]


@pytest.mark.parametrize("isa", ISAS)
def test_01_render_under_each_isa_gives_the_native_picture(tmp_path, isa):
    for scene, extra in SCENES:
        path = ROOT / "scenes" / scene if scene else None
        want = render(tmp_path, "native", path, None, extra)
        got = render(tmp_path, isa, path, isa, extra)
        assert_nearly_equal(got, want, f"{scene or 'default'} under {isa}")


@pytest.mark.parametrize("isa", ISAS)
def test_02_a_served_client_under_each_isa_gets_that_isas_still(tmp_path, isa):
    want = render(tmp_path, isa, None, isa)
    server = LiveServer(width=W, height=H, env=env_with(isa))
    try:
        info = [k for k in server.metrics() if k.startswith("frameless_machine_info")]
        assert len(info) == 1 and f'isa="{isa}"' in info[0], info

        async def go():
            c = await Client.open(server.ws, "zstd")
            await c.pump(1.5)
            assert c.deltas, "no delta arrived"
            await c.ws.close()
            return c.fb.pixels

        got = run(go()).astype(int)
        assert np.array_equal(got, want), f"served under {isa}: max diff {np.abs(got - want).max()}"
    finally:
        assert server.stop() == 0


def test_03_a_request_this_cpu_cannot_serve_is_one_line_and_exit_2(tmp_path):
    frameless = str(BUILD / "bin" / "frameless")
    out = str(tmp_path / "x.png")
    above = {"sse2": "sse4.2", "sse4.2": "avx", "avx": "avx2", "avx2": "avx512"}.get(cpu_isas()[-1])
    cases = [(["--isa", "avx3"], None, "--isa avx3: no such ISA"),
             (["--max-isa", "bogus"], None, "--max-isa bogus: no such ISA"),
             ([], {"FRAMELESS_ISA": "sse5"}, "FRAMELESS_ISA=sse5: no such ISA"),
             (["--packet-width", "5"], None, "--packet-width: a packet width is 4, 8 or 16"),
             ([], {"FRAMELESS_PACKET_WIDTH": "32"}, "FRAMELESS_PACKET_WIDTH=32"),
             (["--isa", "avx2", "--max-isa", "sse4.2"], None, "--isa avx2 is above --max-isa sse4.2")]
    if above:
        cases += [(["--isa", above], None, f"cannot run Embree's {above} kernels"),
                  (["--max-isa", above], None, f"cannot run Embree's {above} kernels"),
                  # The CPU's answer comes before the comparison with a cap.
                  (["--isa", above], {"FRAMELESS_MAX_ISA": "sse4.2"}, f"cannot run Embree's {above} kernels")]
    # Each case alone: none of the run's own FRAMELESS_ISA, FRAMELESS_MAX_ISA (make test may run
    # under one) or FRAMELESS_PACKET_WIDTH.
    clean = {k: v for k, v in os.environ.items() if k not in ("FRAMELESS_ISA", "FRAMELESS_MAX_ISA",
                                                            "FRAMELESS_PACKET_WIDTH")}
    for args, env, message in cases:
        for command in (["render", "-o", out], ["bench", "--seconds", "0.1"], ["serve", "--port", "0"]):
            r = subprocess.run([frameless, *command, *args], capture_output=True, text=True, timeout=60,
                               env={**clean, **(env or {})})
            lines = r.stderr.strip().splitlines()
            assert r.returncode == 2 and len(lines) == 1 and message in lines[0], (command, args, env, r.stderr)


def test_04_the_binary_says_what_it_runs_on(tmp_path):
    frameless = str(BUILD / "bin" / "frameless")
    version = subprocess.run([frameless, "--version"], capture_output=True, text=True, env=env_with(ISAS[0]))
    assert version.returncode == 0 and f"Embree {ISAS[0]}" in version.stdout, version.stdout
    r = subprocess.run([frameless, "bench", "--seconds", "0.2", "--width", "64", "--height", "64", "--json",
                        "--packet-width", "4"], capture_output=True, text=True, check=True, env=env_with(ISAS[0]))
    import json
    machine = json.loads(r.stdout)["machine"]
    assert machine["isa"] == ISAS[0] and machine["packet_width"] == 4 and machine["packet_width_source"] == "--packet-width"
    assert machine["cpu"] and machine["cpu_isas"] == cpu_isas() and 4 in machine["native_packet_widths"]

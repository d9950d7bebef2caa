"""`frameless bench --json`: one JSON object with the figures the engines' targets are judged by.
Behaviour only (keys, consistency, positive rates); no test asserts a speed."""
import json

import pytest

from conftest import ROOT


def bench(run_frameless, *args):
    r = run_frameless("bench", "--seconds", 0.3, "--width", 96, "--height", 64, "--json", *args, timeout=120)
    assert r.returncode == 0, r.stderr
    lines = [l for l in r.stdout.splitlines() if l.strip()]
    assert len(lines) == 1, r.stdout
    return json.loads(lines[0])


@pytest.mark.parametrize("mode", ["frameless", "sync"])
@pytest.mark.parametrize("shading", ["eyelight", "full"])
def test_01_reports_every_figure(run_frameless, mode, shading):
    j = bench(run_frameless, "--mode", mode, "--shading", shading, "--threads", 2)
    assert j["mode"] == mode and j["shading"] == shading and j["threads"] == 2
    assert (j["width"], j["height"]) == (96, 64)
    assert j["seconds"] >= 0.3
    for key in ("pixels_per_s", "rays_per_s", "raw_primary_rays_per_s", "raw_primary_packet_rays_per_s"):
        assert j[key] > 0, key
    # The engine runs in four slices, the raw loop before, between and after them: its rate is the
    # mean of the five runs, pixels per raw ray the median of the slices' (each against the mean of
    # the runs around it).
    runs = j["raw_primary_rays_per_s_runs"]
    assert len(runs) == 5 and all(r > 0 for r in runs)
    assert j["raw_primary_rays_per_s"] == pytest.approx(sum(runs) / 5, rel=1e-9)
    slices = j["slices"]
    assert len(slices) == 4
    for k, s in enumerate(slices):
        assert s["raw_primary_rays_per_s"] == pytest.approx(0.5 * (runs[k] + runs[k + 1]), rel=1e-9)
        assert s["pixels_per_raw_primary_ray"] == pytest.approx(s["pixels_per_s"] / s["raw_primary_rays_per_s"], rel=1e-9)
    ratios = sorted(s["pixels_per_raw_primary_ray"] for s in slices)
    assert j["pixels_per_raw_primary_ray"] == pytest.approx(0.5 * (ratios[1] + ratios[2]), rel=1e-9)
    assert j["seconds"] == pytest.approx(sum(s["seconds"] for s in slices), rel=1e-9)
    split = j["rays_per_s_split"]
    assert split["primary"] > 0
    assert abs(split["primary"] + split["shadow"] + split["secondary"] - j["rays_per_s"]) <= 1e-6 * j["rays_per_s"] + 1
    if shading == "eyelight":
        assert split["shadow"] == 0 and split["secondary"] == 0
        # Counters are read one after another while threads run: equal up to one quantum.
        assert split["primary"] == pytest.approx(j["pixels_per_s"], rel=2e-3)
    assert len(j["thread_pixels"]) == 2 and all(p > 0 for p in j["thread_pixels"])
    if mode == "sync":
        assert j["frames_per_s"] > 0
        assert 0 <= j["dispatch_overhead"] < 1
    else:
        assert "frames_per_s" not in j


def test_02_scene_argument_and_table_output(run_frameless):
    r = run_frameless("bench", ROOT / "scenes" / "knot.json", "--seconds", 0.2, "--width", 64, "--height", 48,
                      "--threads", 1)
    assert r.returncode == 0, r.stderr
    assert "knot" in r.stdout and "pixels/s" in r.stdout and "raw primary rays/s" in r.stdout
    assert "96002 primitives" in r.stdout, "600 x 80 x 2 knot triangles and a 2-triangle floor"


def test_03_bad_arguments_exit_2(run_frameless):
    assert run_frameless("bench", "--mode", "async").returncode == 2
    assert run_frameless("bench", "--shading", "toon").returncode == 2
    assert run_frameless("bench", "--threads", 0).returncode == 2
    r = run_frameless("bench", "/no/such/scene.json", "--seconds", 0.1)
    assert r.returncode == 2 and "does not exist" in r.stderr


def test_04_shadow_method_in_the_report(run_frameless):
    for method in ("hard", "beam", "approximate", "stochastic"):
        r = run_frameless("bench", "--seconds", 0.2, "--width", 48, "--height", 32, "--threads", 1,
                          "--shadows", method, "--json")
        assert r.returncode == 0, r.stderr
        report = json.loads(r.stdout)
        assert report["shadow_method"] == method
        assert report["rays_per_s_split"]["shadow"] > 0


def test_05_memory_latency_needs_no_scene_and_covers_1_to_512_mib(run_frameless):
    r = run_frameless("bench", "--memory-latency", "--json", timeout=120)
    assert r.returncode == 0, r.stderr
    figures = json.loads(r.stdout)["memory_latency"]
    assert [f["bytes"] >> 20 for f in figures] == [1, 2, 4, 8, 16, 32, 64, 128, 512], figures
    assert all(f["ns_per_load"] > 0 for f in figures), figures
    table = run_frameless("bench", "--memory-latency", timeout=120)
    assert table.returncode == 0, table.stderr
    rows = [l.split() for l in table.stdout.splitlines() if l.strip().endswith("ns a load")]
    assert [int(row[0]) for row in rows] == [1, 2, 4, 8, 16, 32, 64, 128, 512], table.stdout
    # It measures no scene or engine, so a scene or an engine option beside it is refused, not ignored.
    for extra in (["scenes/knot.json"], ["--threads", "2"], ["--shading", "eyelight"]):
        r = run_frameless("bench", "--memory-latency", *extra)
        assert r.returncode == 2 and "excludes" in r.stderr and "--memory-latency" in r.stderr, (extra, r.stderr)

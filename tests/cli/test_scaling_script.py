"""docs/make_scaling.py, the scaling figures of docs/scenes.md: rounds that alternate the counts' order,
each round's growth, medians per count (run small here, into a folder of the test's own)."""
import importlib.util
import json
import subprocess
import sys

from conftest import ROOT

SCRIPT = ROOT / "docs" / "make_scaling.py"


def load_script():
    spec = importlib.util.spec_from_file_location("make_scaling", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def run(round_, count, shading, rate):
    return {"round": round_, "count": count, "spheres": count + 1, "shading": shading, "pixels_per_s": rate,
            "raw_rays_per_s": 2 * rate, "raw_packet_rays_per_s": 3 * rate, "pixels_per_raw_ray": 0.5, "fps": rate / 100}


def test_01_medians_per_count_and_each_rounds_growth():
    m = load_script()
    runs = [run(0, 10, "eyelight", 90), run(0, 10, "full", 50), run(0, 99, "eyelight", 30), run(0, 99, "full", 25),
            run(1, 99, "eyelight", 20), run(1, 99, "full", 20), run(1, 10, "eyelight", 80), run(1, 10, "full", 40),
            run(2, 10, "eyelight", 100), run(2, 10, "full", 60), run(2, 99, "eyelight", 25), run(2, 99, "full", 30)]
    rows = m.median_rows(runs, [10, 99])
    assert [(r["count"], r["shading"], r["pixels_per_s"], r["rounds"]) for r in rows] == [
        (10, "eyelight", 90, 3), (10, "full", 50, 3), (99, "eyelight", 25, 3), (99, "full", 25, 3)], rows
    assert rows[0]["raw_rays_per_s"] == 180 and rows[0]["spheres"] == 11
    assert m.growth_per_round(runs, "eyelight", 10, 99) == [3.0, 4.0, 4.0]
    assert m.growth_per_round(runs, "full", 10, 99) == [2.0, 2.0, 2.0]


def test_02_two_rounds_alternate_the_counts_and_write_the_figures(tmp_path):
    out = tmp_path / "not" / "made yet"
    r = subprocess.run([sys.executable, str(SCRIPT), "--scene", "spheres", "--counts", "1000,2000", "--seconds", "0.2",
                        "--rounds", "2", "--size", "64", "--out", str(out)],
                       capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    order = [(line.split()[1], line.split()[3]) for line in r.stdout.splitlines() if line.startswith("round")]
    assert order == [("1:", "eyelight"), ("1:", "full")] * 2 + [("2:", "eyelight"), ("2:", "full")] * 2, r.stdout
    counts = [int(line.split()[2]) for line in r.stdout.splitlines() if line.startswith("round")]
    assert counts == [1000, 1000, 2000, 2000, 2000, 2000, 1000, 1000], "ascending, then descending"
    assert "each round:" in r.stdout, r.stdout
    rows = json.loads((out / "spheres-scaling-64.json").read_text())
    assert [(row["count"], row["shading"], row["rounds"]) for row in rows] == [
        (1000, "eyelight", 2), (1000, "full", 2), (2000, "eyelight", 2), (2000, "full", 2)], rows
    assert all(row["pixels_per_s"] > 0 for row in rows)
    assert (out / "spheres-scaling-64.png").stat().st_size > 1000

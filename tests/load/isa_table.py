#!/usr/bin/env python3
"""docs/performance.md's CPU / ISA table: frameless eyelight against the raw Embree loops that
`frameless bench` runs around it and against Embree's own viewer, for each ISA, rounds
alternating the ISAs' order, medians. A measurement, not a test (figures are never asserted).

    tests/load/isa_table.py [--bin build/bin/frameless] [--rounds 3] [--isas avx2,sse4.2]
                            [--scene tests/load/bunny_close.json] [--mesh ../shared/data/...obj]

The viewer column needs Debian's embree-tools (`viewer`), which the project does not install:
`apt-get install embree-tools` for it; without it that column says so."""
import argparse
import json
import os
import pathlib
import re
import shutil
import statistics
import subprocess

ROOT = pathlib.Path(__file__).resolve().parents[2]


def bench(binary, scene, isa, seconds):
    env = {**os.environ, "FRAMELESS_ISA": isa}
    env.pop("FRAMELESS_MAX_ISA", None)
    out = subprocess.run([binary, "bench", scene, "--shading", "eyelight", "--threads", "2", "--seconds", str(seconds),
                          "--json"], capture_output=True, text=True, env=env, check=True).stdout
    return json.loads(out)


def viewer_pixels_per_s(mesh, camera, isa, size=512):
    if not shutil.which("viewer"):
        return None
    eye, look_at, fov = camera["eye"], camera["look_at"], camera.get("fov", 40)
    out = subprocess.run(["viewer", "-i", mesh, "--size", str(size), str(size), "--vp", *map(str, eye),
                          "--vi", *map(str, look_at), "--vu", "0", "1", "0", "--fov", str(fov), "--threads", "2",
                          "--rtcore", f"isa={isa}", "--benchmark", "10", "60"], capture_output=True, text=True).stdout
    m = re.search(r"BENCHMARK_RENDER_AVG ([0-9.]+)", out)
    return float(m.group(1)) * size * size if m else None


def main():
    a = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    a.add_argument("--bin", default=str(ROOT / "build" / "bin" / "frameless"))
    a.add_argument("--rounds", type=int, default=3)
    a.add_argument("--isas", default="avx2,sse4.2")
    a.add_argument("--seconds", type=float, default=2.0)
    a.add_argument("--scene", default=str(ROOT / "tests" / "load" / "bunny_close.json"))
    a.add_argument("--mesh", default=str(ROOT.parent / "shared" / "data" / "stanford_bunny" / "stanford-bunny.obj"))
    o = a.parse_args()
    camera = json.loads(pathlib.Path(o.scene).read_text())["camera"]
    isas = o.isas.split(",")
    rows = {isa: [] for isa in isas}
    machine = None
    for r in range(o.rounds):
        for isa in isas if r % 2 == 0 else isas[::-1]:
            j = bench(o.bin, o.scene, isa, o.seconds)
            machine = j["machine"]
            rows[isa].append({"px": j["pixels_per_s"], "packet": j["raw_primary_packet_rays_per_s"],
                              "packet_width": j["raw_primary_packet_width"], "single": j["raw_primary_rays_per_s"],
                              "width": j["machine"]["packet_width"], "viewer": viewer_pixels_per_s(o.mesh, camera, isa)})
            print(isa, json.dumps(rows[isa][-1]), flush=True)
    print(f"\n{machine['cpu']}, the CPU runs {', '.join(machine['cpu_isas'])}\n")
    print("| ISA | packet width | frameless M px/s | raw packet loop M rays/s (width) | raw single-ray loop | "
          "Embree's viewer M px/s | / packet loop | / single loop | / viewer |")
    print("|---|---|---|---|---|---|---|---|---|")
    for isa, xs in rows.items():
        med = lambda f: statistics.median(f(x) for x in xs)
        has_viewer = all(x["viewer"] for x in xs)
        viewer = f"{med(lambda x: x['viewer']) / 1e6:.1f}" if has_viewer else "(no `viewer`)"
        vs_viewer = f"{med(lambda x: x['px'] / x['viewer']):.2f}" if has_viewer else "-"
        print(f"| {isa} | {xs[0]['width']} | {med(lambda x: x['px']) / 1e6:.1f} | "
              f"{med(lambda x: x['packet']) / 1e6:.1f} ({xs[0]['packet_width']}) | {med(lambda x: x['single']) / 1e6:.1f} | "
              f"{viewer} | {med(lambda x: x['px'] / x['packet']):.2f} | {med(lambda x: x['px'] / x['single']):.2f} | {vs_viewer} |")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""A sphere scene's cost per pixel against its sphere count, the scaling figures of docs/scenes.md:
`frameless bench SCENE --sphere-count N` at 512x512 (or --size) on 2 threads, eyelight and full
shading, for N from a thousand to 35 million, beside the raw Embree loops on the same camera.
The scenes: the crack (scenes/full-scale/crack.json, the paper's Figure 15: particles on a
jittered lattice, each eight a 2x2x2 block) and the spheres (scenes/spheres.json: the seeded
sphere set of radii 0.004-0.012 strewn in a cube of 3, whose spheres overlap from a few million
on). Writes docs/SCENE-scaling.png and .json (at another size docs/SCENE-scaling-SIZE.*; --out DIR) and
prints a table and the growth of the time per pixel from the least count to the most. Bounded:
`--rounds` bench runs per count and shading (each loads the scene, runs the raw loops, renders
`--seconds`, with the raw loop before, between and after its four slices: pixels per raw ray is
the median slice's). This machine's speed drifts by 10-50% over minutes, and the small counts,
held in cache, move with it while the large ones, waiting on memory, do not: so with several
rounds the counts run in turn, ascending then descending (A B B A), each round gives its own
growth, and the table and plot take each count's median over the rounds.

    .venv/bin/python docs/make_scaling.py [--scene crack|spheres] [--seconds 4] [--counts 1000,...] [--size 512] [--rounds 1]"""
import argparse
import json
import pathlib
import statistics
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
FRAMELESS = ROOT / "build" / "bin" / "frameless"
SCENES = {"crack": ROOT / "scenes" / "full-scale" / "crack.json", "spheres": ROOT / "scenes" / "spheres.json"}
COUNTS = [1000, 10_000, 100_000, 1_000_000, 10_000_000, 35_000_000]


def bench(scene, count, shading, seconds, threads, size):
    out = subprocess.run([str(FRAMELESS), "bench", str(SCENES[scene]), "--sphere-count", str(count), "--shading", shading,
                          "--threads", str(threads), "--seconds", str(seconds), "--width", str(size),
                          "--height", str(size), "--json"],
                         check=True, capture_output=True, text=True, timeout=600)
    return json.loads(out.stdout.strip().splitlines()[-1])


def median_rows(runs, counts):
    """A row per count and shading: each figure the median of its rounds' (rounds counted)."""
    rows = []
    for count in counts:
        for shading in ("eyelight", "full"):
            mine = [r for r in runs if r["count"] == count and r["shading"] == shading]
            row = {k: mine[0][k] for k in ("count", "spheres", "shading")}
            for k in ("pixels_per_s", "raw_rays_per_s", "raw_packet_rays_per_s", "pixels_per_raw_ray", "fps"):
                row[k] = statistics.median(r[k] for r in mine)
            row["rounds"] = len(mine)
            rows.append(row)
    return rows


def growth_per_round(runs, shading, least, most):
    """Each round's growth of the time per pixel from the least count to the most."""
    rate = {(r["round"], r["count"]): r["pixels_per_s"] for r in runs if r["shading"] == shading}
    return [rate[(k, least)] / rate[(k, most)] for k in sorted({r["round"] for r in runs})]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", choices=sorted(SCENES), default="crack")
    parser.add_argument("--seconds", type=float, default=4)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--counts", default=",".join(map(str, COUNTS)))
    parser.add_argument("--size", type=int, default=512, help="image width and height")
    parser.add_argument("--rounds", type=int, choices=range(1, 11), default=1, metavar="1-10",
                        help="sweeps over the counts, alternating their order; the figures are the medians")
    parser.add_argument("--out", type=pathlib.Path, default=ROOT / "docs", help="where the .json and .png go")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)  # before the runs, so a path it cannot make fails at once
    stem = f"{args.scene}-scaling" if args.size == 512 else f"{args.scene}-scaling-{args.size}"
    counts = [int(c) for c in args.counts.split(",")]
    runs = []  # every bench run, in the order run
    for round_ in range(args.rounds):
        for count in (counts if round_ % 2 == 0 else counts[::-1]):
            for shading in ("eyelight", "full"):
                r = bench(args.scene, count, shading, args.seconds, args.threads, args.size)
                runs.append({"round": round_, "count": count, "spheres": r["primitives"], "shading": shading,
                             "pixels_per_s": r["pixels_per_s"], "raw_rays_per_s": r["raw_primary_rays_per_s"],
                             "raw_packet_rays_per_s": r["raw_primary_packet_rays_per_s"],
                             "pixels_per_raw_ray": r["pixels_per_raw_primary_ray"],
                             "fps": r["pixels_per_s"] / (r["width"] * r["height"])})
                print(f"round {round_ + 1}: {r['primitives']:>10} {shading:8} {r['pixels_per_s'] / 1e6:6.2f} M px/s "
                      f"({runs[-1]['fps']:5.1f} fps), raw {r['raw_primary_rays_per_s'] / 1e6:6.2f} M rays/s, "
                      f"{r['pixels_per_raw_primary_ray']:.2f} pixels per raw ray (median slice)", flush=True)
    rows = median_rows(runs, counts)
    for shading in ("eyelight", "full"):
        pts = [r for r in rows if r["shading"] == shading]
        each = growth_per_round(runs, shading, counts[0], counts[-1])
        print(f"{shading}: time per pixel grows {pts[0]['pixels_per_s'] / pts[-1]['pixels_per_s']:.2f}x from "
              f"{pts[0]['spheres']} to {pts[-1]['spheres']} spheres (medians)"
              + (f"; each round: {', '.join(f'{g:.2f}x' for g in each)}" if args.rounds > 1 else ""))
    (args.out / f"{stem}.json").write_text(json.dumps(rows, indent=1) + "\n")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.4, 3.8), dpi=100)
    for shading, style in (("eyelight", "o-"), ("full", "s-")):
        pts = [r for r in rows if r["shading"] == shading]
        ax.plot([r["spheres"] for r in pts], [1e9 / r["pixels_per_s"] for r in pts], style, label=f"frameless, {shading}")
    raw = [r for r in rows if r["shading"] == "eyelight"]
    ax.plot([r["spheres"] for r in raw], [1e9 / r["raw_rays_per_s"] for r in raw], "k--", label="raw rtcIntersect1 loop")
    ax.plot([r["spheres"] for r in raw], [1e9 / r["raw_packet_rays_per_s"] for r in raw], "k:",
            label="raw rtcIntersect8 loop")
    ax.set_xscale("log")
    ax.set_xlabel("spheres")
    ax.set_ylabel(f"ns per pixel ({args.threads} threads)")
    ax.set_title(f"{args.scene} scene, {args.size}x{args.size}: cost per pixel against size")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(args.out / f"{stem}.png")
    print(f"wrote {args.out / stem}.png and .json")


if __name__ == "__main__":
    sys.exit(main())

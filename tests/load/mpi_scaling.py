#!/usr/bin/env python3
"""The MPI job's render rate against one process on the same cores: `serve --threads N` and
`mpirun -n N serve --mpi --threads 1` (ranks x threads = N), each in frameless and sync mode,
interleaved over --repeats, with one frameless-load client orbiting at 60 Hz (so nothing
rests). Reports each run's render rate (every rank's, from /metrics), the delivered pixel rate
and latency, and for the job the front's intake and its bytes per pixel. A measurement, not a
test (make test does not run it): run it on a quiet machine. Loopback only; bounded runs.
    tests/load/mpi_scaling.py [--ranks 2] [--repeats 3] [--seconds 8] [--width 512 --height 512]"""
import argparse
import json
import os
import pathlib
import re
import signal
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tests"))
sys.path.insert(0, str(ROOT / "tests" / "cluster"))
from mpi_job import mpi_environment, mpirun_command  # noqa: E402

FRAMELESS = ROOT / "build" / "bin" / "frameless"
LOAD = ROOT / ".venv" / "bin" / "frameless-load"


def start(kind, mode, ranks, width, height):
    serve = ["serve", "--port", "0", "--bind", "127.0.0.1", "--mode", mode, "--width", str(width), "--height", str(height)]
    if kind == "process":
        command, env = [str(FRAMELESS), *serve, "--threads", str(ranks)], None
    else:
        command, env = [*mpirun_command(ranks), str(FRAMELESS), *serve, "--mpi", "--threads", "1"], mpi_environment()
    p = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True, env=env,
                         start_new_session=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        line = p.stdout.readline()
        if m := re.search(r"http://127\.0\.0\.1:(\d+)/", line):
            return p, int(m.group(1))
        if not line:
            break
    os.killpg(p.pid, signal.SIGKILL)
    raise RuntimeError(f"{kind} did not start")


def stop(p, kind):
    if kind == "process":
        p.send_signal(signal.SIGTERM)
    else:
        for pid in subprocess.run(["pgrep", "-P", str(p.pid)], capture_output=True, text=True).stdout.split():
            if b"OMPI_COMM_WORLD_RANK=0" in open(f"/proc/{pid}/environ", "rb").read().split(b"\0"):
                os.kill(int(pid), signal.SIGTERM)
    try:
        p.wait(timeout=30)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        p.wait()


def measure(kind, mode, args):
    p, port = start(kind, mode, args.ranks, args.width, args.height)
    try:
        with tempfile.TemporaryDirectory() as d:
            out = pathlib.Path(d) / "load.json"
            subprocess.run([str(LOAD), f"ws://127.0.0.1:{port}/ws", "--clients", "1", "--duration", str(args.seconds),
                            "--warmup", "2", "--motion", "orbit", "--json", str(out)], check=True,
                           capture_output=True, timeout=args.seconds + 120)
            result = json.loads(out.read_text())
    finally:
        stop(p, kind)
    s, t = result["server"], result["total"]
    return {"kind": kind, "mode": mode, "render_mpx_s": s["render_pixels_per_s"] / 1e6,
            "delivered_mpx_s": t["pixels_per_s"] / 1e6, "deltas_s": t["deltas_per_s"],
            "latency_p50_ms": t["latency_ms"]["p50"], "mpi_mb_s": s.get("mpi_bytes_per_s", 0) / 1e6,
            "mpi_bytes_per_pixel": s.get("mpi_bytes_per_received_pixel")}


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ranks", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seconds", type=float, default=8)
    parser.add_argument("--width", type=int, default=512)
    parser.add_argument("--height", type=int, default=512)
    parser.add_argument("--modes", default="frameless,sync")
    parser.add_argument("--json", help="write every run as JSON")
    args = parser.parse_args()
    if not (1 <= args.repeats <= 20 and 1 <= args.seconds <= 120 and 1 <= args.ranks <= 16):
        parser.error("--repeats 1-20, --seconds 1-120, --ranks 1-16")
    runs = []
    for _ in range(args.repeats):
        for mode in args.modes.split(","):
            for kind in ("process", "mpi"):
                runs.append(measure(kind, mode, args))
                r = runs[-1]
                print(f"{r['mode']:9} {r['kind']:7} render {r['render_mpx_s']:.2f} M px/s, delivered "
                      f"{r['delivered_mpx_s']:.2f}, {r['deltas_s']:.0f} deltas/s, latency p50 {r['latency_p50_ms']:.1f} ms"
                      + (f", front took in {r['mpi_mb_s']:.1f} MB/s ({r['mpi_bytes_per_pixel']:.1f} B/px)"
                         if r["kind"] == "mpi" and r["mpi_bytes_per_pixel"] else ""), flush=True)
    print(f"\nmedians ({args.ranks} ranks x 1 thread against 1 process x {args.ranks} threads, "
          f"{args.width}x{args.height}, {args.repeats} repeats):")
    for mode in args.modes.split(","):
        med = {k: statistics.median(r["render_mpx_s"] for r in runs if r["mode"] == mode and r["kind"] == k)
               for k in ("process", "mpi")}
        print(f"  {mode:9} process {med['process']:.2f} M px/s, mpi {med['mpi']:.2f}: ratio {med['mpi'] / med['process']:.2f}")
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(runs, indent=1))


if __name__ == "__main__":
    main()

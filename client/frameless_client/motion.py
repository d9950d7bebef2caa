"""frameless-motion: the picture while things move, as a client sees it.

The "gold standard" of Woolley et al. (Interruptible Rendering, 2003): a client displays at
60 Hz and sends the camera of a scripted path at each display tick; what it shows at tick k
(every delta received so far, applied and acknowledged on receipt) is compared with the ideal
image of that instant, a still render of tick k's camera at tick k's scene time. The ideal
frames of a path are rendered once, in one process (`frameless render --camera-path`).

Each run starts its own `frameless serve` on loopback, so runs do not share state; the runs of
the configurations (modes x settings variants) are interleaved A B B A ... over the repeats so
a noisy machine biases none. The report is JSON (per configuration: RMS mean/p50/p95 over the
moving ticks, the gold-matched lag, the settle time after the camera stops, deltas/s, MB/s, the
server's CPU) and a PNG strip of displayed over gold frames.

A variant with `client_warp=true` is a client that warps what it shows to the camera it sends
at each tick (warp.py; it asks the server for geometry): the deltas it received are replayed
after the run and each tick's frame is warped to that tick's camera, as a GPU would at display
time, so the warp's cost on this CPU does not slow the run itself. With `predict=true` besides,
the client sends the camera of each tick extrapolated along the path's motion so far by the
measured age of what it shows (camera_prediction.py), and still warps to the tick's own camera.
A warping client only records its deltas while it runs (applying them costs a GPU client nothing,
and here it would take CPU from the server); `apply_live=true` applies them as they come.
Keys `serve.NAME=VALUE` start that variant's server with `--NAME VALUE` (e.g.
`serve.chunk-size=64`, `serve.chunk-order=per-pass`)."""
from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import urllib.request
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import camera_prediction, protocol, warp
from .link import Link, LinkSpec
from .stream import Stream

TICK_HZ = 60.0
MAX_LAG_TICKS = 15  # the lag search looks this far back (250 ms)
SETTLED_RMS = 1.0


# --- paths ---

def _normalize(v):
    v = np.asarray(v, dtype=float)
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else v


def _rotate(v, axis, angle):
    axis = _normalize(axis)
    return v * math.cos(angle) + np.cross(axis, v) * math.sin(angle) + axis * np.dot(axis, v) * (1 - math.cos(angle))


@dataclass
class CameraPath:
    """A scripted motion: camera(u) for u in [0, 1] over `seconds`; `scene` None is the built-in
    scene; `moving_scene` when the scene's objects move (then the scene clock matters)."""
    name: str
    seconds: float
    scene: str | None = None
    moving_scene: bool = False
    kind: str = "orbit"
    degrees: float = 90.0
    base: dict = field(default_factory=dict)

    def camera(self, u: float) -> dict:
        eye, look_at, up = (np.array(self.base[k], dtype=float) for k in ("eye", "look_at", "up"))
        u = min(1.0, max(0.0, u))
        if self.kind == "orbit":  # the eye around the target, about the up axis
            eye = look_at + _rotate(eye - look_at, up, math.radians(self.degrees) * u)
        elif self.kind == "pan":  # the view turns about the eye: 0 -> +d/2 -> -d/2 -> 0
            phase = 4.0 * u
            s = phase if phase < 1 else 2 - phase if phase < 3 else phase - 4
            look_at = eye + _rotate(look_at - eye, up, math.radians(self.degrees / 2) * s)
        return {"eye": eye.tolist(), "look_at": look_at.tolist(), "up": up.tolist(), "fov": self.base["fov"]}


DEFAULT_CAMERA = {"eye": [0.0, 1.6, 6.2], "look_at": [0.0, 0.8, 0.0], "up": [0, 1, 0], "fov": 40}
BOUNCING_CAMERA = {"eye": [0.0, 2.4, 9.0], "look_at": [0.0, 1.2, 0.0], "up": [0, 1, 0], "fov": 40}


def make_paths(seconds: float, scenes: Path) -> dict[str, CameraPath]:
    return {
        "orbit": CameraPath("orbit", seconds, kind="orbit", degrees=90.0 * seconds / 3.0, base=DEFAULT_CAMERA),
        # 60 degrees a second, across the objects and back
        "pan": CameraPath("pan", seconds, kind="pan", degrees=60.0 * seconds / 2.0, base=DEFAULT_CAMERA),
        "objects": CameraPath("objects", seconds, scene=str(scenes / "bouncing.json"), moving_scene=True,
                              kind="still", base=BOUNCING_CAMERA),
        # a still camera over a still scene: what the service does once nothing moves
        "rest": CameraPath("rest", seconds, kind="still", base=DEFAULT_CAMERA),
    }


# --- the measures ---

def rms(a: np.ndarray, b: np.ndarray) -> float:
    """Root mean square difference over every 8-bit value of two RGB8 images."""
    d = a.astype(np.float32) - b.astype(np.float32)
    return float(np.sqrt(np.mean(d * d)))


def best_lag(displayed: np.ndarray, gold: np.ndarray, k: int, max_lag: int = MAX_LAG_TICKS) -> int:
    """The lag L (ticks) whose ideal frame gold[k - L] matches displayed best."""
    errors = [rms(displayed, gold[k - lag]) for lag in range(0, min(max_lag, k) + 1)]
    return int(np.argmin(errors))


def settle_ticks(errors_after_stop: list[float], threshold: float = SETTLED_RMS) -> int | None:
    """Ticks from the camera's stop until the error first falls below threshold (None: never)."""
    for i, e in enumerate(errors_after_stop):
        if e < threshold:
            return i
    return None


def summary(values):
    if not values:
        return {"mean": None, "p50": None, "p95": None}
    v = np.asarray(values, dtype=float)
    return {"mean": round(float(v.mean()), 3), "p50": round(float(np.percentile(v, 50)), 3),
            "p95": round(float(np.percentile(v, 95)), 3)}


# --- the server and the gold frames ---

def find_server(explicit: str | None) -> str:
    for candidate in (explicit, os.environ.get("FRAMELESS_BIN"), "build/bin/frameless", shutil.which("frameless")):
        if candidate and Path(candidate).is_file():
            return str(Path(candidate).resolve())
    raise SystemExit("frameless-motion: cannot find the server binary: pass --server or set FRAMELESS_BIN")


def process_cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class Server:
    def __init__(self, binary, mode, width, height, threads, scene, serve_options=()):
        args = [binary, "serve", "--port", "0", "--bind", "127.0.0.1", "--mode", mode, "--width", str(width),
                "--height", str(height), "--threads", str(threads), *serve_options]
        if scene:
            args.append(scene)
        # Its log goes to a file: a pipe nobody reads could fill and stall the server.
        self.log = tempfile.TemporaryFile(mode="w+")
        self.process = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=self.log, text=True)
        line = self.process.stdout.readline()
        match = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
        if not match:
            self.process.kill()
            self.process.wait()
            self.log.seek(0)
            raise RuntimeError(f"the server did not start: {line!r} {self.log.read()}")
        self.port = int(match.group(1))
        self.ws = f"ws://127.0.0.1:{self.port}/ws"

    def cpu_seconds(self) -> float:
        return process_cpu_seconds(self.process.pid)

    def metric(self, name: str) -> float:
        with urllib.request.urlopen(f"http://127.0.0.1:{self.port}/metrics", timeout=10) as r:
            for line in r.read().decode().splitlines():
                if line.startswith(name + " "):
                    return float(line.split()[1])
        return 0.0

    def stop(self):
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=15)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self.log.close()


def tick_cameras(path: CameraPath, moving_ticks: int, hold_ticks: int, scene_start: float):
    """The camera and scene time of every tick: the path over moving_ticks, then held."""
    cameras = []
    for k in range(moving_ticks + hold_ticks + 1):
        camera = path.camera(k / moving_ticks)
        camera["time"] = round(scene_start + k / TICK_HZ, 6) if path.moving_scene else 0.0
        cameras.append(camera)
    return cameras


def render_gold(binary, path: CameraPath, cameras, width, height, threads, folder: Path) -> np.ndarray:
    folder.mkdir(parents=True, exist_ok=True)
    camera_file = folder / f"{path.name}-cameras.json"
    gold_file = folder / f"{path.name}-{width}x{height}-gold.rgb"
    # Ticks of one camera and scene time (a still camera, the hold after a path) render once.
    keys = [json.dumps(c, sort_keys=True) for c in cameras]
    unique = list(dict.fromkeys(keys))
    camera_file.write_text(json.dumps({"cameras": [json.loads(k) for k in unique]}))
    args = [binary, "render", "--camera-path", str(camera_file), "-o", str(gold_file), "--width", str(width),
            "--height", str(height), "--spp", "1", "--threads", str(threads)]
    if path.scene:
        args.append(path.scene)
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL)
    frames = np.fromfile(gold_file, dtype=np.uint8).reshape(len(unique), height, width, 3)
    index = {k: i for i, k in enumerate(unique)}
    return frames[[index[k] for k in keys]]


# --- one run ---

@dataclass
class RunResult:
    errors: list          # RMS of every moving tick
    lags_ms: list         # gold-matched lag of every moving tick
    settle_s: float | None
    deltas_per_s: float
    mb_per_s: float
    render_cpu_cores: float
    render_mpixels_per_s: float
    client_cpu_cores: float  # this benchmark's own CPU while moving (it shares the machine)
    late_ticks: int       # display ticks the client itself ran late for (> 4 ms)
    rest: dict | None
    strip: list           # (tick, displayed) kept for the picture


def serve_options(variant: dict) -> list:
    """A variant's `serve.NAME=VALUE` keys as `serve --NAME VALUE` options (what the server is
    started with, e.g. serve.chunk-size=64); the other keys are client settings."""
    out = []
    for k, v in variant.items():
        if k.startswith("serve."):
            out += [f"--{k[6:]}"] if v is True else [] if v is False else [f"--{k[6:]}", str(v)]  # true: a flag
    return out


async def run_once(binary, path: CameraPath, mode, variant, args, gold, scene_start, strip_ticks) -> RunResult:
    server = Server(binary, mode, args.width, args.height, args.threads, path.scene, serve_options(variant))
    try:
        return await _drive(server, path, variant, args, gold, scene_start, strip_ticks)
    finally:
        server.stop()


def tick_camera(path: CameraPath, k: int, moving: int) -> dict:
    """The camera the client sends (and, warping, shows) at tick k."""
    return path.camera(min(k, moving) / moving) if path.kind != "still" else path.camera(0.0)


def replay_warped(recorded: list, ticks: list, path: CameraPath, moving: int, width: int, height: int) -> list:
    """What a warping client shows at each tick: the deltas received before it, warped to its
    camera. ticks[k] is how many deltas had arrived at tick k."""
    framebuffer = protocol.Framebuffer(width, height)
    shown, applied = [], 0
    for k, count in enumerate(ticks):
        for data in recorded[applied:count]:
            framebuffer.apply(protocol.decode_delta(data))
        applied = count
        shown.append(warp.warp(framebuffer.pixels, framebuffer.points, tick_camera(path, k, moving)))
    return shown


@contextlib.asynccontextmanager
async def through_link(spec, server):
    """The server's WebSocket URL, or an emulated link's in front of it (--link)."""
    if not spec:
        yield server.ws
        return
    link = await Link(spec, "127.0.0.1", server.port).start()
    try:
        yield f"ws://127.0.0.1:{link.port}/ws"
    finally:
        await link.stop()


async def _drive(server, path, variant, args, gold, scene_start, strip_ticks) -> RunResult:
    moving = gold.shape[0] - 1 - args.hold_ticks
    variant = {k: v for k, v in variant.items() if not k.startswith("serve.")}
    client_warp = bool(variant.pop("client_warp", False))
    # A client that predicts its camera (only a warping one should).
    predictor = camera_prediction.CameraPredictor() if variant.pop("predict", False) else None
    # A warping client that applies its deltas as they come (on this machine's CPU) instead.
    apply_live = bool(variant.pop("apply_live", False))
    sent = tick_camera(path, 0, moving)
    if client_warp:
        variant["geometry"] = True
    async with through_link(args.link, server) as url, Stream(url, encoding=args.encoding,
                                                            client="frameless-motion/1") as stream:
        hello_at = time.monotonic()
        scene_time_at_hello = float(stream.hello.get("scene_time", 0.0))
        if client_warp:
            stream.recorded = []
            # The deltas are applied in the replay (their points rebuilt there): a GPU client would
            # not spend this CPU, and here it would be taken from the server's render threads. (At
            # rest the run waits on the picture itself.)
            stream.apply_deltas = apply_live or path.name == "rest"
            stream.keep_points = stream.framebuffer.keep_points = False
        receiver = asyncio.ensure_future(stream.receive())
        if variant:
            await stream.send_settings(**variant)
        first = path.camera(0.0)
        await stream.send_camera(first["eye"], first["look_at"], first["up"], first["fov"])
        # Warm up at the first camera: its pixels arrived, then a moment to converge.
        deadline = time.monotonic() + 30
        while stream.reflected_seq < stream.camera_seq and time.monotonic() < deadline:
            await asyncio.sleep(0.01)
        await asyncio.sleep(args.warmup)
        if path.name == "rest":  # measure once the picture converged and all of it arrived
            while ((server.metric("frameless_render_threads_resting") < args.threads
                    or not np.array_equal(stream.framebuffer.pixels, gold[0])) and time.monotonic() < deadline):
                await asyncio.sleep(0.01)
        start = time.monotonic()
        if path.moving_scene:  # start when the scene clock reads scene_start, as the gold frames do
            start = hello_at + (scene_start - scene_time_at_hello)
            if start < time.monotonic():
                raise RuntimeError(f"the scene clock passed {scene_start} s before the warm-up ended")
        while time.monotonic() < start:
            await asyncio.sleep(min(0.01, start - time.monotonic()))
        cpu0, pixels0 = server.cpu_seconds(), server.metric("frameless_pixels_updated_total")
        client_cpu0 = time.process_time()
        deltas0, bytes0 = stream.stats.deltas, stream.stats.bytes
        displayed, late, ticks = [], 0, []
        moving_end = None
        for k in range(gold.shape[0]):
            due = start + k / TICK_HZ
            while (now := time.monotonic()) < due:
                await asyncio.sleep(due - now)
            late += (time.monotonic() - due) > 0.004
            if client_warp:
                ticks.append(len(stream.recorded))
            else:
                displayed.append(stream.framebuffer.pixels.copy())  # what the display shows at tick k
            if k == moving:
                moving_end = (time.monotonic(), server.cpu_seconds(), server.metric("frameless_pixels_updated_total"),
                              stream.stats.deltas, stream.stats.bytes, time.process_time())
            if predictor is not None and path.kind != "still" and k <= moving + 1:
                # The camera of this tick moved on by the age of what is shown (camera_prediction.py);
                # one tick after the stop the motion is gone and the real camera goes out.
                predictor.observe(k / TICK_HZ, tick_camera(path, k, moving))
                c = predictor.predict(camera_prediction.sample_age_s(stream.stats.latencies_ms,
                                                                     stream.stats.oldest_ages_ms))
                if k > 0 and c != sent:
                    await stream.send_camera(c["eye"], c["look_at"], c["up"], c["fov"])
                    sent = c
            elif 0 < k <= moving and path.kind != "still":
                c = tick_camera(path, k, moving)
                await stream.send_camera(c["eye"], c["look_at"], c["up"], c["fov"])
        t1, cpu1, pixels1, deltas1, bytes1, client_cpu1 = moving_end
        seconds = t1 - start
        rest = None
        if path.name == "rest":
            rest = {"cpu_cores": round(float((server.cpu_seconds() - cpu0) / (time.monotonic() - start)), 4),
                    "deltas": stream.stats.deltas - deltas0,
                    "seconds": round(time.monotonic() - start, 3)}
        receiver.cancel()
        try:
            await receiver
        except BaseException:
            pass
    if client_warp:
        displayed = replay_warped(stream.recorded, ticks, path, moving, args.width, args.height)
    errors = [rms(displayed[k], gold[k]) for k in range(1, moving + 1)]
    lags = [best_lag(displayed[k], gold, k) * 1000.0 / TICK_HZ for k in range(1, moving + 1)]
    after = [rms(displayed[k], gold[moving]) for k in range(moving, gold.shape[0])]
    settled = settle_ticks(after) if path.kind != "still" else None
    return RunResult(
        errors=errors, lags_ms=lags, settle_s=None if settled is None else settled / TICK_HZ,
        deltas_per_s=(deltas1 - deltas0) / seconds, mb_per_s=(bytes1 - bytes0) / seconds / 1e6,
        render_cpu_cores=(cpu1 - cpu0) / seconds, render_mpixels_per_s=(pixels1 - pixels0) / seconds / 1e6,
        client_cpu_cores=(client_cpu1 - client_cpu0) / seconds,
        late_ticks=late, rest=rest, strip=[(k, displayed[k]) for k in strip_ticks if k < len(displayed)])


# --- the whole benchmark ---

def parse_variant(text: str) -> tuple[str, dict]:
    """NAME:key=value,key=value (settings message members), e.g. alpha05:alpha=0.5."""
    name, _, members = text.partition(":")
    settings = {}
    for item in filter(None, members.split(",")):
        key, _, value = item.partition("=")
        try:
            settings[key] = json.loads(value)
        except json.JSONDecodeError:
            if not key.startswith("serve."):
                raise
            settings[key] = value  # a serve option's word, e.g. serve.chunk-order=per-pass
    return name, settings


def configurations(args):
    variants = [("", {})] + [parse_variant(v) for v in args.variant]
    skipped = set(filter(None, (args.skip or "").split(",")))
    return [(mode, name, settings) for mode in args.modes.split(",") for name, settings in variants
            if config_name(mode, name) not in skipped]


def config_name(mode, variant):
    return f"{mode}{'+' + variant if variant else ''}"


def write_strip(path: Path, rows: list[tuple[str, list]], gold: np.ndarray):
    """One row per configuration: each kept tick's displayed frame above its gold frame."""
    from PIL import Image, ImageDraw
    if not rows or not rows[0][1]:
        return
    h, w = gold.shape[1:3]
    label = 14
    cols = len(rows[0][1])
    image = Image.new("RGB", (cols * (w + 4), len(rows) * (2 * h + label + 6)), (24, 24, 24))
    draw = ImageDraw.Draw(image)
    for r, (name, frames) in enumerate(rows):
        y = r * (2 * h + label + 6)
        draw.text((4, y + 1), f"{name}: displayed (top) and gold (bottom)", fill=(230, 230, 230))
        for c, (k, displayed) in enumerate(frames):
            x = c * (w + 4)
            image.paste(Image.fromarray(displayed), (x, y + label))
            image.paste(Image.fromarray(gold[k]), (x, y + label + h + 2))
            draw.text((x + 3, y + label + 2), f"t={k / TICK_HZ:.2f}s rms={rms(displayed, gold[k]):.1f}",
                      fill=(255, 255, 0))
    image.save(path)


def aggregate(results: list[RunResult]) -> dict:
    errors = [e for r in results for e in r.errors]
    out = {"runs": len(results), "rms": summary(errors),
           "rms_p50_per_run": [round(float(np.percentile(r.errors, 50)), 3) for r in results],
           "lag_ms": summary([v for r in results for v in r.lags_ms])}
    settles = [r.settle_s for r in results]
    out["settle_s"] = None if any(s is None for s in settles) else round(float(np.median(settles)), 3)
    out["settle_s_per_run"] = settles
    for key in ("deltas_per_s", "mb_per_s", "render_cpu_cores", "render_mpixels_per_s", "client_cpu_cores"):
        out[key] = round(float(np.median([getattr(r, key) for r in results])), 3)
    out["late_ticks"] = sum(r.late_ticks for r in results)
    rests = [r.rest for r in results if r.rest]
    if rests:
        out["rest"] = {"cpu_cores": round(float(np.median([r["cpu_cores"] for r in rests])), 4),
                       "deltas": [r["deltas"] for r in rests], "seconds": rests[0]["seconds"]}
    return out


async def benchmark(args) -> dict:
    binary = find_server(args.server)
    scenes = Path(args.scenes) if args.scenes else Path(binary).resolve().parents[2] / "scenes"
    paths = make_paths(args.seconds, scenes)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    moving_ticks = max(2, int(round(args.seconds * TICK_HZ)))
    args.hold_ticks = max(0, int(round(args.hold * TICK_HZ)))
    configs = configurations(args)
    report = {"width": args.width, "height": args.height, "threads": args.threads, "tick_hz": TICK_HZ,
              "link": args.link.as_json() if args.link else None, "encoding": args.encoding,
              "seconds": args.seconds, "hold": args.hold, "repeats": args.repeats, "paths": {}}
    for name in args.paths.split(","):
        if name not in paths:
            raise SystemExit(f"frameless-motion: no path {name!r} (choose from {', '.join(paths)})")
        path = paths[name]
        scene_start = math.ceil(args.warmup + 2.0) if path.moving_scene else 0.0
        cameras = tick_cameras(path, moving_ticks, args.hold_ticks, scene_start)
        gold = render_gold(binary, path, cameras, args.width, args.height, args.threads, out / "gold")
        strip_ticks = sorted({int(round(moving_ticks * f)) for f in (0.25, 0.5, 0.75, 1.0)})
        results = {config_name(m, v): [] for m, v, _ in configs}
        strips = {}
        for repeat in range(args.repeats):
            order = configs if repeat % 2 == 0 else list(reversed(configs))
            for mode, variant, settings in order:
                key = config_name(mode, variant)
                r = await run_once(binary, path, mode, settings, args, gold, scene_start, strip_ticks)
                results[key].append(r)
                strips.setdefault(key, r.strip)
                print(f"  {name:8} {key:24} run {repeat + 1}: rms p50 {np.percentile(r.errors, 50):6.2f}  "
                      f"lag p50 {np.percentile(r.lags_ms, 50):5.0f} ms  settle {r.settle_s}", file=sys.stderr)
        figures = {key: aggregate(rs) for key, rs in results.items()}
        entry = {"configurations": figures}
        if "frameless" in figures and "sync" in figures and figures["sync"]["rms"]["p50"]:
            entry["ratio_frameless_to_sync_p50"] = round(figures["frameless"]["rms"]["p50"] /
                                                         figures["sync"]["rms"]["p50"], 3)
        strip_file = out / f"{name}-strip.png"
        write_strip(strip_file, list(strips.items()), gold)
        entry["strip"] = str(strip_file)
        report["paths"][name] = entry
    return report


def print_report(report):
    print(f"{'path':8} {'configuration':24} {'rms mean':>9} {'p50':>7} {'p95':>7} {'lag p50 ms':>10} "
          f"{'settle s':>9} {'deltas/s':>9} {'MB/s':>7} {'CPU cores':>9}")
    for name, entry in report["paths"].items():
        for key, f in entry["configurations"].items():
            settle = "-" if f["settle_s"] is None else f"{f['settle_s']:.2f}"
            print(f"{name:8} {key:24} {f['rms']['mean']:9.2f} {f['rms']['p50']:7.2f} {f['rms']['p95']:7.2f} "
                  f"{f['lag_ms']['p50']:10.0f} {settle:>9} {f['deltas_per_s']:9.1f} {f['mb_per_s']:7.2f} "
                  f"{f['render_cpu_cores']:9.2f}")
            if "rest" in f:
                print(f"{'':8} {'':24} at rest: {f['rest']['cpu_cores']:.3f} cores, deltas {f['rest']['deltas']}")
        if "ratio_frameless_to_sync_p50" in entry:
            print(f"{name:8} frameless / sync rms p50 = {entry['ratio_frameless_to_sync_p50']:.3f}")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="frameless-motion", description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.ArgumentDefaultsHelpFormatter)
    p.add_argument("--server", help="the frameless binary (default: $FRAMELESS_BIN, build/bin/frameless, PATH)")
    p.add_argument("--scenes", help="the scenes folder (default: beside the binary's build folder)")
    p.add_argument("--paths", default="orbit,pan,objects,rest", help="comma-separated: orbit, pan, objects, rest")
    p.add_argument("--modes", default="frameless,sync", help="comma-separated render modes")
    p.add_argument("--variant", action="append", default=[],
                   help="another configuration of each mode, NAME:key=value,... (settings members), repeatable")
    p.add_argument("--skip", metavar="CONFIGS",
                   help="comma-separated configurations not to run, as the table names them (e.g. frameless,sync+warp)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--width", type=int, default=320)
    p.add_argument("--height", type=int, default=240)
    p.add_argument("--threads", type=int, default=2, help="render threads of the server")
    p.add_argument("--seconds", type=float, default=3.0, help="length of the moving part of each path")
    p.add_argument("--hold", type=float, default=1.5, help="seconds displayed after the camera stops")
    p.add_argument("--warmup", type=float, default=1.0, help="seconds at the first camera before the path")
    p.add_argument("--out", default="motion-results", help="folder for the JSON, the gold frames and the strips")
    p.add_argument("--link", metavar="DOWN/UP/RTT", help="the client through an emulated link, e.g. 20/5/50 "
                   "(Mbit/s down, up, ms round trip; frameless_client/link.py)")
    p.add_argument("--encoding", default="raw", choices=list(protocol.ENCODING_IDS),
                   help="the client's delta encoding (over a link, zstd is what the viewers use)")
    args = p.parse_args(argv)
    if args.link:
        try:
            args.link = LinkSpec.parse(args.link)
        except ValueError as e:
            p.error(str(e))
    if args.repeats < 1 or args.seconds <= 0 or args.hold < 0 or args.width < 16 or args.height < 16:
        p.error("repeats >= 1, seconds > 0, hold >= 0, width and height >= 16")
    report = asyncio.run(benchmark(args))
    (Path(args.out) / "motion.json").write_text(json.dumps(report, indent=1))
    print_report(report)
    print(f"wrote {Path(args.out) / 'motion.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

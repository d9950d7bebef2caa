"""frameless-load: N concurrent viewers against one server, each acknowledging what it decodes
and, with --motion orbit, sending cameras at a display rate. Reports per client and in total
deltas/s, pixel updates/s, bytes/s, the interval between deltas and camera-to-pixel latency.
Bounded: it stops by itself after --duration seconds and talks only to the URL it was given
(a loopback one unless --allow-remote)."""
from __future__ import annotations

import argparse
import asyncio
import collections
import json
import math
import os
import re
import sys
import time
import urllib.parse

import numpy as np

from . import protocol
from .link import Link, LinkSpec
from .stream import Stream, StreamStats, encoding_text, is_loopback, percentile, websocket_url


async def run_client(index, args, start, results):
    session = "load" if args.session_mode == "shared" else f"load-{os.getpid()}-{index}"
    record = {"client": index, "session": session, "connected": False, "stats": StreamStats()}
    results.append(record)
    try:
        async with Stream(args.client_url, session, args.encoding, client=f"frameless-load/1 #{index}",
                          token=args.token) as stream:
            record["connected"] = True
            record["stats"] = stream.stats
            if args.geometry and not args.apply:
                # A warping viewer rebuilds each pixel's point on its GPU; rebuilt here in numpy
                # it would cost this machine's CPU (taken from the server's render threads) and
                # its acks would pace the server as a slow client's. So each delta is counted from
                # its header and tile list, as the motion benchmark's warping client records them.
                stream.recorded = collections.deque(maxlen=1)
                stream.apply_deltas = False
            if args.exact is not None:
                # Each delta after the camera went home is kept with when it came, acked on
                # receipt as the others are; after the run they are applied in turn and the
                # first whose picture is the reference's timed (applied here, their acks would
                # pace the server as a slow client's).
                stream.recorded = collections.deque(maxlen=1)
                stream.apply_deltas = False
                record["after_home"] = []
                stream.on_framebuffer = lambda: ("home_sent" in record and record["after_home"].append(
                    (time.monotonic(), stream.recorded[-1])))
            # The server's view of this client's link, from its stats messages (once a second).
            stream.on_text = lambda m: (record.update(link=m.get("link"))
                                        if m.get("type") == "stats" and "end" not in record else None)
            settings = {}
            if args.geometry:  # as the viewers do: they warp, so the server need not reproject
                settings.update(geometry=True, reproject=False)
            if args.lossy_while_moving:
                settings.update(lossy_while_moving=True)
            if args.size:
                settings.update(width=args.size[0], height=args.size[1])
            if settings:
                await stream.send_settings(**settings)
            until = start + args.warmup + args.duration
            tasks = [asyncio.create_task(stream.receive(until=until + args.settle)),
                     asyncio.create_task(start_measuring(stream, record, start + args.warmup))]
            tasks.append(asyncio.create_task(stop_measuring(stream, record, until)))
            if args.motion == "orbit":
                tasks.append(asyncio.create_task(orbit(stream, index, args, until, record)))
            done, pending = await asyncio.wait(tasks, return_when=asyncio.FIRST_EXCEPTION)
            for t in pending:
                t.cancel()
            for t in done:
                if t.exception():
                    raise t.exception()
            if args.settle:
                # Settle: from the last camera to the last delta, if the stream fell quiet
                # for a second before the end (else it had not settled).
                last = stream.stats.timeline[-1][0] + stream.stats.started if stream.stats.timeline else None
                stopped = until
                quiet = last is not None and time.monotonic() - last >= 1.0
                record["settle_s"] = (max(0.0, last - stopped) if quiet else None)
            if args.exact is not None:
                record["exact_s"] = time_to_exact(record, args.exact)
                del record["after_home"]
    except Exception as e:  # a failure is a figure, not a crash of the whole run
        s = record["stats"]
        s.error = f"{type(e).__name__}: {e}"
        code = getattr(getattr(e, "rcvd", None), "code", None)
        if code:
            s.close_code = code


def time_to_exact(record, reference):
    """--exact: the deltas that came after the camera went home, applied in turn to an empty
    picture (the home camera changes every tile, so each comes again); the seconds from that
    camera to the first delta after which the picture is the reference's, pixel for pixel, or
    None if it never was."""
    height, width = reference.shape[:2]
    picture = protocol.Framebuffer(width, height, keep_points=False)
    for received, data in record.get("after_home", []):
        delta = protocol.decode_delta(data, geometry=False)
        if (delta.width, delta.height) != (width, height):
            continue  # a delta of the size before the settings came
        picture.apply(delta)
        if np.array_equal(picture.pixels, reference):
            return received - record["home_sent"]
    return None


async def start_measuring(stream, record, at):
    """At the end of the warm-up, the figures start over: connecting and the first whole images
    are not what a steady stream looks like."""
    await asyncio.sleep(max(0.0, at - time.monotonic()))
    s = stream.stats
    record["base"] = (s.deltas, s.pixels, s.bytes)
    s.intervals_ms.clear()
    s.latencies_ms.clear()
    s.oldest_ages_ms.clear()


async def stop_measuring(stream, record, at):
    """At the end of the motion the figures stop: what follows is the settle."""
    await asyncio.sleep(max(0.0, at - time.monotonic()))
    s = stream.stats
    record["end"] = StreamStats(deltas=s.deltas, pixels=s.pixels, bytes=s.bytes, intervals_ms=list(s.intervals_ms),
                                latencies_ms=list(s.latencies_ms), oldest_ages_ms=list(s.oldest_ages_ms))


async def orbit(stream, index, args, until, record):
    c = stream.hello["camera"]
    eye, look_at = c["eye"], c["look_at"]
    radius = math.hypot(eye[0] - look_at[0], eye[2] - look_at[2])
    phase = 2 * math.pi * index / max(1, args.clients)
    frame = 1.0 / args.rate
    t0 = time.monotonic()
    while time.monotonic() < until:
        a = phase + args.orbit_speed * (time.monotonic() - t0)
        await stream.send_camera([look_at[0] + radius * math.sin(a), eye[1], look_at[2] + radius * math.cos(a)],
                                 look_at, c["up"], c["fov"])
        await asyncio.sleep(frame)
    if args.exact is not None:
        # Home: the scene's own camera, which the reference was rendered from, and stand.
        record["home_sent"] = time.monotonic()
        await stream.send_camera(eye, look_at, c["up"], c["fov"])


def summarize(stats: StreamStats, seconds, base=(0, 0, 0)):
    """The figures of the measured window: counts since `base` (deltas, pixels, bytes at its start)."""
    return {
        "deltas_per_s": (stats.deltas - base[0]) / seconds,
        "pixels_per_s": (stats.pixels - base[1]) / seconds,
        "bytes_per_s": (stats.bytes - base[2]) / seconds,
        "interval_ms": {"p50": percentile(stats.intervals_ms, 0.5), "p95": percentile(stats.intervals_ms, 0.95)},
        "latency_ms": {q: percentile(stats.latencies_ms, v) for q, v in (("p50", 0.5), ("p95", 0.95), ("p99", 0.99))},
        "latency_samples": len(stats.latencies_ms),
        # the age of the oldest camera among each delta's pixels: how stale the stalest pixel is
        "oldest_camera_age_ms": {q: percentile(stats.oldest_ages_ms, v) for q, v in (("p50", 0.5), ("p95", 0.95))},
    }


def report(results, args, seconds):
    clients = []
    for r in results:
        s = r.get("end") or r["stats"]
        clients.append({"client": r["client"], "session": r["session"], "connected": r["connected"],
                        "close_code": r["stats"].close_code, "error": r["stats"].error,
                        **summarize(s, seconds, r.get("base", (s.deltas, s.pixels, s.bytes))),
                        "settle_s": r.get("settle_s"), "exact_s": r.get("exact_s"), "link": r.get("link")})
    merged = StreamStats()
    for r in results:
        s = r.get("end") or r["stats"]
        base = r.get("base", (s.deltas, s.pixels, s.bytes))  # none: it never got past the warm-up
        merged.deltas += s.deltas - base[0]
        merged.pixels += s.pixels - base[1]
        merged.bytes += s.bytes - base[2]
        merged.intervals_ms += s.intervals_ms
        merged.latencies_ms += s.latencies_ms
        merged.oldest_ages_ms += s.oldest_ages_ms
    total = summarize(merged, seconds)
    total["clients"] = len(results)
    total["connection_failures"] = sum(1 for r in results if not r["connected"] or r["stats"].error)
    total["close_codes"] = sorted({r["stats"].close_code for r in results if r["stats"].close_code})
    if args.settle:
        settles = [c["settle_s"] for c in clients]
        # None: some client had not settled within --settle
        total["settle_s"] = None if None in settles or not settles else max(settles)
    if args.exact is not None:
        exacts = [c["exact_s"] for c in clients]
        # None: some client's picture was not the reference's within --settle
        total["exact_s"] = None if None in exacts or not exacts else max(exacts)
    config = {"url": args.url, "clients": args.clients, "duration_s": args.duration, "warmup_s": args.warmup,
              "session_mode": args.session_mode, "motion": args.motion, "encoding": args.encoding,
              "geometry": args.geometry, "lossy_while_moving": args.lossy_while_moving,
              "applied_on_this_cpu": not args.geometry or args.apply,
              "size": list(args.size) if args.size else None,
              "settle_window_s": args.settle, "exact_reference": args.exact_path, "measured_s": seconds}
    return {"config": config, "total": total, "clients": clients}


def fmt(v, digits=1):
    return "-" if v is None else f"{v:.{digits}f}"


COLUMNS = [  # (header, width, value of a row)
    ("client", 7, lambda r: str(r["client"])),
    ("deltas/s", 9, lambda r: f"{r['deltas_per_s']:.1f}"),
    ("Mpx/s", 7, lambda r: f"{r['pixels_per_s'] / 1e6:.2f}"),
    ("MB/s", 7, lambda r: f"{r['bytes_per_s'] / 1e6:.2f}"),
    ("Mbit/s", 7, lambda r: f"{r['bytes_per_s'] * 8 / 1e6:.1f}"),
    ("int p50 ms", 10, lambda r: fmt(r["interval_ms"]["p50"])),
    ("int p95 ms", 10, lambda r: fmt(r["interval_ms"]["p95"])),
    ("lat p50 ms", 10, lambda r: fmt(r["latency_ms"]["p50"])),
    ("lat p95 ms", 10, lambda r: fmt(r["latency_ms"]["p95"])),
    ("lat p99 ms", 10, lambda r: fmt(r["latency_ms"]["p99"])),
    ("old p50 ms", 10, lambda r: fmt(r["oldest_camera_age_ms"]["p50"])),
    ("old p95 ms", 10, lambda r: fmt(r["oldest_camera_age_ms"]["p95"])),
    ("settle s", 8, lambda r: fmt(r.get("settle_s"), 2)),
    ("exact s", 7, lambda r: fmt(r.get("exact_s"), 2)),
    # what the server estimated of the client's link (its last stats message while moving)
    ("est Mbit/s", 10, lambda r: fmt(link_figure(r, "rate_mbit_per_s"))),
    ("est RTT ms", 10, lambda r: fmt(link_figure(r, "min_rtt_ms"))),
    ("window kB", 9, lambda r: fmt(link_figure(r, "window_bytes", 1e-3))),
    # what the stream chose for the newest delta (the server's stats)
    ("encoding", 9, lambda r: encoding_text((r.get("link") or {}).get("encoding"), r.get("link") or {})),
]


def link_figure(row, key, scale=1.0):
    """A figure of the server's estimate of a client's link (None for the total row, or none yet)."""
    value = (row.get("link") or {}).get(key)
    return None if value is None else value * scale


def status(row, result):
    if row["client"] == "total":
        failed = result["total"]["connection_failures"]
        return "ok" if not failed else f"failed ({failed} of {result['total']['clients']} clients)"
    return "ok" if row["connected"] and not row["error"] else (row["error"] or "not connected")


def rows(result):
    return result["clients"] + [{"client": "total", **result["total"], "error": None, "connected": True,
                                 "close_code": None}]


def print_table(result):
    c = result["config"]
    n = c["clients"]
    print(f"frameless-load: {n} client{'s' if n != 1 else ''}, {c['session_mode']} sessions, {c['motion']}, "
          f"{c['encoding']}, {c['measured_s']:.1f} s measured after {c['warmup_s']:g} s of warm-up, against {c['url']}"
          + (f" through {'one shared' if result['link'].get('shared') else 'a'} {result['link']['down_mbit']:g}/"
             f"{result['link']['up_mbit']:g} Mbit/s, {result['link']['rtt_ms']:g} ms link" if result.get("link") else ""))
    print(" ".join(f"{h:>{w}}" for h, w, _ in COLUMNS) + "  status")
    for r in rows(result):
        print(" ".join(f"{v(r):>{w}}" for _, w, v in COLUMNS) + f"  {status(r, result)}")
    t = result["total"]
    print(f"connection failures: {t['connection_failures']}, close codes: {t['close_codes'] or 'none'}")
    if c["motion"] == "static":
        print("(a still camera sends no cameras: latency and oldest-camera columns need --motion orbit)")
    s = result.get("server")
    if s:
        line = f"server: rendered {s['render_pixels_per_s'] / 1e6:.2f} M pixels/s"
        if "mpi_ranks" in s:
            per = s["mpi_bytes_per_received_pixel"]
            line += (f" on {s['mpi_ranks']} MPI ranks; the front took in {s['mpi_bytes_per_s'] / 1e6:.1f} MB/s, "
                     f"{s['mpi_pixels_received_per_s'] / 1e6:.2f} M pixels/s from the other ranks"
                     f" ({per:.1f} bytes a pixel)" if per else "")
        print(line)


def write_csv(result, path):
    import csv
    with open(path, "w", newline="") as f:
        out = csv.writer(f)
        out.writerow([h for h, _, _ in COLUMNS] + ["status"])
        for r in rows(result):
            out.writerow([v(r) for _, _, v in COLUMNS] + [status(r, result)])


def plot(results, path, seconds):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    bins = max(1, int(seconds / 0.25))
    pixels = [0.0] * bins
    fig, (rate_ax, latency_ax) = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    centres = [(i + 0.5) * 0.25 for i in range(bins)]
    for r in results:
        lat = [(t, l) for t, _, l in r["stats"].timeline if l is not None]
        mine = [0.0] * bins
        for t, n, _ in r["stats"].timeline:
            pixels[min(bins - 1, int(t / 0.25))] += n
            mine[min(bins - 1, int(t / 0.25))] += n
        if len(results) <= 16:
            rate_ax.plot(centres, [p / 0.25 / 1e6 for p in mine], linewidth=0.8, label=f"client {r['client']}")
        if lat:
            latency_ax.plot([t for t, _ in lat], [l for _, l in lat], ".", markersize=3, label=f"client {r['client']}")
    rate_ax.plot(centres, [p / 0.25 / 1e6 for p in pixels], color="black", linewidth=1.6, label="all clients")
    rate_ax.legend(fontsize=7, ncol=4)
    rate_ax.set_ylabel("pixel updates (M/s)")
    rate_ax.set_title("frameless-load")
    latency_ax.set_ylabel("camera-to-pixel latency (ms)")
    latency_ax.set_xlabel("seconds")
    if len(results) <= 16 and any(r["stats"].latencies_ms for r in results):
        latency_ax.legend(fontsize=7, ncol=4)
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def read_metrics(url, token):
    """The server's /metrics as {name: value}, or None when it cannot be read."""
    import urllib.request
    http = url.replace("wss://", "https://", 1).replace("ws://", "http://", 1).rsplit("/ws", 1)[0] + "/metrics"
    request = urllib.request.Request(http, headers={"Authorization": f"Bearer {token}"} if token else {})
    try:
        with urllib.request.urlopen(request, timeout=10) as r:
            values = {}
            for line in r.read().decode().splitlines():
                if line and not line.startswith("#"):
                    name, value = line.rsplit(" ", 1)
                    values[name] = float(value)
            return values
    except (OSError, ValueError):
        return None


def server_figures(before, after, seconds):
    """What the server did in the measured window, from two reads of /metrics: its render rate
    (every rank's, for an MPI job) and, for an MPI job, the bytes the front took in per pixel
    another rank rendered."""
    if not before or not after:
        return None
    delta = {k: after[k] - before.get(k, 0.0) for k in after}
    out = {"render_pixels_per_s": delta.get("frameless_pixels_updated_total", 0.0) / seconds,
           "rays_per_s": delta.get("frameless_rays_traced_total", 0.0) / seconds}
    # What it runs on (frameless_machine_info's labels): CPU, Embree's ISA, packet width.
    for name in after:
        if name.startswith("frameless_machine_info{"):
            out["machine"] = dict(re.findall(r'(\w+)="((?:[^"\\]|\\.)*)"', name))
    if "frameless_mpi_ranks" in after:
        remote = delta.get("frameless_mpi_pixels_received_total", 0.0)
        out.update(mpi_ranks=int(after["frameless_mpi_ranks"]),
                   mpi_bytes_per_s=delta.get("frameless_mpi_bytes_received_total", 0.0) / seconds,
                   mpi_pixels_received_per_s=remote / seconds,
                   mpi_bytes_per_received_pixel=(delta.get("frameless_mpi_bytes_received_total", 0.0) / remote
                                                 if remote else None))
    return out


def load_reference(parser, path):
    """The --exact image as RGB8 rows, top first (as the client's framebuffer holds them)."""
    from PIL import Image
    try:
        with Image.open(path) as image:
            return np.asarray(image.convert("RGB"))
    except OSError as e:
        parser.error(f"--exact: {path}: {e}")


async def run(args):
    results = []
    link = None
    if args.link:
        # The clients go through the emulated link; /metrics is read directly.
        parsed = urllib.parse.urlsplit(args.url)
        link = await Link(args.link, parsed.hostname, parsed.port or 80, shared=args.shared_link).start()
        args.client_url = urllib.parse.urlunsplit(parsed._replace(netloc=f"127.0.0.1:{link.port}"))
    else:
        args.client_url = args.url
    try:
        return await measure(args, results)
    finally:
        if link:
            await link.stop()


async def measure(args, results):
    start = time.monotonic()
    metrics = {}

    async def read_server(at, key):
        await asyncio.sleep(max(0.0, at - time.monotonic()))
        metrics[key] = (time.monotonic(), await asyncio.to_thread(read_metrics, args.url, args.token))

    reads = [asyncio.create_task(read_server(start + args.warmup, "before"))]
    await asyncio.gather(*(run_client(i, args, start, results) for i in range(args.clients)))
    await reads[0]
    await read_server(0, "after")
    # The measured window: from the end of the warm-up to the end of the motion (a settle after
    # it is measured apart).
    seconds = max(1e-3, min(time.monotonic() - start - args.warmup, args.duration))
    server = server_figures(metrics["before"][1], metrics["after"][1],
                            max(1e-3, metrics["after"][0] - metrics["before"][0]))
    return sorted(results, key=lambda r: r["client"]), seconds, server


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="frameless-load", description="Load test of a Frameless server")
    parser.add_argument("url", help="the server's WebSocket URL, e.g. ws://127.0.0.1:8080/ws, or the page's "
                                    "http:// URL that `frameless serve` prints")
    parser.add_argument("--clients", type=int, default=4)
    parser.add_argument("--token", help="the server's token (default: $FRAMELESS_TOKEN)")
    parser.add_argument("--duration", type=float, default=10.0, help="seconds; the run stops by itself")
    parser.add_argument("--session-mode", choices=["shared", "separate"], default="separate")
    parser.add_argument("--motion", choices=["static", "orbit"], default="orbit",
                        help="orbit: each client circles the scene at --rate; static: a still camera (no latency)")
    parser.add_argument("--encoding", choices=list(protocol.ENCODING_IDS), default="zstd")
    parser.add_argument("--rate", type=float, default=60.0, help="camera updates per second per client (orbit)")
    parser.add_argument("--warmup", type=float, default=1.0,
                        help="seconds streamed before the figures start (connecting, the first whole images)")
    parser.add_argument("--json", metavar="OUT", help="write the figures as JSON")
    parser.add_argument("--csv", metavar="OUT", help="write the table as CSV")
    parser.add_argument("--plot", metavar="OUT.png", help="plot update rate and latency over time")
    parser.add_argument("--allow-remote", action="store_true", help="allow a server that is not on loopback")
    parser.add_argument("--shared-link", action="store_true",
                        help="all clients through one emulated link (one home's line), not one link each")
    parser.add_argument("--geometry", action="store_true",
                        help="ask for geometry (and no server reprojection), as the warping viewers do")
    parser.add_argument("--apply", action="store_true",
                        help="with --geometry, decode and apply every delta on this CPU (default: count them, "
                             "as a GPU viewer's stand-in)")
    parser.add_argument("--lossy-while-moving", action="store_true",
                        help="take JPEG while the camera moves on a slow link, exact tiles at rest (as the viewers do)")
    parser.add_argument("--size", metavar="WxH", help="the View's size, e.g. 1280x720 (default: the server's)")
    parser.add_argument("--orbit-speed", type=float, default=0.4, help="radians a second (orbit)")
    parser.add_argument("--exact", metavar="REF.png", dest="exact_path",
                        help="after the motion, send the scene's own camera and time until the picture equals "
                             "this image pixel for pixel (`frameless render` of the scene at the stream's size); "
                             "needs --settle, --motion orbit")
    parser.add_argument("--settle", type=float, default=0.0, metavar="S",
                        help="after the run, stop moving and wait up to S seconds for the picture to settle")
    parser.add_argument("--link", metavar="DOWN/UP/RTT",
                        help="stream through an emulated link (link.py), e.g. 20/5/50: Mbit/s down, up, ms round trip")
    args = parser.parse_args(argv)
    if args.link:
        try:
            args.link = LinkSpec.parse(args.link)
        except ValueError as e:
            parser.error(str(e))
    args.url, _, url_token = websocket_url(args.url)
    args.token = args.token or url_token
    if not 1 <= args.clients <= 1000:
        parser.error("--clients must be in [1, 1000]")
    if not 0.1 <= args.duration <= 3600:
        parser.error("--duration must be in [0.1, 3600] seconds")
    if not 0 <= args.warmup <= 600:
        parser.error("--warmup must be in [0, 600] seconds")
    if args.size:
        m = re.fullmatch(r"(\d+)x(\d+)", args.size)
        if not m:
            parser.error("--size must be WxH, e.g. 1280x720")
        args.size = (int(m.group(1)), int(m.group(2)))
    if not 0 <= args.settle <= 60:
        parser.error("--settle must be in [0, 60] seconds")
    args.exact = None
    if args.exact_path:
        if not args.settle or args.motion != "orbit":
            parser.error("--exact needs --settle and --motion orbit")
        args.exact = load_reference(parser, args.exact_path)
        height, width = args.exact.shape[:2]
        if args.size and args.size != (width, height):
            parser.error(f"--exact: {args.exact_path} is {width}x{height}, not the --size {args.size[0]}x{args.size[1]}")
        args.size = (width, height)
    if not 0.1 <= args.rate <= 1000:
        parser.error("--rate must be in [0.1, 1000]")
    if not args.allow_remote and not is_loopback(args.url):
        parser.error(f"{args.url} is not a loopback address; pass --allow-remote to load a remote server")
    if args.shared_link and not args.link:
        parser.error("--shared-link needs --link")
    if args.link and not is_loopback(args.url):
        parser.error("--link emulates a link in front of a server on loopback only")
    results, seconds, server = asyncio.run(run(args))
    result = report(results, args, seconds)
    result["server"] = server
    result["link"] = {**args.link.as_json(), "shared": args.shared_link} if args.link else None
    print_table(result)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(result, f, indent=1)
    if args.csv:
        write_csv(result, args.csv)
    if args.plot:
        plot(results, args.plot, seconds + args.warmup)
    if not any(r["connected"] for r in results):
        print(f"frameless-load: no client could connect to {args.url}", file=sys.stderr)
        return 1
    if result["total"]["connection_failures"]:
        print(f"frameless-load: {result['total']['connection_failures']} of {len(results)} clients failed",
              file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())

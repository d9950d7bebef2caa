#!/usr/bin/env python3
"""Writes the golden protocol vectors and vectors.json, their description.

Built from proto/PROTOCOL.md directly (struct, zstandard, Pillow), not from any of the three
decoders under test. Run from the project's venv:  .venv/bin/python proto/vectors/make_vectors.py
"""
import io
import json
import math
import pathlib
import struct
import zlib

import zstandard
from PIL import Image

HERE = pathlib.Path(__file__).resolve().parent
W, H, TILE = 40, 20, 16  # 3 x 2 tiles; the last column 8 wide, the last row 4 high
TILES = [0, 1, 2, 3, 5]  # 0-1-2 a row (each the next one's left neighbour), 2-3 across rows


def rect(t):
    cols = (W + TILE - 1) // TILE
    x0, y0 = (t % cols) * TILE, (t // cols) * TILE
    return x0, y0, min(TILE, W - x0), min(TILE, H - y0)


def pixel(x, y, t):
    return ((x * 6) % 256, (y * 12) % 256, (40 + 70 * t) % 256)


def raw_payload():
    out = bytearray()
    for t in TILES:
        x0, y0, w, h = rect(t)
        for y in range(y0, y0 + h):
            for x in range(x0, x0 + w):
                out += bytes(pixel(x, y, t))
    return bytes(out)


def header(encoding, seq, cam_seq, cam_time, server_time, tiles, oldest_seq=None, oldest_time=None, flags=0,
           geometry_bytes=0):
    oldest_seq = cam_seq if oldest_seq is None else oldest_seq
    oldest_time = cam_time if oldest_time is None else oldest_time
    return (struct.pack("<4sBBHIIddIIdIII", b"FLD2", encoding, flags, TILE, seq, cam_seq, cam_time, server_time,
                        oldest_seq, geometry_bytes, oldest_time, W, H, len(tiles)) +
            struct.pack(f"<{len(tiles)}I", *tiles))


# Geometry: two cameras; pixel (x, y) has camera (x + y) % 3 (2: none, written 255), depth
# 1 + x/4 + y/2, except every pixel with x % 7 == 0 that has a camera: the background (+inf).
# Depth goes as 16-bit inverse depth codes against the nearest depth (PROTOCOL.md, "Geometry").
GEOMETRY_CAMERAS = [[0.0, 1.5, 6.0, -0.5, 0.25, 1.0, 0.03125, 0.0, 0.0, 0.0, -0.03125, 0.0],
                    [1.0, 1.5, 6.0, -0.625, 0.3125, 1.0, 0.0390625, 0.0, 0.0, 0.0, -0.0390625, 0.0]]
NO_CAMERA = 255


def geometry_pixels():
    depth, camera_of = [], []
    for t in TILES:
        x0, y0, w, h = rect(t)
        for y in range(y0, y0 + h):
            for x in range(x0, x0 + w):
                c = (x + y) % 3
                camera_of.append(NO_CAMERA if c == 2 else c)
                depth.append(0.0 if c == 2 else math.inf if x % 7 == 0 else 1 + x / 4 + y / 2)
    return depth, camera_of


def f32(v):
    return struct.unpack("<f", struct.pack("<f", v))[0]


def geometry_scale(depth, camera_of):
    finite = [d for d, c in zip(depth, camera_of) if c != NO_CAMERA and 0 < d < math.inf]
    return f32(min(finite)) if finite else 1.0


NEAR = 4  # a code is off the exact one by at most NEAR + 0.5
STEP = 2 * NEAR + 1


def exact_code(d, scale):
    return min(65535.0, max(1.0, 65535.0 * scale / d))


def decoded_depth(code, scale):
    return math.inf if code == 0 else f32(scale * 65535 / code)


def predicted(codes, x, y, w, left, left_w):
    """PROTOCOL.md, "Geometry": left + above - above-left, the left column from the left tile."""
    def at(cx, cy):
        return codes[cy * w + cx] if cx >= 0 else left[cy * left_w + left_w + cx]
    min_x = -min(left_w, 2) if left is not None else 0
    if x - 1 >= min_x and y > 0:
        p = at(x - 1, y) + at(x, y - 1) - at(x - 1, y - 1)
    elif x - 2 >= min_x:
        p = 2 * at(x - 1, y) - at(x - 2, y)
    elif y > 1:
        p = 2 * at(x, y - 1) - at(x, y - 2)
    elif x - 1 >= min_x:
        p = at(x - 1, y)
    elif y > 0:
        p = at(x, y - 1)
    else:
        p = 0
    return min(65535, max(0, p))


def geometry_codes_and_residuals(depth, camera_of, scale):
    """The reconstructed codes (what a decoder gets back) and the residuals, per pixel."""
    codes_out, residuals = [], []
    offset, previous = 0, None
    cols = (W + TILE - 1) // TILE
    for k, t in enumerate(TILES):
        _, _, w, h = rect(t)
        left_ok = k > 0 and TILES[k - 1] + 1 == t and t % cols != 0
        left, left_w = (previous, rect(TILES[k - 1])[2]) if left_ok else (None, 0)
        q = [0] * (w * h)
        for y in range(h):
            for x in range(w):
                p = offset + y * w + x
                pred = predicted(q, x, y, w, left, left_w)
                surface = camera_of[p] != NO_CAMERA and not math.isinf(depth[p])
                r = 0
                if surface:
                    e = exact_code(depth[p], scale) - pred
                    r = math.floor((e + NEAR + 0.5) / STEP) if e >= 0 else -math.floor((-e + NEAR + 0.5) / STEP)
                    q[y * w + x] = min(65535, max(1, pred + r * STEP))
                else:
                    q[y * w + x] = pred
                residuals.append(r)
        codes_out += q
        offset += w * h
        previous = q
    return codes_out, residuals


def geometry_section(cameras=GEOMETRY_CAMERAS, short_runs=False):
    """short_runs: the camera runs cover one pixel fewer than the tiles (a bad vector)."""
    depth, camera_of = geometry_pixels()
    scale = geometry_scale(depth, camera_of)
    _, residuals = geometry_codes_and_residuals(depth, camera_of, scale)
    zigzag = [2 * r if r >= 0 else -2 * r - 1 for r in residuals]
    low = bytes(z & 255 for z in zigzag)
    high = bytes(z >> 8 for z in zigzag)
    kind = [1 if c != NO_CAMERA and math.isinf(d) else 0 for d, c in zip(depth, camera_of)]
    runs = bytearray()
    i = 0
    while i < len(camera_of):
        n = 1
        while (i + n < len(camera_of) and n < 65535 and camera_of[i + n] == camera_of[i] and
               kind[i + n] == kind[i]):
            n += 1
        runs += struct.pack("<BBH", camera_of[i], kind[i], n)
        i += n
    if short_runs:
        runs[-2:] = struct.pack("<H", struct.unpack("<H", runs[-2:])[0] - 1)
    content = low + high + bytes(runs)
    return (struct.pack("<I", len(cameras)) + b"".join(struct.pack("<12f", *c) for c in cameras) +
            struct.pack("<f", scale) + zstandard.ZstdCompressor(level=1).compress(content))


def jpeg_atlas(raw):
    cols = max(1, math.ceil(math.sqrt(len(TILES))))
    rows = (len(TILES) + cols - 1) // cols
    atlas = Image.new("RGB", (cols * TILE, rows * TILE))
    offset = 0
    for k, t in enumerate(TILES):
        _, _, w, h = rect(t)
        tile = Image.frombytes("RGB", (w, h), raw[offset:offset + w * h * 3])
        offset += w * h * 3
        atlas.paste(tile, ((k % cols) * TILE, (k // cols) * TILE))
    buffer = io.BytesIO()
    atlas.save(buffer, format="JPEG", quality=95)
    return buffer.getvalue()


def tiny_png(row):
    """A one-row 8-bit RGB PNG of these pixels (filter type 0)."""
    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
    raw = b"\x00" + bytes(c for p in row for c in p)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", len(row), 1, 8, 2, 0, 0, 0))
            + chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


def main():
    raw = raw_payload()
    common = {"tile_size": TILE, "width": W, "height": H, "tiles": TILES,
              "pixels_rule": "tile t, pixel (x, y): RGB = ((6x) % 256, (12y) % 256, (40 + 70t) % 256)",
              "rgb_bytes": len(raw)}
    vectors = []
    files = {
        "delta_raw.bin": (header(0, 7, 3, 1234.5, 1.7e12, TILES, 2, 1200.0) + raw,
                          {"encoding": "raw", "sequence": 7, "camera_sequence": 3, "camera_client_time": 1234.5,
                           "oldest_camera_sequence": 2, "oldest_camera_client_time": 1200.0,
                           "server_time_ms": 1.7e12, "exact": True}),
        "delta_zstd.bin": (header(1, 8, 3, 1234.5, 1.7e12 + 16, TILES) + zstandard.ZstdCompressor(level=3).compress(raw),
                           {"encoding": "zstd", "sequence": 8, "camera_sequence": 3, "camera_client_time": 1234.5,
                            "oldest_camera_sequence": 3, "oldest_camera_client_time": 1234.5,
                            "server_time_ms": 1.7e12 + 16, "exact": True}),
        "delta_jpeg.bin": (header(2, 9, 4, 2000.25, 1.7e12 + 32, TILES) + jpeg_atlas(raw),
                           {"encoding": "jpeg", "sequence": 9, "camera_sequence": 4, "camera_client_time": 2000.25,
                            "oldest_camera_sequence": 4, "oldest_camera_client_time": 2000.25,
                            "server_time_ms": 1.7e12 + 32, "exact": False, "max_mean_error": 6.0}),
        "delta_empty.bin": (header(0, 10, 0, 0.0, 1.7e12 + 48, []),
                            {"encoding": "raw", "sequence": 10, "camera_sequence": 0, "camera_client_time": 0.0,
                             "oldest_camera_sequence": 0, "oldest_camera_client_time": 0.0,
                             "server_time_ms": 1.7e12 + 48, "exact": True, "tiles": [], "rgb_bytes": 0}),
    }
    geometry = geometry_section()
    depth, camera_of = geometry_pixels()
    scale = geometry_scale(depth, camera_of)
    codes, _ = geometry_codes_and_residuals(depth, camera_of, scale)
    decoded = [0.0 if c == NO_CAMERA else math.inf if math.isinf(d) else decoded_depth(q, scale)
               for q, c, d in zip(codes, camera_of, depth)]
    files["delta_geometry.bin"] = (
        header(0, 11, 5, 3000.5, 1.7e12 + 64, TILES, 5, 3000.5, flags=1, geometry_bytes=len(geometry)) + geometry + raw,
        {"encoding": "raw", "sequence": 11, "camera_sequence": 5, "camera_client_time": 3000.5,
         "oldest_camera_sequence": 5, "oldest_camera_client_time": 3000.5, "server_time_ms": 1.7e12 + 64,
         "exact": True,
         "geometry": {"rule": "pixel (x, y): camera (x + y) % 3, 2 written as 255 (none, depth 0); depth "
                              "1 + x/4 + y/2, or +inf (null here) where x % 7 == 0; sent as 16-bit inverse "
                              "depth codes against the nearest depth `scale` (depth_codes: the codes a "
                              "decoder reconstructs); `depth` is what decoders give back",
                      "cameras": GEOMETRY_CAMERAS, "scale": scale,
                      "depth_traced": [None if math.isinf(d) else d for d in depth],
                      "depth_codes": codes,
                      "depth": [None if math.isinf(d) else d for d in decoded],
                      "camera_of": camera_of}})
    for name, (data, description) in files.items():
        (HERE / name).write_bytes(data)
        vectors.append({"file": name, "kind": "delta", **common, **description})

    bad = {
        "bad_magic.bin": b"XXXX" + files["delta_raw.bin"][0][4:],
        "bad_truncated.bin": files["delta_raw.bin"][0][:30],
        "bad_tile_order.bin": header(0, 1, 0, 0.0, 0.0, [2, 0]) + raw[:0],
        "bad_payload_size.bin": files["delta_raw.bin"][0][:-5],
        # the geometry section one byte short: its zstd frame is cut
        "bad_geometry_length.bin": header(0, 1, 0, 0.0, 0.0, TILES, flags=1, geometry_bytes=len(geometry) - 1) +
        geometry[:-1] + raw,
        # a pixel names camera 1 of a table of one
        "bad_geometry_camera.bin": header(0, 1, 0, 0.0, 0.0, TILES, flags=1, geometry_bytes=len(geometry) - 48) +
        geometry_section(GEOMETRY_CAMERAS[:1]) + raw,
        # the camera runs cover one pixel fewer than the tiles
        "bad_geometry_runs.bin": header(0, 1, 0, 0.0, 0.0, TILES, flags=1,
                                        geometry_bytes=len(geometry_section(short_runs=True))) +
        geometry_section(short_runs=True) + raw,
        "bad_flags.bin": header(0, 1, 0, 0.0, 0.0, TILES, flags=2) + raw,
    }
    for name, data in bad.items():
        (HERE / name).write_bytes(data)
        vectors.append({"file": name, "kind": "bad_delta"})

    hello = {"type": "hello", "version": 3, "session": "demo", "width": W, "height": H, "tile_size": TILE,
             "tiles_x": 3, "tiles_y": 2, "encodings": ["raw", "zstd", "jpeg"], "encoding": "zstd",
             "max_unacked": 8, "mode": "frameless",
             "scene": {"name": "default", "title": "default", "bounds": {"min": [-30, 0, -30], "max": [30, 2, 30]},
                       "camera": {"eye": [0, 1.6, 6.2], "look_at": [0, 0.8, 0], "up": [0, 1, 0], "fov": 40},
                       "volumes": [], "cameras": [], "notes": []},
             "scenes": ["default", "bouncing", "knot", "iso"],
             "camera": {"seq": 0, "eye": [0, 1.6, 6.2], "look_at": [0, 0.8, 0], "up": [0, 1, 0], "fov": 40},
             "scene_time": 12.5,
             "settings": {"alpha": 1.0, "jitter": False, "shadows": True, "reproject": True, "isovalues": []},
             "limits": {"max_message_bytes": 65536, "max_width": 3840, "max_height": 2160,
                        "min_width": 16, "min_height": 16}}
    server_messages = [
        ("server_hello.json", hello),
        ("server_error.json", {"type": "error", "code": "bad_field", "message": "camera: /fov: 200 is out of range",
                               "field": "fov", "for": "camera"}),
        ("server_stats.json", {"type": "stats", "session_clients": 2, "render_pixels_per_s": 24500000,
                               "deltas_sent": 812, "bytes_sent": 9000000, "camera_seq": 17,
                               "link": {"rate_mbit_per_s": 19.8, "min_rtt_ms": 61.2, "in_flight_bytes": 151000,
                                        "window_bytes": 272000, "delta_budget_bytes": 82500, "probing": False,
                                        "probing_rtt": False, "kernel_unsent_bytes": 0, "encoding": "jpeg",
                                        "lossy_tiles": 310}}),
        ("server_camera.json", {"type": "camera", "seq": 5, "eye": [1, 1.6, 6], "look_at": [0, 0.8, 0],
                                "up": [0, 1, 0], "fov": 40, "from_other": True}),
        ("server_settings.json", {"type": "settings", "alpha": 0.5, "jitter": True, "shadows": True, "reproject": True,
                                  "isovalues": [0.42], "width": 960, "height": 540, "encoding": "jpeg",
                                  "jpeg_quality": 75, "geometry": False, "lossy_while_moving": False}),
        ("server_error_isovalues.json", {"type": "error", "code": "bad_field", "for": "settings", "field": "isovalues",
                                         "message": "settings: /isovalues/0: 2.5 is outside volume 0's values [0, 1]"}),
        ("server_error_limit.json", {"type": "error", "code": "limit", "for": "settings", "field": "width",
                                     "message": "settings: 3840x2160 needs 910 MiB and the server's Views have 120 "
                                                "of 512 MiB in use (--max-view-memory)"}),
        ("server_error_scene.json", {"type": "error", "code": "bad_field", "for": "scene", "field": "name",
                                     "message": "scene: /name: no scene named \"knto\" is served here (the server "
                                                "serves: default, bouncing, knot); did you mean \"knot\"?"}),
        ("server_still_progress.json", {"type": "still_progress", "rows_done": 120, "rows": 480}),
    ]
    for name, message in server_messages:
        (HERE / name).write_text(json.dumps(message, indent=1) + "\n")
        vectors.append({"file": name, "kind": "server_message", "type": message["type"]})

    client_messages = [
        ("client_camera.json", {"type": "camera", "seq": 17, "time": 123456.25, "eye": [0, 1.6, 6.2],
                                "look_at": [0, 0.8, 0], "up": [0, 1, 0], "fov": 40}, "ok", None),
        ("client_settings.json", {"type": "settings", "alpha": 0.5, "jitter": True, "reproject": False, "encoding": "jpeg",
                                  "jpeg_quality": 75, "geometry": True, "lossy_while_moving": True, "width": 960,
                                  "height": 540}, "ok", None),
        ("client_bad_lossy.json", {"type": "settings", "lossy_while_moving": "yes"}, "bad_field", "lossy_while_moving"),
        ("client_bad_geometry.json", {"type": "settings", "geometry": 1}, "bad_field", "geometry"),
        ("client_ack.json", {"type": "ack", "seq": 41}, "ok", None),
        ("client_hello.json", {"type": "hello", "version": 3, "client": "test", "encoding": "zstd"}, "ok", None),
        ("client_bad_fov.json", {"type": "camera", "seq": 1, "time": 0, "eye": [0, 0, 5], "look_at": [0, 0, 0],
                                 "up": [0, 1, 0], "fov": 200}, "bad_field", "fov"),
        ("client_bad_type.json", {"type": "warp"}, "unknown_type", "type"),
        ("client_bad_member.json", {"type": "ack", "seq": 1, "extra": True}, "bad_field", "extra"),
        ("client_hello_token.json", {"type": "hello", "version": 3, "client": "test", "token": "0123456789abcdef"},
         "ok", None),
        ("client_camera_no_time.json", {"type": "camera", "seq": 3, "eye": [0, 1.6, 6.2], "look_at": [0, 0.8, 0],
                                        "up": [0, 1, 0], "fov": 40}, "ok", None),
        # Valid JSON text, but a number no double holds: refused as invalid JSON (close 1007).
        ("client_huge_number.json", '{"type": "camera", "seq": 1, "eye": [0, 0, 5], "look_at": [0, 0, 0], '
                                    '"up": [0, 1, 0], "fov": 1e999}', "invalid_json", None),
        ("client_not_object.json", [1, 2, 3], "invalid_json", None),
        ("client_scene.json", {"type": "scene", "name": "bouncing"}, "ok", None),
        ("client_bad_scene_path.json", {"type": "scene", "name": "../scenes/knot.json"}, "bad_field", "name"),
        ("client_still.json", {"type": "still", "samples": 16}, "ok", None),
        ("client_bad_still.json", {"type": "still", "samples": 0}, "bad_field", "samples"),
        ("client_settings_isovalues.json", {"type": "settings", "isovalues": [0.42]}, "ok", None),
        ("client_bad_isovalues.json", {"type": "settings", "isovalues": [0.5, "high"]}, "bad_field", "isovalues"),
    ]
    for name, message, outcome, field in client_messages:
        (HERE / name).write_text((message if isinstance(message, str) else json.dumps(message)) + "\n")
        if isinstance(message, str):
            message = {"type": json.loads(message.replace("1e999", "0"))["type"]}
        elif not isinstance(message, dict):
            message = {"type": None}
        vectors.append({"file": name, "kind": "client_message", "type": message["type"], "outcome": outcome,
                        "field": field})

    # The first message of a connection and how the server closes it (PROTOCOL.md, "Handshake"
    # and "Close codes"): the code, what the reason holds ("" where the WebSocket layer itself
    # refuses the frame, with no reason), and whether a client may retry the same messages.
    hello_ok = {"type": "hello", "version": 3}
    handshakes = [
        ("handshake_binary_first.bin", b"\x00\x01", "binary", 1003, "clients send text frames only"),
        ("handshake_camera_first.json", json.dumps({"type": "camera", "seq": 1, "eye": [0, 0, 5], "look_at": [0, 0, 0],
                                                    "up": [0, 1, 0], "fov": 40}), "text", 1008,
         "the first message must be a hello"),
        ("handshake_no_version.json", json.dumps({"type": "hello"}), "text", 1008, "hello: /version: missing"),
        ("handshake_version_string.json", json.dumps({**hello_ok, "version": "2"}), "text", 1008,
         "hello: /version: expected an integer"),
        ("handshake_version_1.json", json.dumps({**hello_ok, "version": 1}), "text", 1008, "unsupported version 1"),
        ("handshake_encoding_png.json", json.dumps({**hello_ok, "encoding": "png"}), "text", 1008,
         "hello: /encoding: unknown value \"png\""),
        ("handshake_unknown_member.json", json.dumps({**hello_ok, "colour": "red"}), "text", 1008,
         "hello: /colour: unknown key"),
        ("handshake_client_number.json", json.dumps({**hello_ok, "client": 7}), "text", 1008,
         "hello: /client: expected a string"),
        ("handshake_invalid_json.json", '{"type": "hello", "version": 3', "text", 1007, "invalid JSON"),
        ("handshake_oversized.json", json.dumps({**hello_ok, "client": "x" * 70000}), "text", 1009,
         "a message over 65536 bytes"),
        ("handshake_bad_utf8.bin", b'{"type": "hello", "client": "\xff\xfe"}', "text", 1007, ""),
    ]
    for name, message, frame, close, reason in handshakes:
        if isinstance(message, bytes):
            (HERE / name).write_bytes(message)
        else:
            (HERE / name).write_text(message + "\n")
        vectors.append({"file": name, "kind": "handshake", "frame": frame, "close": close, "reason": reason,
                        "retry": False})

    # A still: its metadata, then a 2x1 PNG (red, blue) written here with the standard library.
    still_metadata = {"type": "still", "scene": "default", "width": 2, "height": 1, "samples": 16,
                      "camera": {"seq": 7, "eye": [0, 1.6, 6.2], "look_at": [0, 0.8, 0], "up": [0, 1, 0], "fov": 40},
                      "scene_time": 12.5, "shadows": True, "isovalues": [], "seconds": 0.25, "rays": 96}
    meta = json.dumps(still_metadata, separators=(",", ":")).encode()
    png = tiny_png([(255, 0, 0), (0, 0, 255)])
    (HERE / "still.bin").write_bytes(b"FLS2" + struct.pack("<I", len(meta)) + meta + png)
    vectors.append({"file": "still.bin", "kind": "still", "metadata": still_metadata, "png_bytes": len(png),
                    "pixels": [[255, 0, 0], [0, 0, 255]]})

    (HERE / "vectors.json").write_text(json.dumps({"version": 1, "vectors": vectors}, indent=1) + "\n")


if __name__ == "__main__":
    main()

"""The Frameless streaming protocol (proto/PROTOCOL.md), version 2: message builders, delta
decoding and a framebuffer that deltas are applied to (with each pixel's world point when the
client asked for geometry). Shared by every Python tool."""
from __future__ import annotations

import io
import json
import math
import struct
from dataclasses import dataclass, field

import numba
import numpy as np
import zstandard
from PIL import Image

VERSION = 3
MAGIC = b"FLD2"
STILL_MAGIC = b"FLS2"  # a still (metadata and PNG), the answer to a still message
HEADER = struct.Struct("<4sBBHIIddIIdIII")  # 60 bytes
ENCODINGS = {0: "raw", 1: "zstd", 2: "jpeg"}
ENCODING_IDS = {name: i for i, name in ENCODINGS.items()}
# Deltas of a full 4K frame, raw, plus headroom: what a client must let its socket receive.
# Close codes that refuse what the client sent (PROTOCOL.md, "Close codes"): reconnecting would
# send the same again, so a client stops and says so.
REFUSALS = (1003, 1007, 1008, 1009)
MAX_DELTA_BYTES = 3840 * 2160 * (3 + 5) + 65536 * 4 + 256 * 48 + 4096
HAS_GEOMETRY = 1  # header byte 5, the flags
NO_CAMERA = 255
DEPTH_CODE_MAX = 65535  # geometry: depth = scale x 65535 / code, code 0 the background


class ProtocolError(ValueError):
    """A server message that does not follow the protocol."""


@dataclass
class Delta:
    encoding: str
    sequence: int
    camera_sequence: int
    camera_client_time: float
    server_time_ms: float
    width: int
    height: int
    tile_size: int
    tiles: list[int]
    rgb: bytes  # each tile's pixels in turn, RGB8
    oldest_camera_sequence: int = 0  # the oldest camera any of the tiles' pixels reflects
    oldest_camera_client_time: float = 0.0
    geometry: "Geometry | None" = None

    def tile_rect(self, tile: int) -> tuple[int, int, int, int]:
        return tile_rect(self.width, self.height, self.tile_size, tile)


@dataclass
class Geometry:
    """Per pixel of a delta's tiles (in turn), the depth of its last traced sample along the ray
    of the camera it was traced with, and that camera: an index into `cameras`, rows of eye,
    the ray direction at image position (0, 0), one pixel's step right and one down."""
    cameras: np.ndarray    # (m, 12) float32
    depth: np.ndarray      # (pixels,) float32; +inf: the background
    camera_of: np.ndarray  # (pixels,) uint8; NO_CAMERA: no geometry

    def points(self, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
        """Homogeneous world points (pixels, 4) float32 for pixel columns xs and rows ys: (p, 1)
        on a surface, (direction, 0) for the background, zeros where there is no geometry."""
        out = np.zeros((len(self.depth), 4), dtype=np.float32)
        for c in np.unique(self.camera_of):
            if c == NO_CAMERA:
                continue
            mine = np.nonzero(self.camera_of == c)[0]
            eye, top_left, right, down = (self.cameras[c, k:k + 3] for k in (0, 3, 6, 9))
            direction = (top_left + (xs[mine, None] + np.float32(0.5)) * right +
                         (ys[mine, None] + np.float32(0.5)) * down)
            depth = self.depth[mine]
            far = np.isinf(depth)
            point = np.empty((len(mine), 4), dtype=np.float32)
            point[:, 0:3] = eye + np.where(far, np.float32(0), depth)[:, None] * direction
            point[far, 0:3] = direction[far]
            point[:, 3] = ~far
            out[mine] = point
        return out
        c = self.cameras[self.camera_of[has]]
        eye, top_left, right, down = c[:, 0:3], c[:, 3:6], c[:, 6:9], c[:, 9:12]
        direction = (top_left + (xs[has, None] + 0.5) * right + (ys[has, None] + 0.5) * down).astype(np.float32)
        depth = self.depth[has]
        far = np.isinf(depth)
        surface = np.where(far[:, None], 0.0, eye + np.where(far, 0.0, depth)[:, None] * direction)
        out[has, 0:3] = np.where(far[:, None], direction, surface)
        out[has, 3] = np.where(far, 0.0, 1.0)
        return out


def tiles_x(width: int, tile_size: int) -> int:
    return (width + tile_size - 1) // tile_size


def tile_rect(width: int, height: int, tile_size: int, tile: int) -> tuple[int, int, int, int]:
    """(x0, y0, w, h) of a tile: row-major, the last column and row cut to the image."""
    cols = tiles_x(width, tile_size)
    x0, y0 = (tile % cols) * tile_size, (tile // cols) * tile_size
    return x0, y0, min(tile_size, width - x0), min(tile_size, height - y0)


def raw_payload_bytes(width: int, height: int, tile_size: int, tiles: list[int]) -> int:
    total = 0
    for t in tiles:
        _, _, w, h = tile_rect(width, height, tile_size, t)
        total += w * h * 3
    return total


def decode_delta(data: bytes, payload: bool = True, geometry: bool = True) -> Delta:
    """Parses a binary delta, decoding its payload back to raw RGB8 tiles; with payload False,
    its header and tile list only (rgb empty, no geometry), for a client that keeps the bytes
    to apply later."""
    if len(data) < HEADER.size:
        raise ProtocolError("delta shorter than its header")
    (magic, enc, flags, tile_size, seq, cam_seq, cam_time, server_time, oldest_seq, geometry_bytes, oldest_time,
     width, height, n) = HEADER.unpack_from(data)
    if magic != MAGIC:
        raise ProtocolError(f"bad delta magic {magic!r}")
    if enc not in ENCODINGS:
        raise ProtocolError(f"unknown delta encoding {enc}")
    if tile_size == 0 or width == 0 or height == 0:
        raise ProtocolError("zero image or tile size")
    count = tiles_x(width, tile_size) * ((height + tile_size - 1) // tile_size)
    if n > count or len(data) < HEADER.size + 4 * n:
        raise ProtocolError("bad tile count")
    tiles = list(struct.unpack_from(f"<{n}I", data, HEADER.size))
    if any(t >= count for t in tiles) or any(b <= a for a, b in zip(tiles, tiles[1:])):
        raise ProtocolError("tile indices not ascending within the image")
    if flags & ~HAS_GEOMETRY:
        raise ProtocolError(f"unknown delta flags {flags:#x}")
    if not flags & HAS_GEOMETRY and geometry_bytes:
        raise ProtocolError("a geometry length without the geometry flag")
    raw_size = raw_payload_bytes(width, height, tile_size, tiles)
    start = HEADER.size + 4 * n
    if geometry_bytes > len(data) - start:
        raise ProtocolError("geometry longer than the delta")
    if not payload:
        return Delta(ENCODINGS[enc], seq, cam_seq, cam_time, server_time, width, height, tile_size, tiles, b"",
                     oldest_seq, oldest_time, None)
    # geometry False: a client that draws the colour only skips decoding it (geometry None).
    geometry = (_decode_geometry(data[start:start + geometry_bytes], width, height, tile_size, tiles)
                if flags & HAS_GEOMETRY and geometry else None)
    payload = data[start + geometry_bytes:]
    encoding = ENCODINGS[enc]
    if encoding == "raw":
        rgb = bytes(payload)
    elif encoding == "zstd":
        try:
            rgb = zstandard.ZstdDecompressor().decompress(payload, max_output_size=raw_size)
        except zstandard.ZstdError as e:
            raise ProtocolError(f"zstd payload: {e}") from e
    else:
        rgb = _decode_jpeg_atlas(payload, width, height, tile_size, tiles)
    if len(rgb) != raw_size:
        raise ProtocolError(f"payload holds {len(rgb)} bytes of pixels, the tiles need {raw_size}")
    return Delta(encoding, seq, cam_seq, cam_time, server_time, width, height, tile_size, tiles, rgb, oldest_seq,
                 oldest_time, geometry)


DEPTH_CODE_NEAR = 4  # geometry: a code is off the exact one by at most this + 0.5
RUN_BYTES = 4  # geometry: camera, kind (0 surface, 1 background), run length (uint16)


@numba.njit(cache=True)
def _predicted(codes, base, x, y, w, left_base, left_w):
    """PROTOCOL.md, "Geometry": the prediction of code (x, y) of the tile at `base` (w wide),
    from the codes before it and, where left_base >= 0, its left neighbour's."""
    min_x = -min(left_w, 2) if left_base >= 0 else 0

    def at(cx, cy):
        if cx >= 0:
            return np.int64(codes[base + cy * w + cx])
        return np.int64(codes[left_base + cy * left_w + left_w + cx])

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
        p = np.int64(0)
    return min(65535, max(0, p))


@numba.njit(cache=True)
def _reconstruct_codes(residual, surface, tile_w, tile_h, offsets, left_of):
    """Each tile's codes from its residuals, in order (a tile may read its left neighbour's)."""
    codes = np.zeros(residual.size, dtype=np.uint16)
    step = 2 * DEPTH_CODE_NEAR + 1
    for k in range(tile_w.size):
        w, h, base = tile_w[k], tile_h[k], offsets[k]
        left_base = offsets[k - 1] if left_of[k] else -1
        left_w = tile_w[k - 1] if left_of[k] else 0
        for y in range(h):
            for x in range(w):
                i = base + y * w + x
                p = _predicted(codes, base, x, y, w, left_base, left_w)
                if surface[i]:
                    codes[i] = min(65535, max(1, p + np.int64(residual[i]) * step))
                else:
                    codes[i] = p
    return codes


def _decode_geometry(section: bytes, width: int, height: int, tile_size: int, tiles: list[int]) -> Geometry:
    """The compact geometry section (PROTOCOL.md, "Geometry"): cameras, the depth scale, and one
    zstd frame of the depth residuals' byte planes and the (camera, kind) runs."""
    rects = [tile_rect(width, height, tile_size, t) for t in tiles]
    pixels = sum(w * h for _, _, w, h in rects)
    if len(section) < 4:
        raise ProtocolError("geometry shorter than its camera count")
    (m,) = struct.unpack_from("<I", section)
    if m > 255:
        raise ProtocolError(f"{m} geometry cameras, at most 255")
    fixed = 4 + 48 * m + 4
    if len(section) < fixed:
        raise ProtocolError("geometry shorter than its cameras and scale")
    cameras = np.frombuffer(section, dtype="<f4", count=12 * m, offset=4).reshape(m, 12)
    (scale,) = struct.unpack_from("<f", section, 4 + 48 * m)
    if not (scale > 0 and math.isfinite(scale)):
        raise ProtocolError("geometry depth scale not a positive number")
    frame = section[fixed:]
    try:
        size = zstandard.frame_content_size(frame)
    except zstandard.ZstdError as e:
        raise ProtocolError(f"geometry frame: {e}") from e
    if size < 2 * pixels or (size - 2 * pixels) % RUN_BYTES or size > (2 + RUN_BYTES) * pixels:
        raise ProtocolError("geometry content size does not match the tiles")
    try:
        content = zstandard.ZstdDecompressor().decompress(frame, max_output_size=size)
    except zstandard.ZstdError as e:
        raise ProtocolError(f"geometry frame: {e}") from e
    if len(content) != size:
        raise ProtocolError("geometry frame does not decompress to its content size")
    runs = np.frombuffer(content, dtype=np.uint8, offset=2 * pixels).reshape(-1, RUN_BYTES)
    lengths = runs[:, 2].astype(np.int64) | (runs[:, 3].astype(np.int64) << 8)
    if np.any(lengths == 0):
        raise ProtocolError("a geometry camera run of length 0")
    if lengths.sum() != pixels:
        raise ProtocolError(f"geometry camera runs cover {lengths.sum()} pixels, the tiles {pixels}")
    if np.any((runs[:, 0] != NO_CAMERA) & (runs[:, 0] >= m)):
        raise ProtocolError("a geometry camera index beyond the table")
    if np.any((runs[:, 1] > 1) | ((runs[:, 1] == 1) & (runs[:, 0] == NO_CAMERA))):
        raise ProtocolError("a geometry run of an unknown kind")
    camera_of = np.repeat(runs[:, 0], lengths)
    background = np.repeat(runs[:, 1] == 1, lengths)
    surface = (camera_of != NO_CAMERA) & ~background
    planes = np.frombuffer(content, dtype=np.uint8, count=2 * pixels)
    z = planes[:pixels].astype(np.int32) | (planes[pixels:].astype(np.int32) << 8)
    residual = np.where(z & 1, -(z >> 1) - 1, z >> 1).astype(np.int32)
    if np.any(residual[~surface] != 0):
        raise ProtocolError("a geometry residual where no surface is")
    cols = tiles_x(width, tile_size)
    tile_w = np.array([w for _, _, w, _ in rects], dtype=np.int64)
    tile_h = np.array([h for _, _, _, h in rects], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(tile_w * tile_h)[:-1]]).astype(np.int64) if rects else np.zeros(0, np.int64)
    left_of = np.array([k > 0 and tiles[k - 1] + 1 == t and t % cols != 0 for k, t in enumerate(tiles)], dtype=np.bool_)
    codes = _reconstruct_codes(residual, surface, tile_w, tile_h, offsets, left_of) if rects else np.zeros(0, np.uint16)
    with np.errstate(divide="ignore"):
        depth = (np.float64(scale) * DEPTH_CODE_MAX / codes.astype(np.float64)).astype(np.float32)
    depth[background] = np.inf
    depth[camera_of == NO_CAMERA] = 0.0
    return Geometry(cameras, depth, camera_of)


def _decode_jpeg_atlas(payload: bytes, width: int, height: int, tile_size: int, tiles: list[int]) -> bytes:
    if not tiles:
        return b""
    cols = max(1, math.ceil(math.sqrt(len(tiles))))
    rows = (len(tiles) + cols - 1) // cols
    try:
        atlas = np.asarray(Image.open(io.BytesIO(payload)).convert("RGB"))
    except Exception as e:  # Pillow raises many kinds for bad data
        raise ProtocolError(f"jpeg payload: {e}") from e
    if atlas.shape[:2] != (rows * tile_size, cols * tile_size):
        raise ProtocolError(f"jpeg atlas is {atlas.shape[1]}x{atlas.shape[0]}, expected "
                            f"{cols * tile_size}x{rows * tile_size}")
    parts = []
    for k, t in enumerate(tiles):
        _, _, w, h = tile_rect(width, height, tile_size, t)
        ax, ay = (k % cols) * tile_size, (k // cols) * tile_size
        parts.append(np.ascontiguousarray(atlas[ay:ay + h, ax:ax + w]).tobytes())
    return b"".join(parts)


@dataclass
class Framebuffer:
    """The client's copy of the image, RGB8, top row first; deltas are written into it. With
    geometry, `points` holds each pixel's homogeneous world point (Geometry.points)."""
    width: int
    height: int
    keep_points: bool = True  # False: geometry is ignored (a client that replays it later)
    pixels: np.ndarray = field(init=False)
    points: np.ndarray = field(init=False)

    def __post_init__(self):
        self.pixels = np.zeros((self.height, self.width, 3), dtype=np.uint8)
        self.points = np.zeros((self.height, self.width, 4), dtype=np.float32)
        self._tile_pixels: dict[int, list[np.ndarray]] = {}  # per tile size: each tile's pixel indices

    def pixel_indices(self, delta: Delta) -> np.ndarray:
        """The row-major pixel index of each pixel of the delta's tiles, in payload order."""
        per_tile = self._tile_pixels.get(delta.tile_size)
        if per_tile is None:
            per_tile = []
            for t in range(tiles_x(self.width, delta.tile_size) * tiles_x(self.height, delta.tile_size)):
                x0, y0, w, h = tile_rect(self.width, self.height, delta.tile_size, t)
                per_tile.append((np.arange(y0, y0 + h)[:, None] * self.width + np.arange(x0, x0 + w)).ravel())
            self._tile_pixels[delta.tile_size] = per_tile
        if not delta.tiles:
            return np.zeros(0, dtype=np.intp)
        return np.concatenate([per_tile[t] for t in delta.tiles])

    def apply(self, delta: Delta) -> int:
        """Writes the delta's tiles; returns the number of pixels written."""
        if (delta.width, delta.height) != (self.width, self.height):
            raise ProtocolError(f"delta for {delta.width}x{delta.height}, framebuffer is {self.width}x{self.height}")
        index = self.pixel_indices(delta)
        self.pixels.reshape(-1, 3)[index] = np.frombuffer(delta.rgb, dtype=np.uint8).reshape(-1, 3)
        if delta.geometry is not None and self.keep_points:
            xs, ys = (index % self.width).astype(np.float32), (index // self.width).astype(np.float32)
            self.points.reshape(-1, 4)[index] = delta.geometry.points(xs, ys)
        return len(index)


@dataclass
class Still:
    """A still the server rendered on request: what it shows (the metadata) and its PNG file."""
    metadata: dict
    png: bytes


def is_still(data: bytes) -> bool:
    return data[:4] == STILL_MAGIC


def decode_still(data: bytes) -> Still:
    if len(data) < 8 or data[:4] != STILL_MAGIC:
        raise ProtocolError("not a still message")
    (length,) = struct.unpack_from("<I", data, 4)
    if 8 + length > len(data):
        raise ProtocolError(f"still metadata of {length} bytes in a message of {len(data)}")
    try:
        metadata = json.loads(data[8:8 + length].decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise ProtocolError(f"still metadata is not JSON: {e}") from e
    if not isinstance(metadata, dict) or metadata.get("type") != "still":
        raise ProtocolError("still metadata is not a still object")
    png = data[8 + length:]
    if png[:8] != b"\x89PNG\r\n\x1a\n":
        raise ProtocolError("a still's image is not a PNG file")
    return Still(metadata, png)


# --- client messages ---

def hello(client: str = "frameless-python/1", encoding: str | None = None, token: str | None = None) -> str:
    m = {"type": "hello", "version": VERSION, "client": client}
    if encoding:
        m["encoding"] = encoding
    if token:
        m["token"] = token
    return json.dumps(m)


def camera(seq: int, time_ms: float, eye, look_at, up, fov: float) -> str:
    return json.dumps({"type": "camera", "seq": seq, "time": time_ms, "eye": list(map(float, eye)),
                       "look_at": list(map(float, look_at)), "up": list(map(float, up)), "fov": float(fov)})


def settings(**members) -> str:
    return json.dumps({"type": "settings", **members})


def ack(seq: int) -> str:
    return json.dumps({"type": "ack", "seq": seq})


def scene(name: str) -> str:
    return json.dumps({"type": "scene", "name": name})


def still(samples: int) -> str:
    return json.dumps({"type": "still", "samples": int(samples)})


def parse_server_message(text: str) -> dict:
    """A text message from the server, checked for the members its type must have."""
    try:
        message = json.loads(text)
    except json.JSONDecodeError as e:
        raise ProtocolError(f"server sent invalid JSON: {e}") from e
    if not isinstance(message, dict) or not isinstance(message.get("type"), str):
        raise ProtocolError("server message without a type")
    required = {
        "hello": ("version", "session", "width", "height", "tile_size", "tiles_x", "tiles_y", "encodings",
                  "max_unacked", "scene", "camera", "settings", "limits"),
        "camera": ("seq", "eye", "look_at", "up", "fov"),
        "settings": ("alpha", "jitter", "shadows", "width", "height"),
        "stats": ("session_clients", "render_pixels_per_s", "deltas_sent", "bytes_sent"),
        "error": ("code", "message"),
        "still_progress": ("rows_done", "rows"),
    }.get(message["type"])
    if required is None:
        raise ProtocolError(f"unknown server message type {message['type']!r}")
    missing = [k for k in required if k not in message]
    if missing:
        raise ProtocolError(f"{message['type']} message lacks {', '.join(missing)}")
    if message["type"] == "hello" and message["version"] != VERSION:
        raise ProtocolError(f"server speaks protocol version {message['version']}, this client {VERSION}")
    return message

"""One viewer's connection to the service, the part the desktop viewer and the load test share:
the hello, deltas decoded into a framebuffer and acknowledged, cameras sent, and the figures
(deltas, pixels, bytes, intervals between deltas, camera-to-pixel latency)."""
from __future__ import annotations

import asyncio
import os
import time
from dataclasses import dataclass, field
from urllib.parse import parse_qs, urlsplit, urlunsplit

from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

from . import protocol


@dataclass
class StreamStats:
    started: float = 0.0
    deltas: int = 0
    pixels: int = 0
    bytes: int = 0
    intervals_ms: list = field(default_factory=list)
    latencies_ms: list = field(default_factory=list)
    # per delta, the age of the oldest camera its pixels reflect (when this client sent it)
    oldest_ages_ms: list = field(default_factory=list)
    timeline: list = field(default_factory=list)  # (seconds since start, pixels in delta, latency or None)
    close_code: int | None = None
    error: str | None = None


def is_loopback(url: str) -> bool:
    host = urlsplit(url).hostname or ""
    return host in ("localhost", "::1") or host.startswith("127.")


def websocket_url(url: str) -> tuple[str, str | None, str | None]:
    """The WebSocket URL, session and token of what a user gives: the ws:// URL itself, or the
    page's http:// URL that `frameless serve` prints (its ?session= and ?token= carried over)."""
    parts = urlsplit(url)
    if parts.scheme not in ("http", "https"):
        return url, None, None
    query = parse_qs(parts.query)
    first = lambda key: query[key][0] if query.get(key) else None
    scheme = "wss" if parts.scheme == "https" else "ws"
    return urlunsplit((scheme, parts.netloc, "/ws", "", "")), first("session"), first("token")


def session_url(url: str, session: str | None) -> str:
    return f"{url}?session={session}" if session else url


class Stream:
    """A connection's state. `ack_policy`: 'decoded' acknowledges each delta once it is applied
    to the framebuffer; 'drawn' waits until the owner calls mark_drawn() (a display did)."""

    def __init__(self, url: str, session: str | None = None, encoding: str = "zstd", ack_policy: str = "decoded",
                 client: str = "frameless-python/1", clock=time.monotonic, token: str | None = None):
        self.url, self.session, self.encoding = url, session, encoding
        # Sent in the hello rather than the URL, so it stays out of proxies' access logs.
        self.token = token or os.environ.get("FRAMELESS_TOKEN") or None
        self.ack_policy, self.client, self.clock = ack_policy, client, clock
        self.hello: dict | None = None
        self.framebuffer: protocol.Framebuffer | None = None
        self.framebuffer_version = 0
        self.stats = StreamStats()
        self.camera_seq = 0
        self.reflected_seq = 0
        self.last_applied_seq = 0
        self.drawn_seq = 0
        self.acked_seq = 0
        self.on_text = lambda message: None
        self.on_framebuffer = lambda: None  # after a delta was applied (called on the network loop)
        self.on_still = lambda still: None  # a still asked for with request_still() arrived
        self.server_stats: dict | None = None  # the server's newest stats message (its link estimate)
        self.last_encoding: str | None = None  # of the newest delta
        self.recorded: list | None = None  # when a list, every delta's bytes are kept in it
        self.keep_points = True  # False: the framebuffer ignores geometry (the recording keeps it)
        # False (with a recording): deltas are only recorded and counted, to be applied later,
        # so that receiving costs this machine's CPU as little as it would cost a GPU client's.
        self.apply_deltas = True
        self._sent_cameras: dict[int, float] = {}
        self._last_delta_time: float | None = None
        self._ws = None
        self._pending = None

    async def __aenter__(self):
        self._ws = await connect(session_url(self.url, self.session), max_size=protocol.MAX_DELTA_BYTES,
                                 open_timeout=10, close_timeout=5)
        await self._ws.send(protocol.hello(self.client, self.encoding, self.token))
        first = await asyncio.wait_for(self._ws.recv(), 10)
        if not isinstance(first, str):
            raise protocol.ProtocolError("the server sent a delta before its hello")
        self._take_hello(protocol.parse_server_message(first))
        self.stats.started = self.clock()
        return self

    async def __aexit__(self, *exc):
        # Close first, then collect the receive in flight: cancelling a receive while frames are
        # queued trips an assertion inside websockets ("cannot reset() while queue isn't empty").
        await self._ws.close()
        if self._pending is not None:
            pending, self._pending = self._pending, None
            await asyncio.wait({pending}, timeout=5)
            if not pending.done():
                pending.cancel()
            elif not pending.cancelled():
                pending.exception()  # retrieved: the connection closed under it, as it should

    def _take_hello(self, message):
        if message["type"] != "hello":
            raise protocol.ProtocolError(f"expected the server's hello, got {message['type']}")
        self.hello = message
        self.framebuffer = protocol.Framebuffer(message["width"], message["height"], self.keep_points)
        self.framebuffer_version += 1

    async def send_camera(self, eye, look_at, up, fov):
        self.camera_seq += 1
        now = self.clock()
        self._sent_cameras[self.camera_seq] = now
        if len(self._sent_cameras) > 1024:
            self._sent_cameras.pop(next(iter(self._sent_cameras)))
        await self._ws.send(protocol.camera(self.camera_seq, now * 1000.0, eye, look_at, up, fov))

    async def send_settings(self, **members):
        await self._ws.send(protocol.settings(**members))

    async def switch_scene(self, name: str):
        """The session's scene, by one of the hello's `scenes`; a new hello follows."""
        await self._ws.send(protocol.scene(name))

    async def request_still(self, samples: int):
        """A still of the current view at `samples` per pixel; it comes to on_still()."""
        await self._ws.send(protocol.still(samples))

    def mark_drawn(self, seq: int):
        self.drawn_seq = max(self.drawn_seq, seq)

    async def flush_acks(self):
        target = self.last_applied_seq if self.ack_policy == "decoded" else self.drawn_seq
        if target > self.acked_seq:
            self.acked_seq = target
            await self._ws.send(protocol.ack(target))

    async def receive(self, until: float | None = None, lock=None):
        """Receives until `until` (a clock value) or the connection closes."""
        try:
            while until is None or self.clock() < until:
                timeout = None if until is None else max(0.0, until - self.clock())
                message = await self.next_message(timeout)
                if message is None:
                    break
                if isinstance(message, bytes) and protocol.is_still(message):
                    self.on_still(protocol.decode_still(message))
                elif isinstance(message, bytes):
                    self._take_delta(message, lock)
                    await self.flush_acks()
                else:
                    parsed = protocol.parse_server_message(message)
                    if parsed["type"] == "stats":
                        self.server_stats = parsed
                    if parsed["type"] == "hello":
                        if lock:
                            with lock:
                                self._take_hello(parsed)
                        else:
                            self._take_hello(parsed)
                    self.on_text(parsed)
        except ConnectionClosed as e:
            self.stats.close_code = e.rcvd.code if e.rcvd else 1006
            raise

    async def next_message(self, timeout):
        """The next message, or None after `timeout` seconds. A receive that times out is kept
        for the next call rather than cancelled: cancelling one mid-message breaks the socket."""
        if self._pending is None:
            self._pending = asyncio.ensure_future(self._ws.recv())
        done, _ = await asyncio.wait({self._pending}, timeout=timeout)
        if not done:
            return None
        task, self._pending = self._pending, None
        return task.result()

    def _take_delta(self, data: bytes, lock):
        deferred = self.recorded is not None and not self.apply_deltas
        delta = protocol.decode_delta(data, payload=not deferred, geometry=self.framebuffer.keep_points)
        if self.recorded is not None:
            self.recorded.append(data)
        now = self.clock()
        if deferred:
            written = protocol.raw_payload_bytes(delta.width, delta.height, delta.tile_size, delta.tiles) // 3
        elif lock:
            with lock:
                written = self.framebuffer.apply(delta)
        else:
            written = self.framebuffer.apply(delta)
        self.framebuffer_version += 1
        self.last_applied_seq = delta.sequence
        self.last_encoding = delta.encoding
        s = self.stats
        s.deltas += 1
        s.pixels += written
        s.bytes += len(data)
        if self._last_delta_time is not None:
            s.intervals_ms.append((now - self._last_delta_time) * 1000.0)
        self._last_delta_time = now
        latency = None
        oldest = self._sent_cameras.get(delta.oldest_camera_sequence) if delta.oldest_camera_sequence else None
        if oldest is not None:
            s.oldest_ages_ms.append((now - oldest) * 1000.0)
        for seq in [q for q in self._sent_cameras if q < delta.oldest_camera_sequence]:
            del self._sent_cameras[seq]
        if delta.camera_sequence > self.reflected_seq:
            self.reflected_seq = delta.camera_sequence
            sent = self._sent_cameras.get(delta.camera_sequence)
            if sent is not None:
                latency = (now - sent) * 1000.0
                s.latencies_ms.append(latency)
        s.timeline.append((now - s.started, written, latency))
        self.on_framebuffer()


def encoding_text(encoding: str | None, link: dict) -> str:
    """A delta's encoding as the viewers and frameless-load show it: with the quality the server
    chose when it is JPEG (stats.link.jpeg_quality)."""
    if encoding == "jpeg" and link.get("jpeg_quality"):
        return f"jpeg q{link['jpeg_quality']}"
    return encoding or "-"


def percentile(values, q):
    """The q-quantile (0..1) by nearest rank; None for no values."""
    if not values:
        return None
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, int(round(q * (len(ordered) - 1)))))]

"""An emulated network link for the benchmarks: a TCP proxy on loopback that gives each direction
a bottleneck rate, a one-way delay of RTT/2 and a bottleneck buffer, as a home link or a link
to another continent would (the kernel's netem is not available on these machines).

Bytes read from one side queue at the bottleneck, leave it one MTU-sized packet at a time at the
link's rate, and arrive at the other side a one-way delay later. When the bottleneck's buffer is
full the proxy stops reading, and when the far side stops reading the link stops delivering, so
TCP's own backpressure reaches the sender as it would through a real bottleneck; a sender that
keeps more in flight than the link holds sees its bytes wait in the buffer, not vanish.

    frameless-load URL --link 20/5/50      # 20 Mbit/s down, 5 up, 50 ms round trip
    python -m frameless_client.link 20/5/50 --self-test
"""
from __future__ import annotations

import argparse
import asyncio
import collections
import dataclasses
import ipaddress
import json
import sys
import time

MTU = 1500


@dataclasses.dataclass(frozen=True)
class LinkSpec:
    down_mbit: float   # server to client
    up_mbit: float     # client to server
    rtt_ms: float
    buffer_bdp: float = 1.0  # the bottleneck buffer of each direction, in bandwidth-delay products

    @staticmethod
    def parse(text: str) -> "LinkSpec":
        """'DOWN/UP/RTT' in Mbit/s, Mbit/s and ms, e.g. '20/5/50'."""
        parts = text.split("/")
        try:
            down, up, rtt = (float(p) for p in parts)
        except ValueError:
            raise ValueError(f"a link is DOWN/UP/RTT (Mbit/s, Mbit/s, ms), e.g. 20/5/50, not {text!r}") from None
        if not (0.01 <= down <= 10000 and 0.01 <= up <= 10000 and 0 <= rtt <= 10000):
            raise ValueError(f"link {text}: rates must be in [0.01, 10000] Mbit/s and the RTT in [0, 10000] ms")
        return LinkSpec(down, up, rtt)

    def __str__(self):
        return f"{self.down_mbit:g}/{self.up_mbit:g}/{self.rtt_ms:g}"

    def buffer_bytes(self, mbit: float) -> int:
        """One direction's bottleneck buffer: buffer_bdp of its bandwidth-delay product, at least
        a few packets."""
        return max(4 * MTU, int(self.buffer_bdp * mbit * 1e6 / 8 * self.rtt_ms / 1000))

    def as_json(self):
        return {"down_mbit": self.down_mbit, "up_mbit": self.up_mbit, "rtt_ms": self.rtt_ms,
                "buffer_bytes_down": self.buffer_bytes(self.down_mbit),
                "buffer_bytes_up": self.buffer_bytes(self.up_mbit)}


class Sink:
    """One connection's end of a direction: what the bottleneck let through, on the wire for the
    one-way delay, then written to that connection's far side."""

    def __init__(self, direction: "Direction"):
        self.direction = direction
        self.wire = collections.deque()  # (arrival time, packet); (None, b"") ends it
        self.on_wire = 0
        self.changed = asyncio.Event()

    async def write_to(self, writer: asyncio.StreamWriter):
        loop = asyncio.get_running_loop()
        try:
            while True:
                while not self.wire:
                    self.changed.clear()
                    await self.changed.wait()
                arrival, packet = self.wire[0]
                if arrival is None:
                    break
                if arrival > loop.time():
                    await asyncio.sleep(arrival - loop.time())
                # Everything that has arrived by now goes in one write.
                now = loop.time()
                batch = []
                while self.wire and self.wire[0][0] is not None and self.wire[0][0] <= now:
                    batch.append(self.wire.popleft()[1])
                data = b"".join(batch)
                writer.write(data)
                await writer.drain()  # the far side does not read: the wire stops delivering
                self.on_wire -= len(data)
                self.direction.delivered += len(data)
                self.direction._notify()
        finally:
            try:
                writer.close()
            except Exception:
                pass


class Direction:
    """One direction of the link: readers -> one bottleneck queue -> each connection's wire
    (delay) -> its writer. Several connections may share a Direction: their packets then queue
    at one bottleneck, first come first served, as flows through one home link do."""

    def __init__(self, mbit: float, delay_s: float, buffer_bytes: int, shared: bool = False):
        self.bytes_per_s = mbit * 1e6 / 8
        # Shared, each reader takes one packet of the room at a time and queues behind the
        # others, so packets of several connections arrive interleaved, as at a real bottleneck;
        # alone, it takes all the room at once (fewer wake-ups at high rates).
        self.read_max = MTU if shared else 65536
        self.delay_s = delay_s
        self.buffer_bytes = buffer_bytes
        # What a wire may hold past the bottleneck: its rate times its delay, and 5 ms more
        # (the event loop's own lateness, which would otherwise cost the link its rate).
        self.wire_bytes_max = int(self.bytes_per_s * (delay_s + 0.005)) + 4 * MTU
        self.queue = collections.deque()  # (packet, sink); an empty packet: that reader's end
        self.queued = 0
        self.changed = asyncio.Event()
        self.delivered = 0
        self.closed = False  # no more connections: serialize() returns once the queue is empty

    def _notify(self):
        self.changed.set()

    async def _wait(self):
        self.changed.clear()
        await self.changed.wait()

    async def read_from(self, reader: asyncio.StreamReader, sink: Sink):
        while True:
            while self.queued >= self.buffer_bytes:  # full: stop reading, TCP backs the sender off
                await self._wait()
            data = await reader.read(min(self.read_max, self.buffer_bytes - self.queued))
            if not data:
                self.queue.append((b"", sink))
                self._notify()
                return
            for i in range(0, len(data), MTU):
                packet = data[i:i + MTU]
                self.queue.append((packet, sink))
                self.queued += len(packet)
            self._notify()
            if self.read_max == MTU:
                await asyncio.sleep(0)  # the next reader's turn

    async def serialize(self):
        """The bottleneck: a packet leaves at the link's rate, on an absolute schedule (asyncio's
        sleeps are coarse; a late wake-up sends what was due together)."""
        loop = asyncio.get_running_loop()
        next_free = loop.time()
        while True:
            while not self.queue or self.queue[0][1].on_wire >= self.wire_bytes_max:
                if self.closed and not self.queue:
                    return
                await self._wait()
                next_free = max(next_free, loop.time())
            # Every packet due by now goes at once (one wake-up of the writers for them all).
            now = loop.time()
            start = max(next_free, now - 0.002)
            moved = 0
            while self.queue and self.queue[0][1].on_wire < self.wire_bytes_max:
                packet, sink = self.queue[0]
                if not packet:  # a reader's end: after what it sent, its writer closes
                    self.queue.popleft()
                    sink.wire.append((None, b""))
                    sink.changed.set()
                    continue
                depart = start + len(packet) / self.bytes_per_s
                if depart > now + 0.001 and moved:
                    break
                if depart > now + 0.001:
                    await asyncio.sleep(depart - now)
                    now = loop.time()
                self.queue.popleft()
                self.queued -= len(packet)
                sink.wire.append((depart + self.delay_s, packet))
                sink.on_wire += len(packet)
                sink.changed.set()
                start = next_free = depart
                moved += 1
            self._notify()


class Link:
    """The proxy: listens on 127.0.0.1, forwards each connection to target (loopback only). Each
    connection has a link of its own, or with shared=True all share one: one bottleneck each
    way, as the devices of one home share its line."""

    def __init__(self, spec: LinkSpec, target_host: str, target_port: int, shared: bool = False):
        if not ipaddress.ip_address(target_host if target_host != "localhost" else "127.0.0.1").is_loopback:
            raise ValueError(f"the link emulator forwards to loopback only, not {target_host}")
        self.spec, self.target, self.shared = spec, (target_host, target_port), shared
        self.server = None
        self.port = None
        self.connections = 0
        self.tasks = set()
        self.directions = None  # (up, down) when shared

    def _directions(self):
        half = self.spec.rtt_ms / 2000
        return (Direction(self.spec.up_mbit, half, self.spec.buffer_bytes(self.spec.up_mbit), self.shared),
                Direction(self.spec.down_mbit, half, self.spec.buffer_bytes(self.spec.down_mbit), self.shared))

    async def start(self):
        if self.shared:
            self.directions = self._directions()
            for d in self.directions:
                t = asyncio.ensure_future(d.serialize())
                self.tasks.add(t)
        self.server = await asyncio.start_server(self._connection, "127.0.0.1", 0)
        self.port = self.server.sockets[0].getsockname()[1]
        return self

    async def stop(self):
        if self.server:
            self.server.close()
        for t in list(self.tasks):
            t.cancel()
        await asyncio.gather(*self.tasks, return_exceptions=True)

    async def _connection(self, client_reader, client_writer):
        self.connections += 1
        try:
            server_reader, server_writer = await asyncio.open_connection(*self.target)
        except OSError:
            client_writer.close()
            return
        own = self.directions is None
        up, down = self._directions() if own else self.directions
        up_sink, down_sink = Sink(up), Sink(down)
        parts = [up.read_from(client_reader, up_sink), up_sink.write_to(server_writer),
                 down.read_from(server_reader, down_sink), down_sink.write_to(client_writer)]
        if own:
            parts += [up.serialize(), down.serialize()]
        tasks = [asyncio.ensure_future(p) for p in parts]
        self.tasks.update(tasks)
        try:
            await asyncio.wait(tasks[:4], return_when=asyncio.FIRST_EXCEPTION)  # not the serializers: they never end
            # Either side closing ends the connection once what is on the wire has arrived.
            await asyncio.wait([tasks[1], tasks[3]], timeout=self.spec.rtt_ms / 1000 + 5,
                               return_when=asyncio.FIRST_COMPLETED)
        finally:
            for t in tasks:
                t.cancel()
            await asyncio.gather(*tasks, return_exceptions=True)
            self.tasks.difference_update(tasks)
            for w in (client_writer, server_writer):
                try:
                    w.close()
                except Exception:
                    pass


async def self_test(spec: LinkSpec, seconds: float = 2.0) -> dict:
    """The link measured as a client would see it: the round trip of one-byte pings, and the
    delivery rate of a bulk transfer each way, against what it was configured to. Each test
    connection's first line says what the far side does: echo, send N bytes, or take N bytes."""
    async def far_side(reader, writer):
        try:
            mode, n = (await reader.readline()).decode().split()
            n = int(n)
            if mode == "echo":
                for _ in range(n):
                    writer.write(await reader.readexactly(1))
                    await writer.drain()
            elif mode == "send":
                writer.write(b"x" * n)
                await writer.drain()
            elif mode == "take":
                while n > 0:
                    chunk = await reader.read(min(n, 1 << 20))
                    if not chunk:
                        return
                    n -= len(chunk)
                writer.write(b"k")
                await writer.drain()
        except (asyncio.IncompleteReadError, ConnectionError):
            pass
        finally:
            writer.close()

    async def connect(first_line):
        reader, writer = await asyncio.open_connection("127.0.0.1", link.port)
        writer.write(first_line.encode())
        await writer.drain()
        return reader, writer

    far = await asyncio.start_server(far_side, "127.0.0.1", 0)
    link = await Link(spec, "127.0.0.1", far.sockets[0].getsockname()[1]).start()
    try:
        reader, writer = await connect("echo 10\n")
        rtts = []
        for _ in range(10):
            t = time.monotonic()
            writer.write(b"p")
            await writer.drain()
            await reader.readexactly(1)
            rtts.append((time.monotonic() - t) * 1000)
        writer.close()
        # Down: the arrival of seconds' worth at the configured rate, timed from its first byte.
        n = int(spec.down_mbit * 1e6 / 8 * seconds)
        reader, writer = await connect(f"send {n}\n")
        got = len(await reader.readexactly(1))
        first = time.monotonic()
        while got < n:
            chunk = await reader.read(n - got)
            if not chunk:
                break
            got += len(chunk)
        down = (got - 1) * 8 / (time.monotonic() - first) / 1e6
        writer.close()
        # Up: seconds' worth pushed, timed to the far side's answer, less the answer's own trip
        # and the first packet's (its round trip, a packet each way at each rate).
        m = int(spec.up_mbit * 1e6 / 8 * seconds)
        reader, writer = await connect(f"take {m}\n")
        t = time.monotonic()
        writer.write(b"q" * m)
        await writer.drain()
        await reader.readexactly(1)
        fixed = spec.rtt_ms / 1000 + MTU * 8 / (spec.up_mbit * 1e6) + 8 / (spec.down_mbit * 1e6)
        up = m * 8 / (time.monotonic() - t - fixed) / 1e6
        writer.close()
    finally:
        await link.stop()
        far.close()
    return {"link": spec.as_json(), "rtt_ms_min": min(rtts), "rtt_ms_median": sorted(rtts)[len(rtts) // 2],
            "down_mbit": down, "up_mbit": up,
            "rtt_error": min(rtts) / spec.rtt_ms - 1 if spec.rtt_ms else None,
            "down_error": down / spec.down_mbit - 1, "up_error": up / spec.up_mbit - 1}


def main(argv=None) -> int:
    a = argparse.ArgumentParser(prog="python -m frameless_client.link", description=__doc__.splitlines()[0])
    a.add_argument("link", help="DOWN/UP/RTT in Mbit/s, Mbit/s, ms, e.g. 20/5/50")
    a.add_argument("--self-test", action="store_true", help="measure the link's RTT and rates and print them as JSON")
    a.add_argument("--target", help="HOST:PORT to forward to (loopback), serving until interrupted")
    o = a.parse_args(argv)
    try:
        spec = LinkSpec.parse(o.link)
    except ValueError as e:
        a.error(str(e))
    if o.self_test:
        print(json.dumps(asyncio.run(self_test(spec)), indent=1))
        return 0
    if not o.target:
        a.error("give --self-test or --target HOST:PORT")
    host, _, port = o.target.rpartition(":")

    async def serve():
        link = await Link(spec, host, int(port)).start()
        print(f"link {spec} on 127.0.0.1:{link.port} -> {o.target}", flush=True)
        await asyncio.Event().wait()

    try:
        asyncio.run(serve())
    except KeyboardInterrupt:
        pass
    return 0


if __name__ == "__main__":
    sys.exit(main())

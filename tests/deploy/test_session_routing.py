"""Many sessions across machines: Debian's real nginx, from deploy/nginx/frameless.conf.template,
routes by session name over three `frameless serve` backends on loopback. Every client of a
session must reach the backend that holds its View; a backend going away moves only its own
sessions. Each backend renders a different default width, so a client's hello says which backend
it reached."""
import asyncio
import ssl

import numpy as np
import pytest
from websockets.asyncio.client import connect

from frameless_client import protocol as p
from service_fixtures import LiveServer
from nginx_proxy import nginx_in_front, self_signed

WIDTHS = (96, 80, 64)  # backend i renders WIDTHS[i] x 48 by default
NAMES = [f"team-{i:02d}" for i in range(24)]


@pytest.fixture
def routed(tmp_path):
    """(wss URL, TLS context, backends) with nginx in front of three servers."""
    cert, key = self_signed(tmp_path)
    backends = []
    try:
        for width in WIDTHS:
            # As deployed: nginx bounds each client address, every connection here is nginx's.
            backends.append(LiveServer("--max-connections-per-address", "512", width=width, height=48))
        with nginx_in_front(tmp_path, cert, key, [b.port for b in backends], per_address=200) as proxy:
            yield proxy, ssl.create_default_context(cafile=str(cert)), backends
    finally:
        for b in backends:
            b.stop()


class Viewer:
    def __init__(self, ws, hello):
        self.ws, self.hello = ws, hello
        self.backend = WIDTHS.index(hello["width"])
        self.deltas = 0

    @classmethod
    async def open(cls, url, context, session=None):
        ws = await connect(url + (f"?session={session}" if session else ""), ssl=context, max_size=p.MAX_DELTA_BYTES)
        await ws.send(p.hello())
        hello = p.parse_server_message(await asyncio.wait_for(ws.recv(), 30))
        assert hello["type"] == "hello", hello
        return cls(ws, hello)

    async def receive_until(self, condition, seconds=30):
        """Receives (acking deltas) until condition(message) holds; returns that message."""
        async with asyncio.timeout(seconds):
            while True:
                m = await self.ws.recv()
                if isinstance(m, bytes):
                    d = p.decode_delta(m)
                    self.deltas += 1
                    await self.ws.send(p.ack(d.sequence))
                    message = d
                else:
                    message = p.parse_server_message(m)
                if condition(message):
                    return message


def run(coroutine):
    asyncio.run(asyncio.wait_for(coroutine, 240))


def test_01_each_sessions_clients_land_on_one_backend_and_a_leaving_backend_moves_only_its_sessions(routed):
    proxy, context, backends = routed
    url = proxy.url.replace("https://", "wss://") + "/ws"

    async def go():
        first = [await Viewer.open(url, context, name) for name in NAMES]
        second = [await Viewer.open(url, context, name) for name in NAMES]
        home = {name: a.backend for name, a in zip(NAMES, first)}
        split = [n for n, a, b in zip(NAMES, first, second) if a.backend != b.backend]
        assert not split, f"clients of these sessions reached different backends: {split}"
        counts = np.bincount(list(home.values()), minlength=len(WIDTHS))
        assert all(counts > 0), f"24 sessions over three backends: {counts}"

        # They really share one View: a camera from the first client reaches the second.
        a, b = first[0], second[0]
        cam = a.hello["camera"]
        await a.ws.send(p.camera(1, 0.0, [2.0, 2.0, 5.0], cam["look_at"], cam["up"], cam["fov"]))
        moved = await b.receive_until(lambda m: isinstance(m, dict) and m["type"] == "camera")
        assert moved["eye"] == [2.0, 2.0, 5.0], moved

        # Private sessions (no name) hash on the request id: they spread.
        private = [await Viewer.open(url, context) for _ in range(12)]
        assert len({v.backend for v in private}) >= 2, [v.backend for v in private]
        for v in private:
            await v.ws.close()

        # The backend holding the first session goes away.
        gone = home[NAMES[0]]
        backends[gone].stop()
        for name, a, b in zip(NAMES, first, second):
            if home[name] == gone:
                await a.ws.wait_closed()
                await b.ws.wait_closed()
        # The other backends' clients go on streaming as before.
        staying = [v for v in first if v.backend != gone]
        for v in staying[:4]:
            c = v.hello["camera"]
            await v.ws.send(p.camera(1, 0.0, [c["eye"][0] + 0.1, *c["eye"][1:]], c["look_at"], c["up"], c["fov"]))
            before = v.deltas
            await v.receive_until(lambda m: v.deltas > before)

        # New clients of every session: the survivors' sessions stay where they were (and join
        # the open View), the gone backend's sessions move to the survivors.
        third = [await Viewer.open(url, context, name) for name in NAMES]
        for name, v in zip(NAMES, third):
            if home[name] != gone:
                assert v.backend == home[name], f"{name} moved from backend {home[name]} to {v.backend}"
            else:
                assert v.backend != gone, f"{name} still on the stopped backend"
        moved_home = {name: v.backend for name, v in zip(NAMES, third) if home[name] == gone}
        fourth = [await Viewer.open(url, context, name) for name in moved_home]
        assert [v.backend for v in fourth] == list(moved_home.values()), "a moved session's clients land together too"

        # The operator takes the stopped backend out of the list and reloads nginx: on the
        # consistent ring no session of a listed backend moves (a plain modulo hash would move
        # most of them).
        proxy.reload([b.port for i, b in enumerate(backends) if i != gone])
        placed = {name: v.backend for name, v in zip(NAMES, third)}
        fifth = [await Viewer.open(url, context, name) for name in NAMES]
        moved = [(n, placed[n], v.backend) for n, v in zip(NAMES, fifth) if v.backend != placed[n]]
        assert not moved, f"sessions moved when a backend left the list: {moved}"
        for v in first + second + third + fourth + fifth:
            await v.ws.close()

    run(go())


def test_02_health_checks_and_pages_pass_through(routed):
    proxy, context, backends = routed
    import urllib.request
    https = proxy.url
    with urllib.request.urlopen(https + "/healthz", context=context, timeout=30) as r:
        assert r.status == 200
    with urllib.request.urlopen(https + "/", context=context, timeout=30) as r:
        assert r.status == 200 and b"<html" in r.read().lower()


def test_03_nginx_bounds_each_client_address(tmp_path):
    """Behind the proxy serve sees one address; the proxy's own per-address limit refuses the
    connection past it with 503, and others go on."""
    cert, key = self_signed(tmp_path)
    backend = LiveServer("--max-connections-per-address", "512")
    try:
        with nginx_in_front(tmp_path, cert, key, [backend.port], per_address=4) as proxy:
            url = proxy.url.replace("https://", "wss://") + "/ws"
            context = ssl.create_default_context(cafile=str(cert))

            async def go():
                held = [await Viewer.open(url, context) for _ in range(4)]
                from websockets.exceptions import InvalidStatus
                with pytest.raises(InvalidStatus) as refused:
                    await Viewer.open(url, context)
                assert refused.value.response.status_code == 503
                await held[0].ws.close()
                await held[0].ws.wait_closed()
                # The slot comes back once nginx sees the close.
                async with asyncio.timeout(30):
                    while True:
                        try:
                            held[0] = await Viewer.open(url, context)
                            break
                        except InvalidStatus:
                            await asyncio.sleep(0.05)
                for v in held:
                    await v.ws.close()
            run(go())
    finally:
        backend.stop()

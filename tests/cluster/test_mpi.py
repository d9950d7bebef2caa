"""One session across Open MPI ranks on loopback: rank 0 serves, every rank renders its share of
each View. The picture a client assembles equals the still render (so every rank's chunks came
through), a camera change reaches every rank, a stopped (slow) rank's chunks just age while the
rest stream on, and a dead rank ends the job with one clear message. Every loop is bounded."""
import asyncio
import json
import os
import signal
import subprocess
import time

import numpy as np
import pytest
from PIL import Image
from websockets.asyncio.client import connect

from conftest import BUILD, ROOT
from frameless_client import protocol as p
from mpi_job import MpiServer

W, H = 96, 64


def still_image(tmp_path, camera=None, mode_args=()):
    out = tmp_path / "still.png"
    args = [str(BUILD / "bin" / "frameless"), "render", "-o", str(out), "--width", str(W), "--height", str(H)]
    if camera:
        path = tmp_path / "camera.json"
        path.write_text(json.dumps(camera))
        args += ["--camera", str(path)]
    subprocess.run(args, check=True, capture_output=True)
    return np.asarray(Image.open(out).convert("RGB"))


class Viewer:
    def __init__(self, ws, hello):
        self.ws, self.hello = ws, hello
        self.fb = p.Framebuffer(hello["width"], hello["height"])
        self.deltas = []
        self.texts = []

    @classmethod
    async def open(cls, url):
        ws = await connect(url, max_size=p.MAX_DELTA_BYTES)
        await ws.send(p.hello(encoding="zstd"))
        hello = p.parse_server_message(await asyncio.wait_for(ws.recv(), 30))
        assert hello["type"] == "hello", hello
        return cls(ws, hello)

    async def camera(self, seq, eye):
        c = self.hello["camera"]
        await self.ws.send(p.camera(seq, time.monotonic() * 1000, eye, c["look_at"], c["up"], c["fov"]))

    async def pump_until(self, condition, seconds=60):
        """Applies and acks deltas until condition() holds; False after `seconds`."""
        deadline = time.monotonic() + seconds
        while not condition():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            try:
                m = await asyncio.wait_for(self.ws.recv(), min(left, 0.5))
            except asyncio.TimeoutError:
                continue
            if isinstance(m, bytes):
                d = p.decode_delta(m)
                self.fb.apply(d)
                self.deltas.append(d)
                await self.ws.send(p.ack(d.sequence))
            else:
                self.texts.append(p.parse_server_message(m))
        return True


def run(coroutine):
    return asyncio.run(asyncio.wait_for(coroutine, 240))


@pytest.mark.parametrize("ranks,mode", [(2, "frameless"), (3, "frameless"), (2, "sync"), (3, "sync")])
def test_01_the_picture_assembled_from_every_rank_equals_the_still_render(tmp_path, ranks, mode):
    want = still_image(tmp_path)
    job = MpiServer(ranks, "--mode", mode)
    try:
        assert f"{ranks} render threads on {ranks} MPI ranks" in job.url_line, job.url_line

        async def go():
            v = await Viewer.open(job.ws)
            equal = await v.pump_until(lambda: np.array_equal(v.fb.pixels, want))
            differing = int((v.fb.pixels != want).any(axis=2).sum())
            if mode == "sync":
                # A frame's jobs go to whichever rank takes the next ticket first, and the front
                # may finish the first frame before the others have heard of the View (it does
                # not wait for them). Later frames find them ready: move the camera a little,
                # frame after frame (at most 20), until another rank has taken a job.
                c = v.hello["camera"]
                for seq in range(1, 21):
                    if job.metrics()["frameless_mpi_pixels_received_total"] > 0:
                        break
                    await v.camera(seq, [c["eye"][0] + 0.01 * seq, c["eye"][1], c["eye"][2]])
                    await v.pump_until(lambda: v.deltas[-1].oldest_camera_sequence == seq, seconds=30)
            await v.ws.close()
            return equal, differing
        equal, differing = run(go())
        assert equal, f"{differing} of {W * H} pixels still differ from the still render after 60 s"
        m = job.metrics()
        share = (ranks - 1) / ranks * W * H
        assert m["frameless_mpi_ranks"] == ranks
        if mode == "frameless":  # each rank's chunks of the static partition, at least once
            assert m["frameless_mpi_pixels_received_total"] >= 0.9 * share, m
        else:  # the other ranks took jobs from the shared counter
            assert m["frameless_mpi_pixels_received_total"] > 0, m
        assert m["frameless_mpi_batches_dropped_total"] == 0, m
    finally:
        assert job.stop() == 0, job.process.stderr.read()


@pytest.mark.parametrize("mode", ["frameless", "sync"])
def test_02_a_camera_change_reaches_every_rank(tmp_path, mode):
    job = MpiServer(3, "--mode", mode)
    try:
        async def go():
            v = await Viewer.open(job.ws)
            c = v.hello["camera"]
            moved = {"eye": [c["eye"][0] + 0.6, c["eye"][1] + 0.2, c["eye"][2]], "look_at": c["look_at"], "up": c["up"],
                     "fov": c["fov"]}
            want = still_image(tmp_path, moved)
            await v.camera(1, moved["eye"])
            equal = await v.pump_until(lambda: np.array_equal(v.fb.pixels, want))
            # Chunks whose old pixels looked alike may still be finishing: every chunk's last
            # update says camera 1, so the deltas end on one all of whose tiles reflect it.
            settled = await v.pump_until(lambda: v.deltas[-1].oldest_camera_sequence == 1)
            await v.ws.close()
            return equal, settled, v, want
        equal, settled, v, want = run(go())
        assert equal, "every rank's chunks show the new camera"
        assert settled and v.deltas[-1].camera_sequence == 1, v.deltas[-1]
        assert np.array_equal(v.fb.pixels, want), "and nothing older came after"

    finally:
        assert job.stop() == 0


def test_03_a_stopped_rank_only_ages_its_own_chunks_and_catches_up(tmp_path):
    job = MpiServer(2)
    rank1 = job.rank_pid(1)
    try:
        async def go():
            v = await Viewer.open(job.ws)
            assert await v.pump_until(lambda: np.array_equal(v.fb.pixels, still_image(tmp_path)))
            c = v.hello["camera"]
            moved = {"eye": [c["eye"][0] - 0.5, c["eye"][1], c["eye"][2]], "look_at": c["look_at"], "up": c["up"],
                     "fov": c["fov"]}
            want = still_image(tmp_path, moved)
            os.kill(rank1, signal.SIGSTOP)  # a rank that stalls (a busy node, a long GC, a slow link)
            try:
                await v.camera(1, moved["eye"])
                before = len(v.deltas)
                # The front's own chunks arrive with the new camera; rank 1's keep the old one.
                assert await v.pump_until(lambda: any(d.camera_sequence == 1 for d in v.deltas[before:]))
                # Until the front's own thread has finished its pixels and rests.
                assert await v.pump_until(lambda: job.metrics()["frameless_render_threads_resting"] == 1, seconds=30)
                matching = lambda: (v.fb.pixels == want).all(axis=2).mean()
                assert await v.pump_until(lambda: matching() > 0.3, seconds=30), matching()
                same = matching()
                assert same < 0.8, f"the front's half is the new picture, rank 1's ages ({same:.2f} matches)"
                assert all(d.oldest_camera_sequence == 0 or d.camera_sequence == 1 for d in v.deltas[before:])
            finally:
                os.kill(rank1, signal.SIGCONT)
            equal = await v.pump_until(lambda: np.array_equal(v.fb.pixels, want))
            await v.ws.close()
            return equal
        assert run(go()), "once it runs again the picture completes"
    finally:
        assert job.stop() == 0


def test_04_a_dead_rank_ends_the_job_with_one_clear_message():
    job = MpiServer(3)
    try:
        os.kill(job.rank_pid(2), signal.SIGKILL)
        code = job.process.wait(timeout=60)
        err = job.process.stderr.read()
        assert code != 0, "the job fails"
        assert "rank 2" in err and "signal 9" in err, err
    finally:
        job.kill()


def test_05_sync_frames_complete_with_every_ranks_jobs_and_keep_completing_while_the_camera_moves(tmp_path):
    """Each frame's jobs come from one fetch-and-op counter every rank takes from: frames
    complete (every job of each arrived), the front's stats count the other ranks' pixels, and a
    steered session keeps finishing frames."""
    job = MpiServer(3, "--mode", "sync")
    try:
        async def go():
            v = await Viewer.open(job.ws)
            c = v.hello["camera"]
            for seq in range(1, 11):
                await v.camera(seq, [c["eye"][0] + 0.05 * seq, c["eye"][1], c["eye"][2]])
                assert await v.pump_until(lambda: v.deltas and v.deltas[-1].camera_sequence == seq, seconds=30), seq
            await v.ws.close()
        run(go())
        m = job.metrics()
        assert m["frameless_pixels_updated_total"] >= 11 * W * H, m["frameless_pixels_updated_total"]
    finally:
        assert job.stop() == 0


def test_06_mpi_refuses_more_sessions_than_its_ticket_window(run_frameless):
    r = run_frameless("serve", "--mpi", "--max-sessions", "5000", "--port", "0")
    assert r.returncode == 2 and "--max-sessions is at most 2048" in r.stderr, r.stderr


def test_07_the_load_tool_reports_every_ranks_render_rate_and_the_fronts_network_cost(tmp_path):
    job = MpiServer(2)
    try:
        out = tmp_path / "load.json"
        r = subprocess.run([str(ROOT / ".venv" / "bin" / "frameless-load"), job.ws, "--clients", "1",
                            "--duration", "3", "--motion", "orbit", "--json", str(out)],
                           capture_output=True, text=True, timeout=120)
        assert r.returncode == 0, r.stdout + r.stderr
        server = json.loads(out.read_text())["server"]
        assert server["mpi_ranks"] == 2 and server["render_pixels_per_s"] > 0, server
        assert server["mpi_pixels_received_per_s"] > 0, server
        # Each pixel travels as its display word and its last sample (28 bytes), plus headers.
        assert 28 <= server["mpi_bytes_per_received_pixel"] < 40, server
        assert "on 2 MPI ranks" in r.stdout
    finally:
        assert job.stop() == 0

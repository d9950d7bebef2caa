"""The browser client end to end in headless Chromium (SwiftShader WebGL2): it converges to
the image `frameless render` makes of the same camera, and dragging the mouse steers the
camera, whose new sequence the deltas then reflect."""
import json
import pathlib
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from conftest import BUILD, ROOT
from service_fixtures import LiveServer

W, H = 160, 120
# Tolerance: the canvas samples the texture at texel centres, so only rounding in SwiftShader's
# filtering separates it from the PNG: mean channel difference at most 1/255, and no more than
# 0.5% of pixels off by more than 8/255.
MEAN_TOLERANCE, PIXEL_THRESHOLD, PIXEL_FRACTION = 1.0, 8, 0.005


def run_page_script(script, url, *args, timeout=120):
    """Runs tests/browser/SCRIPT against the page at url; returns its last JSON line, which must
    report no page errors."""
    r = subprocess.run(["node", str(pathlib.Path(__file__).with_name(script)), url, *map(str, args)],
                       capture_output=True, text=True, timeout=timeout, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout.strip().splitlines()[-1])
    assert not result["problems"], result["problems"]
    return result


@pytest.fixture
def chromium():
    if not shutil.which("chromium") or not (ROOT / "node_modules" / "playwright-core").is_dir():
        pytest.fail("chromium or playwright-core missing: run deploy/install-deps.sh")


def test_01_viewer_converges_to_the_still_image_and_the_mouse_steers(chromium, tmp_path):
    server = LiveServer(width=W, height=H)
    try:
        r = subprocess.run(["node", str(pathlib.Path(__file__).with_name("drive_viewer.mjs")), server.http + "/?scale=server",
                            str(tmp_path)], capture_output=True, text=True, timeout=180, cwd=ROOT)
    finally:
        server.stop()
    assert r.returncode == 0, r.stderr
    result = json.loads(r.stdout.strip().splitlines()[-1])
    assert not result["problems"], result["problems"]
    assert result["streaming"], f"no deltas reached the page: {result['before']}"
    assert result["converged"], "the canvas never stopped changing"
    assert (result["before"]["width"], result["before"]["height"]) == (W, H)

    still = tmp_path / "still.png"
    subprocess.run([str(BUILD / "bin" / "frameless"), "render", "-o", str(still), "--width", str(W), "--height",
                    str(H)], check=True, capture_output=True)
    want = np.asarray(Image.open(still).convert("RGB")).astype(int)
    got = np.asarray(Image.open(tmp_path / "before.png").convert("RGB")).astype(int)
    assert got.shape == want.shape
    diff = np.abs(got - want)
    over = (diff.max(axis=2) > PIXEL_THRESHOLD).mean()
    assert diff.mean() <= MEAN_TOLERANCE and over <= PIXEL_FRACTION, \
        f"canvas vs render: mean {diff.mean():.3f}/255, {over:.2%} of pixels over {PIXEL_THRESHOLD}/255"

    after = result["after"]
    assert after["cameraSeq"] > 0, "dragging sent camera updates"
    assert after["reflectedSeq"] >= after["cameraSeq"], "deltas reflect the newest camera"
    moved = np.asarray(Image.open(tmp_path / "after.png").convert("RGB")).astype(int)
    assert np.abs(moved - got).mean() > 2, "the image changed after the drag"
    assert after["latencies"], "camera-to-pixel latency was measured"
    hud = result["hud"]
    assert float(hud["hud-link-rate"]) > 0 and float(hud["hud-link-rtt"]) >= 0, hud
    assert "/" in hud["hud-link-flight"] and hud["hud-encoding"] in ("raw", "zstd", "jpeg"), hud


class PageStates:
    """The page's connection states as reconnect_viewer.mjs prints them, read as they come."""

    def __init__(self, process):
        import queue
        import threading
        self.process, self.lines, self.seen = process, queue.Queue(), []
        threading.Thread(target=lambda: [self.lines.put(line) for line in process.stdout], daemon=True).start()

    def wait_for(self, what, condition, timeout=60):
        """The first state from now on for which condition holds (fails after timeout seconds)."""
        import queue
        import time
        deadline = time.monotonic() + timeout
        while (left := deadline - time.monotonic()) > 0:
            try:
                line = self.lines.get(timeout=left)
            except queue.Empty:
                break
            if line.startswith("{"):
                state = json.loads(line)
                self.seen.append((state["t"], state.get("connection"), state.get("deltas", 0)))
                if condition(state):
                    return state
        pytest.fail(f"the page never {what} within {timeout} s: {self.seen[-40:]}")


def test_02_the_page_reconnects_after_the_server_restarts(chromium, tmp_path):
    """A page in a shared session: each step waits for the page to get there (streaming,
    noticing the loss, streaming again), never a fixed time. The overlay keeps the close that
    ended the stream (1001, the server shutting down) while its retries find no server."""
    import socket
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    serve = [str(BUILD / "bin" / "frameless"), "serve", "--port", str(port), "--width", "64", "--height", "48",
             "--threads", "2"]
    server = subprocess.Popen(serve, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    viewer = subprocess.Popen(["node", str(pathlib.Path(__file__).with_name("reconnect_viewer.mjs")),
                               f"http://127.0.0.1:{port}/?session=shared", "150"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True, cwd=ROOT)
    states = PageStates(viewer)
    try:
        states.wait_for("streamed", lambda s: s.get("connection") == "streaming" and s.get("deltas", 0) > 0)
        server.terminate()
        server.wait(timeout=15)
        down = states.wait_for("noticed the server going away", lambda s: s.get("connection") == "connecting")
        # It says so over the dimmed, stale picture, with the close code and a retry countdown.
        counting = states.wait_for("showed the retry countdown", lambda s: "retrying in" in (s.get("offline") or ""))
        assert counting["dimmed"] and counting["offline"].startswith("disconnected (1001"), counting
        print("overlay:", counting["offline"])
        refused = states.wait_for("tried again and found no server",
                                  lambda s: "does not answer" in (s.get("offline") or ""))
        assert refused["offline"].startswith("disconnected (1001 server shutting down)"), refused
        server = subprocess.Popen(serve, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        # The restarted server's View renders (and, converged, rests): its deltas reach the page.
        back = states.wait_for("streamed again", lambda s: s.get("connection") == "streaming" and
                               s.get("deltas", 0) > down.get("deltas", 0))
        assert back["offline"] is None and not back["dimmed"], back
        viewer.stdin.write("stop\n")
        viewer.stdin.flush()
        viewer.wait(timeout=60)
    finally:
        if viewer.poll() is None:
            viewer.kill()
        server.terminate()
        server.wait(timeout=15)
    assert viewer.returncode == 0, viewer.stderr.read()


def test_03_the_page_passes_the_servers_token_on(chromium):
    token = "browser-token-0123456789"
    server = LiveServer("--token", token, width=64, height=48)
    try:
        def open_page(url):
            r = subprocess.run(["node", str(pathlib.Path(__file__).with_name("stream_once.mjs")), url],
                               capture_output=True, text=True, timeout=120, cwd=ROOT)
            assert r.returncode == 0, r.stderr
            return json.loads(r.stdout.strip().splitlines()[-1])
        with_token = open_page(f"{server.http}/?token={token}&session=t")
        assert with_token["streaming"] and not with_token["problems"], with_token
        assert "token" not in with_token["location"] and "session=t" in with_token["location"], with_token
        assert with_token["offline"] is None, with_token
        # Without it the server closes with 1008, and the page says so at once and stops trying.
        without = open_page(f"{server.http}/")
        assert not without["streaming"] and without["refused"], f"no token, no stream: {without}"
        assert without["offline"] == "refused by the server (1008 a valid token is needed (URL token= or hello " \
                                     "token)): not retrying", without
    finally:
        server.stop()


def test_05_the_pages_webgl2_warp_equals_the_reference(chromium, tmp_path):
    """js/warp.js in the page, on SwiftShader, gives what warp.py gives (PROTOCOL.md, "Warping"):
    exactly at the camera the points were traced with; elsewhere but for float rounding at pixel
    boundaries, and the holes' push-pull means within one 8-bit step."""
    import base64
    import sys
    sys.path.insert(0, str(ROOT / "tests" / "client"))
    from test_gl_warp import CAMERA, orbited, scene_points
    from frameless_client import warp

    w, h = 96, 64
    colour, points = scene_points(CAMERA, w, h)
    cameras = [orbited(CAMERA, d) for d in (0, 3, -7, 15)]
    page_cameras = [{"eye": c["eye"], "lookAt": c["look_at"], "up": c["up"], "fov": c["fov"]} for c in cameras]
    (tmp_path / "in.json").write_text(json.dumps({
        "width": w, "height": h, "colour": base64.b64encode(colour.tobytes()).decode(),
        "points": base64.b64encode(points.astype("<f4").tobytes()).decode(), "cameras": page_cameras}))
    server = LiveServer(width=W, height=H)
    try:
        r = subprocess.run(["node", str(pathlib.Path(__file__).with_name("warp_in_page.mjs")), server.http + "/",
                            str(tmp_path / "in.json"), str(tmp_path / "out.json")],
                           capture_output=True, text=True, timeout=120, cwd=ROOT)
    finally:
        server.stop()
    assert r.returncode == 0, r.stderr
    result = json.loads((tmp_path / "out.json").read_text())
    assert not result["problems"], result["problems"]
    assert result["pushPull"], "SwiftShader renders to float textures (EXT_color_buffer_float): step 3 as the reference"
    for camera, encoded in zip(cameras, result["outputs"]):
        got = np.frombuffer(base64.b64decode(encoded), dtype=np.uint8).reshape(h, w, 3)
        want = warp.warp(colour, points, camera)
        differs = np.any(got != want, axis=2)
        assert differs.mean() <= 0.005, f"{camera['eye']}: {differs.sum()} of {w * h} pixels differ, " \
                                        f"e.g. at {np.argwhere(differs)[:5].tolist()}"
        holes = ~np.isfinite(warp.splat(colour, points, camera)[1])
        assert np.abs(got.astype(int) - want)[holes].max(initial=0) <= 1, "the holes' push-pull means"
        if camera == cameras[0]:
            assert not differs.any(), "at the traced camera the warp gives the image back exactly"


def test_06_the_mouse_orbits_as_orbit_controls_do_and_home_and_f_work(chromium):
    """Dragging down lifts the eye; a huge drag stops above the scene's floor; H returns to the
    scene's own camera; F looks at the scene's centre (camera_controls.js, tested in detail, and
    against the desktop's, by tests/client/test_camera_controls.py)."""
    import math
    server = LiveServer(width=96, height=64)
    try:
        result = run_page_script("steer_viewer.mjs", server.http + "/")
    finally:
        server.stop()
    steps, hello = result["steps"], result["hello"]
    assert steps["dragDown"]["eye"][1] > steps["start"]["eye"][1] + 0.05, steps
    bounds = hello["bounds"]
    size = math.dist(bounds["min"], bounds["max"])
    assert steps["dragUpFar"]["eye"][1] >= bounds["min"][1] + 0.01 * size - 1e-6, "the eye stays above the floor"
    # Home is the scene's own camera (the hello's camera is the session's: after the page's own
    # resize, the camera it had dragged to).
    assert steps["home"]["eye"] == pytest.approx(hello["sceneCamera"]["eye"])
    assert steps["home"]["lookAt"] == pytest.approx(hello["sceneCamera"]["look_at"])
    centre = [(a + b) / 2 for a, b in zip(bounds["min"], bounds["max"])]
    assert steps["fit"]["lookAt"] == pytest.approx(centre)
    # Predicting while warping, the page ends on sending the camera it shows (camera_prediction.js).
    assert result["sentAfterStop"] == steps["fit"], (result["sentAfterStop"], steps["fit"])


def test_07_hud_and_panel_never_overlap_and_fit_the_window(chromium):
    server = LiveServer(width=64, height=48)
    try:
        result = run_page_script("layout.mjs", server.http + "/")
    finally:
        server.stop()
    for s in result["sizes"]:
        hud, panel = s["hud"], s["panel"]
        apart = (hud["x"] + hud["width"] <= panel["x"] or panel["x"] + panel["width"] <= hud["x"] or
                 hud["y"] + hud["height"] <= panel["y"] or panel["y"] + panel["height"] <= hud["y"])
        assert apart, f"at {s['width']}x{s['height']} the HUD {hud} and the panel {panel} overlap"
        for name, b in (("HUD", hud), ("panel", panel)):
            assert b["x"] >= 0 and b["y"] >= 0 and b["x"] + b["width"] <= s["width"] and \
                b["y"] + b["height"] <= s["height"], f"the {name} leaves the {s['width']}x{s['height']} window: {b}"


def test_08_the_render_size_follows_the_window(chromium):
    """At the default scale (half the window's pixels) a 600x400 window asks for 300x200, and
    400x200 once it is 800 wide."""
    server = LiveServer(width=64, height=48)
    try:
        result = run_page_script("follow_window.mjs", server.http + "/")
    finally:
        server.stop()
    assert result["first"] == [300, 200], result
    assert result["resized"] == [400, 200], result


def test_09_help_overlay_and_the_panel_by_keys(chromium):
    server = LiveServer(width=64, height=48)
    try:
        result = run_page_script("help_panel.mjs", server.http + "/")
    finally:
        server.stop()
    s = result["steps"]
    assert s["start"] == {"help": False, "panel": True}
    assert s["question"] == {"help": True, "panel": True}, "? opens the help"
    assert s["escape"] == {"help": False, "panel": True}, "Esc closes it"
    assert s["p"] == {"help": False, "panel": False} and s["pAgain"] == {"help": False, "panel": True}, "P toggles the panel"
    assert s["helpButton"]["help"], "the ? button opens the help"
    for words in ("Home or H", "fit the scene", "orbit"):
        assert words in result["helpText"], result["helpText"]


def test_10_save_png_and_copy_camera(chromium, tmp_path):
    """'save PNG' downloads what the canvas shows; 'copy camera' gives the JSON that
    `frameless render --camera` takes, and that renders the view the page shows."""
    server = LiveServer(width=96, height=64)
    try:
        result = run_page_script("stills.mjs", server.http + "/?scale=server", tmp_path)
    finally:
        server.stop()
    assert result["suggested"].endswith("-96x64.png"), result["suggested"]
    saved = Image.open(tmp_path / "saved.png")
    assert saved.size == tuple(result["canvas"]) == (96, 64)
    camera = json.loads(result["copied"])
    assert set(camera) == {"eye", "look_at", "up", "fov"}
    out = tmp_path / "render.png"
    subprocess.run([str(BUILD / "bin" / "frameless"), "render", "-o", str(out), "--width", "96", "--height", "64",
                    "--camera", result["copied"]], check=True, capture_output=True)
    got = np.asarray(saved.convert("RGB")).astype(int)
    want = np.asarray(Image.open(out).convert("RGB")).astype(int)
    assert np.abs(got - want).mean() <= MEAN_TOLERANCE, "the saved PNG is the view the copied camera renders"


def test_11_the_scene_picker_switches_scenes_and_render_still_saves_the_servers_still(chromium, tmp_path):
    """Served a folder, the page offers its scenes; picking one switches the session (Home then
    returns to that scene's own camera); "render still" saves the server's still of the view at
    the chosen samples per pixel, which is `frameless render` of that camera."""
    server = LiveServer(str(ROOT / "scenes"), width=96, height=64)
    try:
        result = run_page_script("scenes_and_still.mjs", server.http + "/?scale=server", tmp_path)
    finally:
        server.stop()
    assert not result["pickerHidden"] and result["scenes"][0] == "default" and "knot" in result["scenes"], result
    assert result["after"] == {"scene": "knot", "selected": "knot"}, result
    assert result["homeCamera"]["fov"] == result["sceneCamera"]["fov"], result
    meta = result["still"]["metadata"]
    assert (meta["scene"], meta["samples"], meta["width"], meta["height"]) == ("knot", 4, 96, 64), meta
    assert result["suggested"] == "frameless-knot-96x64-4spp.png", result["suggested"]
    assert "4 spp" in result["status"], result["status"]
    camera = {k: meta["camera"][k] for k in ("eye", "look_at", "up", "fov")}
    out = tmp_path / "render.png"
    subprocess.run([str(BUILD / "bin" / "frameless"), "render", str(ROOT / "scenes" / "knot.json"), "-o", str(out),
                    "--width", "96", "--height", "64", "--spp", "4", "--camera", json.dumps(camera)], check=True,
                   capture_output=True)
    assert np.array_equal(np.asarray(Image.open(tmp_path / "still.png").convert("RGB")),
                          np.asarray(Image.open(out).convert("RGB"))), "the saved still is the render of its camera"
    # The volume's slider spans its values and moves the session's isosurface: the still after it
    # is `frameless render --isovalue` of what the slider sent.
    iso = result["iso"]
    assert iso["slider"]["count"] == 1 and iso["slider"]["min"] < 0.01 and iso["slider"]["max"] > 0.99, iso
    assert iso["slider"]["value"] == 0.5, iso
    # An older message's echo (0.5) came while the move waited for its frame: the move went out.
    assert iso["staleEcho"] == 0.5 and iso["sent"] == 0.3 and abs(iso["taken"] - 0.3) < 1e-6, iso
    meta = iso["still"]["metadata"]
    assert meta["scene"] == "iso" and len(meta["isovalues"]) == 1 and abs(meta["isovalues"][0] - 0.3) < 1e-3, meta
    scenes = result["scenes"]
    one_on, two_on = (scenes[(scenes.index("iso") + k) % len(scenes)] for k in (1, 2))
    assert result["byN"] == {"pickedByN": one_on, "scene": two_on, "selected": two_on}, \
        f"N twice from iso: {result['byN']} (scenes {scenes})"
    camera = {k: meta["camera"][k] for k in ("eye", "look_at", "up", "fov")}
    out = tmp_path / "iso_render.png"
    subprocess.run([str(BUILD / "bin" / "frameless"), "render", str(ROOT / "scenes" / "iso.json"), "-o", str(out),
                    "--width", "96", "--height", "64", "--spp", "1", "--camera", json.dumps(camera),
                    "--isovalue", repr(meta["isovalues"][0])], check=True, capture_output=True)
    shown = np.asarray(Image.open(tmp_path / "iso.png").convert("RGB"))
    assert np.array_equal(shown, np.asarray(Image.open(out).convert("RGB"))), "the still is the render at its isovalue"
    at_scene_value = tmp_path / "iso_05.png"
    subprocess.run([str(BUILD / "bin" / "frameless"), "render", str(ROOT / "scenes" / "iso.json"), "-o",
                    str(at_scene_value), "--width", "96", "--height", "64", "--spp", "1", "--camera", json.dumps(camera)],
                   check=True, capture_output=True)
    assert not np.array_equal(shown, np.asarray(Image.open(at_scene_value).convert("RGB"))), "0.3 is not the scene's 0.5"

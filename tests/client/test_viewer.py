"""frameless-view end to end: its screenshot, headless (EGL) and in a real window under Xvfb,
matches `frameless render` of the same camera; it says clearly when the server is unreachable
and shows the stream once the server comes up."""
import shutil
import socket
import subprocess
import time

import numpy as np
import pytest
from PIL import Image

from conftest import BUILD, ROOT
from service_fixtures import LiveServer

W, H = 160, 120
VIEW = ROOT / ".venv" / "bin" / "frameless-view"
# Tolerance: the window shows one texel per pixel, so only GL rounding may differ from the PNG:
# mean channel difference at most 1/255 and at most 0.5% of pixels off by more than 8/255.
MEAN_TOLERANCE, PIXEL_THRESHOLD, PIXEL_FRACTION = 1.0, 8, 0.005


def still(tmp_path):
    out = tmp_path / "still.png"
    subprocess.run([str(BUILD / "bin" / "frameless"), "render", "-o", str(out), "--width", str(W), "--height", str(H)],
                   check=True, capture_output=True)
    return np.asarray(Image.open(out).convert("RGB")).astype(int)


def expect_matches(shot, want):
    got = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    assert got.shape == want.shape, f"screenshot is {got.shape}, the render {want.shape}"
    diff = np.abs(got - want)
    over = (diff.max(axis=2) > PIXEL_THRESHOLD).mean()
    assert diff.mean() <= MEAN_TOLERANCE and over <= PIXEL_FRACTION, \
        f"screenshot vs render: mean {diff.mean():.3f}/255, {over:.2%} of pixels over {PIXEL_THRESHOLD}/255"


@pytest.fixture
def server():
    s = LiveServer(width=W, height=H)
    yield s
    s.stop()


@pytest.mark.parametrize("warp", [True, False], ids=["warping", "no-warp"])
def test_01_headless_screenshot_matches_the_render(server, tmp_path, warp):
    """Warping (the default: geometry, warped to the camera shown) or not, a still camera shows
    exactly the still image."""
    shot = tmp_path / "shot.png"
    r = subprocess.run([str(VIEW), server.ws, "--headless", "--screenshot", str(shot), "--seconds", "3",
                        *([] if warp else ["--no-warp"])], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    expect_matches(shot, still(tmp_path))


def test_02_window_under_xvfb_matches_the_render(server, tmp_path):
    if not shutil.which("xvfb-run"):
        pytest.fail("xvfb-run missing: run deploy/install-deps.sh")
    shot = tmp_path / "shot.png"
    r = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1280x800x24", str(VIEW), server.ws, "--screenshot",
                        str(shot), "--seconds", "4", "--no-hud"], capture_output=True, text=True, timeout=90)
    assert r.returncode == 0, r.stderr
    assert "connected to" in r.stderr
    expect_matches(shot, still(tmp_path))


def test_02b_a_window_of_another_shape_letterboxes_and_draws_its_hud(server, tmp_path):
    """A 320x120 window shows the 160x120 image whole in its middle between dark bars, and the
    HUD over the image's top-left corner."""
    if not shutil.which("xvfb-run"):
        pytest.fail("xvfb-run missing: run deploy/install-deps.sh")
    want = still(tmp_path)
    shots = {}
    for hud in (False, True):
        shot = tmp_path / f"shot-{hud}.png"
        r = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1280x800x24", str(VIEW), server.ws, "--screenshot",
                            str(shot), "--seconds", "4", "--size", "320x120", *([] if hud else ["--no-hud"])],
                           capture_output=True, text=True, timeout=90)
        assert r.returncode == 0, r.stderr
        shots[hud] = np.asarray(Image.open(shot).convert("RGB")).astype(int)
    plain = shots[False]
    assert plain.shape == (120, 320, 3), plain.shape
    bars = np.concatenate([plain[:, :80], plain[:, 240:]], axis=1)
    assert np.abs(bars - round(0.07 * 255)).max() <= 2, "dark bars either side"
    middle = tmp_path / "middle.png"
    Image.fromarray(plain[:, 80:240].astype(np.uint8)).save(middle)
    expect_matches(middle, want)
    with_hud = shots[True]
    corner = np.abs(with_hud[:20, 80:160] - plain[:20, 80:160]).mean()
    assert corner > 10, f"the HUD covers the image's top-left corner (mean change {corner:.1f})"
    assert np.array_equal(with_hud[-40:, 240:], plain[-40:, 240:]), "and nothing else"


def test_02f_with_scale_the_render_size_follows_the_window(server, tmp_path):
    """--scale 0.5 in a 320x200 window: the viewer asks its session for 160x100 and shows it."""
    if not shutil.which("xvfb-run"):
        pytest.fail("xvfb-run missing: run deploy/install-deps.sh")
    shot = tmp_path / "shot.png"
    r = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1280x800x24", str(VIEW), server.ws, "--screenshot",
                        str(shot), "--seconds", "8", "--size", "320x200", "--scale", "0.5", "--no-hud"],
                       capture_output=True, text=True, timeout=90)
    assert r.returncode == 0, r.stderr
    assert ", 160x100" in r.stderr, r.stderr
    assert Image.open(shot).size == (320, 200)


def test_02g_typed_keys_and_a_drag_reach_the_session_and_esc_quits(server):
    """Under Xvfb, xdotool types into the window: J turns jitter on for the session, a drag
    moves its camera, H brings back the scene's camera, F looks at the bounds' centre, and Esc
    quits. A second client of the session sees each change."""
    import asyncio
    import os
    from frameless_client.stream import Stream
    if not shutil.which("Xvfb") or not shutil.which("xdotool"):
        pytest.fail("Xvfb or xdotool missing: run deploy/install-deps.sh")
    xvfb = subprocess.Popen(["Xvfb", "-displayfd", "1", "-screen", "0", "800x600x24", "-nolisten", "tcp"],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    env = {**os.environ, "DISPLAY": ":" + xvfb.stdout.readline().strip()}
    viewer = None

    def xdotool(*args):
        subprocess.run(["xdotool", *args], env=env, check=True, timeout=30, capture_output=True)

    async def go():
        nonlocal viewer
        async with Stream(server.ws, session="keys") as observer:
            seen = []
            observer.on_text = seen.append

            async def until(what, condition, seconds=60):
                deadline = time.monotonic() + seconds
                while time.monotonic() < deadline:
                    for m in seen:
                        if condition(m):
                            return m
                    await observer.receive(until=observer.clock() + 0.1)
                raise AssertionError(f"never saw {what}: {[m['type'] for m in seen][-20:]}")

            home = observer.hello["scene"]["camera"]
            viewer = subprocess.Popen([str(VIEW), server.ws, "--session", "keys"], env=env, stdout=subprocess.PIPE,
                                      stderr=subprocess.PIPE, text=True)
            window = subprocess.run(["xdotool", "search", "--sync", "--name", "frameless-view"], env=env, timeout=60,
                                    capture_output=True, text=True).stdout.split()[0]
            await until("the viewer's first settings", lambda m: m["type"] == "settings")
            xdotool("windowfocus", "--sync", window)
            xdotool("key", "j")
            await until("jitter on", lambda m: m["type"] == "settings" and m["jitter"] is True)
            xdotool("mousemove", "--window", window, "80", "60", "mousedown", "1", "mousemove", "--window", window,
                    "120", "90", "mouseup", "1")
            moved = await until("a dragged camera", lambda m: m["type"] == "camera" and m["eye"] != home["eye"])
            seen.clear()
            xdotool("key", "h")
            await until("the scene's camera again", lambda m: m["type"] == "camera" and
                        np.allclose(m["eye"], home["eye"], atol=1e-4) and np.allclose(m["look_at"], home["look_at"]))
            seen.clear()
            xdotool("key", "f")
            bounds = observer.hello["scene"]["bounds"]
            centre = (np.array(bounds["min"]) + np.array(bounds["max"])) / 2
            await until("a camera looking at the bounds' centre", lambda m: m["type"] == "camera" and
                        np.allclose(m["look_at"], centre, atol=1e-3))
            xdotool("key", "Escape")
            assert moved["eye"] != home["eye"]

    try:
        asyncio.run(asyncio.wait_for(go(), 180))
        assert viewer.wait(timeout=30) == 0, viewer.stderr.read()
    finally:
        if viewer is not None and viewer.poll() is None:
            viewer.kill()
        xvfb.terminate()
        xvfb.wait(timeout=15)


def test_02c_keys_map_to_settings_and_quit():
    from frameless_client.viewer import key_action, letterbox
    settings = {"alpha": 0.5, "jitter": False, "shadows": True, "reproject": True, "encoding": "zstd"}
    assert key_action(None, True, settings, "zstd", True) == ("quit",)
    assert key_action("j", False, settings, "zstd", True) == ("settings", {"jitter": True})
    assert key_action("K", False, settings, "zstd", True) == ("settings", {"shadows": False})
    assert key_action("r", False, settings, "zstd", True) == ("settings", {"reproject": False})
    assert key_action("[", False, settings, "zstd", True) == ("settings", {"alpha": 0.25})
    assert key_action("]", False, settings, "zstd", True) == ("settings", {"alpha": 0.75})
    assert key_action("]", False, {**settings, "alpha": 1.0}, "zstd", True) == ("settings", {"alpha": 1.0})
    assert key_action("c", False, settings, "zstd", True) == ("settings", {"encoding": "jpeg"})
    assert key_action("c", False, settings, "jpeg", True) == ("settings", {"encoding": "raw"})
    assert key_action("v", False, None, "zstd", True) == ("warp", False)
    assert key_action("j", False, None, "zstd", True) is None, "no settings known yet"
    assert key_action("w", False, settings, "zstd", True) is None, "W flies"
    assert key_action(".", False, {**settings, "jpeg_quality": 80}, "jpeg", True) == ("settings", {"jpeg_quality": 90})
    assert key_action(",", False, {**settings, "jpeg_quality": 10}, "jpeg", True) == ("settings", {"jpeg_quality": 10})
    hello = {"scenes": ["default", "knot", "teapot"], "scene": {"name": "teapot"}}
    assert key_action("n", False, settings, "zstd", True, hello) == ("scene", "default"), "N wraps round"
    assert key_action("n", False, settings, "zstd", True, {**hello, "scenes": ["default"]}) is None
    assert key_action("n", False, settings, "zstd", True, hello, scene_asked="default") == ("scene", "knot"), \
        "N again before the asked scene's hello steps on from it"
    assert key_action("n", False, settings, "zstd", True, hello, scene_asked="gone") == ("scene", "default")
    assert key_action("p", False, settings, "zstd", True, hello) == ("still", 16)
    assert key_action("p", False, settings, "zstd", True, None) is None, "not before a hello"
    # - and = step the first volume's isovalue by a 50th of its values, within them.
    volume_hello = {**hello, "scene": {**hello["scene"], "volumes": [{"min": 0, "max": 100, "isovalue": 50},
                                                                       {"min": 0, "max": 1, "isovalue": 0.5}]}}
    iso = {**settings, "isovalues": [50, 0.25]}
    assert key_action("=", False, iso, "zstd", True, volume_hello) == ("settings", {"isovalues": [52, 0.25]})
    assert key_action("-", False, iso, "zstd", True, volume_hello) == ("settings", {"isovalues": [48, 0.25]})
    assert key_action("-", False, {**iso, "isovalues": [1, 0.25]}, "zstd", True, volume_hello) == (
        "settings", {"isovalues": [0, 0.25]})
    assert key_action("=", False, settings, "zstd", True, hello) is None, "no volumes"
    # I picks the volume - and = step, round the scene's volumes; a scene of one has nothing to pick.
    assert key_action("i", False, iso, "zstd", True, volume_hello) == ("volume", 1)
    assert key_action("i", False, iso, "zstd", True, volume_hello, 1) == ("volume", 0)
    assert key_action("=", False, iso, "zstd", True, volume_hello, 1) == ("settings", {"isovalues": [50, 0.27]})
    assert key_action("-", False, iso, "zstd", True, volume_hello, 7) == ("settings", {"isovalues": [48, 0.25]}), \
        "an index past the scene's volumes (a scene switched) steps the first"
    one = {**hello, "scene": {**hello["scene"], "volumes": volume_hello["scene"]["volumes"][:1]}}
    assert key_action("i", False, {**settings, "isovalues": [50]}, "zstd", True, one) is None
    assert key_action("i", False, settings, "zstd", True, hello) is None
    assert letterbox((160, 120), (320, 120)) == (80, 0, 160, 120)
    assert letterbox((160, 120), (160, 240)) == (0, 60, 160, 120)
    assert letterbox((160, 120), (640, 480)) == (0, 0, 640, 480)


def test_02d_controls_and_render_size_follow_the_hello_and_the_window():
    from frameless_client.viewer import controls_for, render_size
    hello = {"camera": {"eye": [1, 2, 3], "look_at": [0, 0, 0], "up": [0, 1, 0], "fov": 30},
             "scene": {"name": "x", "bounds": {"min": [-1, 0, -1], "max": [1, 1, 1]},
                       "camera": {"eye": [0, 1, 5], "look_at": [0, 0, 0], "up": [0, 1, 0], "fov": 40}}}
    c = controls_for(hello)
    assert c.camera() == ([1.0, 2.0, 3.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 30.0)
    c.reset()
    assert c.camera() == ([0.0, 1.0, 5.0], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0], 40.0), "Home: the scene's own camera"
    limits = {"min_width": 16, "min_height": 16, "max_width": 3840, "max_height": 2160}
    assert render_size((800, 600), 0.5, limits) == (400, 300)
    assert render_size((20, 10), 0.5, limits) == (16, 16)
    assert render_size((9000, 9000), 1.0, limits) == (3840, 2160)


def test_02e_a_still_of_another_scene_by_option(tmp_path):
    """--scene switches the viewer's session to a scene the server serves, --still asks for a
    still of it once shown and exits when it is saved: `frameless render` of its camera."""
    server = LiveServer(str(ROOT / "scenes"), width=W, height=H)
    out = tmp_path / "still.png"
    try:
        r = subprocess.run([str(VIEW), server.ws, "--headless", "--scene", "knot", "--still", "2", "--still-out", str(out)],
                           capture_output=True, text=True, timeout=120)
    finally:
        server.stop()
    assert r.returncode == 0, r.stderr
    assert "saved a still" in r.stderr, r.stderr
    want = tmp_path / "want.png"
    subprocess.run([str(BUILD / "bin" / "frameless"), "render", str(ROOT / "scenes" / "knot.json"), "-o", str(want),
                    "--width", str(W), "--height", str(H), "--spp", "2"], check=True, capture_output=True)
    assert np.array_equal(np.asarray(Image.open(out).convert("RGB")), np.asarray(Image.open(want).convert("RGB")))


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_03_unreachable_then_reconnects_when_the_server_comes_up(tmp_path):
    port = free_port()
    shot = tmp_path / "shot.png"
    viewer = subprocess.Popen([str(VIEW), f"ws://127.0.0.1:{port}/ws", "--headless", "--screenshot", str(shot),
                               "--seconds", "8"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    time.sleep(1.5)
    server = subprocess.Popen([str(BUILD / "bin" / "frameless"), "serve", "--port", str(port), "--width", str(W),
                               "--height", str(H), "--threads", "2"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        out, err = viewer.communicate(timeout=60)
    finally:
        server.terminate()
        server.wait(timeout=15)
    assert viewer.returncode == 0, err
    assert f"cannot reach ws://127.0.0.1:{port}/ws" in err, err
    assert "Traceback" not in err
    assert "connected to" in err, "it connected once the server was up"
    expect_matches(shot, still(tmp_path))


def test_04_server_going_away_is_a_message_not_a_traceback(tmp_path):
    server = LiveServer(width=W, height=H)
    viewer = subprocess.Popen([str(VIEW), server.ws, "--headless", "--seconds", "4"], stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True)
    time.sleep(2)
    server.stop()
    out, err = viewer.communicate(timeout=60)
    assert viewer.returncode == 0, err
    assert "lost" in err and "reconnecting" in err, err
    assert "Traceback" not in err


def test_05_the_token_comes_from_the_option_or_the_environment(tmp_path):
    import os
    token = "viewer-token-0123456789"
    s = LiveServer("--token", token, width=W, height=H)
    try:
        for extra, env in ((["--token", token], None), ([], dict(os.environ, FRAMELESS_TOKEN=token))):
            shot = tmp_path / "shot.png"
            r = subprocess.run([str(VIEW), s.ws, "--headless", "--screenshot", str(shot), "--seconds", "3", *extra],
                               capture_output=True, text=True, timeout=60, env=env)
            assert r.returncode == 0, r.stderr
            expect_matches(shot, still(tmp_path))
    finally:
        s.stop()


def test_06_a_refusal_is_one_line_and_no_retry():
    s = LiveServer("--token", "viewer-token-0123456789", width=W, height=H)
    try:
        for extra in ([], ["--token", "wrong-token-0123456789"]):
            r = subprocess.run([str(VIEW), s.ws, "--headless", "--seconds", "30", *extra], capture_output=True,
                               text=True, timeout=60)
            assert r.returncode == 2, r
            lines = [line for line in r.stderr.splitlines() if line.startswith("frameless-view:")]
            assert len(lines) == 1 and "refused by" in lines[0], r.stderr
            assert "token" in lines[0], lines[0]
    finally:
        s.stop()


def test_07_the_http_url_make_run_prints_works_too(server, tmp_path):
    """The page's URL (http://HOST:PORT/, with ?token= when the server has one) is taken as the
    WebSocket URL it leads to, by both Python tools."""
    from frameless_client.stream import websocket_url
    assert websocket_url("http://127.0.0.1:8080/") == ("ws://127.0.0.1:8080/ws", None, None)
    assert websocket_url("https://example.org/?session=demo&token=abcdefghijklmnop") == \
        ("wss://example.org/ws", "demo", "abcdefghijklmnop")
    assert websocket_url("ws://127.0.0.1:8080/ws") == ("ws://127.0.0.1:8080/ws", None, None)
    shot = tmp_path / "shot.png"
    r = subprocess.run([str(VIEW), server.http + "/", "--headless", "--screenshot", str(shot), "--seconds", "3"],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    expect_matches(shot, still(tmp_path))


def test_02h_the_hud_names_the_volume_the_isovalue_keys_step():
    from frameless_client.viewer import isovalue_part, settings_line
    assert isovalue_part([], 0) == ""
    assert isovalue_part([0.5], 0) == "isovalue 0.5 - =  "
    assert isovalue_part([0.5, 12.25], 1) == "isovalue 12.25 (volume 2 of 2, I next) - =  "
    assert isovalue_part([0.5, 12.25], 5) == "isovalue 0.5 (volume 1 of 2, I next) - =  "
    line = settings_line({"alpha": 1, "isovalues": [0.5, 12.25]}, True, 1)
    assert "isovalue 12.25 (volume 2 of 2, I next) - =" in line, line

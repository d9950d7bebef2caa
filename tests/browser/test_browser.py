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


@pytest.fixture
def chromium():
    if not shutil.which("chromium") or not (ROOT / "node_modules" / "playwright-core").is_dir():
        pytest.fail("chromium or playwright-core missing: run deploy/install-deps.sh")


def test_01_viewer_converges_to_the_still_image_and_the_mouse_steers(chromium, tmp_path):
    server = LiveServer(width=W, height=H)
    try:
        r = subprocess.run(["node", str(pathlib.Path(__file__).with_name("drive_viewer.mjs")), server.http + "/",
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

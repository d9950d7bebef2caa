"""The camera controls' one design (README "Using it"), in the desktop viewer's implementation,
and the browser's giving the same cameras for the same input."""
import json
import math
import subprocess

import numpy as np
import pytest

from conftest import ROOT
from frameless_client.camera_controls import FLOOR_MARGIN, POLAR_MARGIN, ROOM, CameraControls

BOUNDS = {"min": [-30, 0, -30], "max": [30, 2, 30]}  # the default scene's
SIZE = math.dist(BOUNDS["min"], BOUNDS["max"])
H = 600  # view height in pixels


def controls(bounds=BOUNDS):
    return CameraControls([0, 1.6, 6.2], [0, 0.8, 0], [0, 1, 0], 40, bounds=bounds)


def test_01_dragging_right_swings_the_eye_left_and_down_lifts_it():
    c = controls()
    r0 = np.linalg.norm(c.eye - c.look_at)
    c.orbit(30, 0, H)
    assert c.eye[0] < -0.1, "the eye went left (the scene turns with the mouse)"
    assert np.linalg.norm(c.eye - c.look_at) == pytest.approx(r0)
    c = controls()
    c.orbit(0, 30, H)
    assert c.eye[1] > 1.6 + 0.1, "dragging down lifts the eye"
    assert np.linalg.norm(c.eye - c.look_at) == pytest.approx(r0)


def test_02_a_drag_across_the_views_height_is_a_full_turn():
    c = controls()
    start = c.eye.copy()
    c.orbit(H, 0, H)
    assert np.allclose(c.eye, start, atol=1e-9), c.eye


def test_03_the_eye_stops_short_of_the_pole_and_above_the_floor():
    c = controls()
    c.orbit(0, 10 * H, H)  # far past the top
    offset = c.eye - c.look_at
    polar = math.acos(offset[1] / np.linalg.norm(offset))
    assert polar == pytest.approx(POLAR_MARGIN)
    c.orbit(0, -10 * H, H)  # far under the floor
    assert c.eye[1] == pytest.approx(FLOOR_MARGIN * SIZE), "held just above the floor (y = 0)"
    free = controls(bounds=None)
    free.orbit(0, -10 * H, H)
    offset = free.eye - free.look_at
    assert math.acos(offset[1] / np.linalg.norm(offset)) == pytest.approx(math.pi - POLAR_MARGIN), \
        "without bounds only the poles hold it"


def test_04_pan_fly_and_zoom_keep_the_eye_above_the_floor_and_in_the_room():
    c = controls()
    c.pan(0, -100 * H, H)  # drag up: the view moves down, far
    assert c.eye[1] >= FLOOR_MARGIN * SIZE - 1e-9
    c = controls()
    for _ in range(200):
        c.fly({"s"}, 1.0)  # backwards, far
    assert np.linalg.norm(c.eye - (np.array(BOUNDS["min"]) + BOUNDS["max"]) / 2) <= ROOM * SIZE + 1e-6
    c = controls()
    c.orbit(0, -0.3 * H, H)  # the eye low
    c.set([0, 0.5, 3], [0, 2, 0], [0, 1, 0], 40)  # now under the target
    c.zoom(1e4)
    assert c.eye[1] >= FLOOR_MARGIN * SIZE - 1e-9, "zooming out does not go through the floor"


def test_05_home_returns_and_f_fits_the_scene():
    c = controls()
    c.orbit(123, 45, H)
    c.reset()
    assert c.camera() == ([0.0, 1.6, 6.2], [0.0, 0.8, 0.0], [0.0, 1.0, 0.0], 40.0)
    forward = (c.look_at - c.eye) / np.linalg.norm(c.look_at - c.eye)
    c.fit()
    centre = (np.array(BOUNDS["min"]) + BOUNDS["max"]) / 2
    assert np.allclose(c.look_at, centre)
    assert np.allclose((c.look_at - c.eye) / np.linalg.norm(c.look_at - c.eye), forward), "looking the same way"
    # The bounding sphere just fits the vertical field of view.
    assert np.linalg.norm(c.eye - centre) * math.sin(math.radians(20)) == pytest.approx(SIZE / 2)


OPERATIONS = [("orbit", 40, -25), ("pan", 12, 7), ("zoom", 1.7), ("orbit", -300, 900), ("fly", "wd", 0.5),
              ("orbit", 5, -2000), ("pan", -3, 400), ("zoom", 0.2), ("fit",), ("orbit", 17, 3), ("reset",),
              ("orbit", 0.5, 0.25)]


def run_python(ops):
    c = controls()
    out = []
    for op, *a in ops:
        if op == "orbit":
            c.orbit(a[0], a[1], H)
        elif op == "pan":
            c.pan(a[0], a[1], H)
        elif op == "zoom":
            c.zoom(a[0])
        elif op == "fly":
            c.fly(set(a[0]), a[1])
        elif op == "fit":
            c.fit()
        else:
            c.reset()
        out.append([*c.eye, *c.look_at])
    return np.array(out)


def test_06_the_browsers_controls_give_the_same_cameras():
    script = f"""
import {{ CameraControls }} from '{(ROOT / "client/web/js/camera_controls.js").as_uri()}';
const c = new CameraControls(null, {{ eye: [0, 1.6, 6.2], lookAt: [0, 0.8, 0], up: [0, 1, 0], fov: 40 }},
                             {{ bounds: {json.dumps(BOUNDS)} }});
const out = [];
for (const [op, ...a] of {json.dumps(OPERATIONS)}) {{
  if (op === 'orbit') c.orbit(a[0], a[1], {H});
  else if (op === 'pan') c.pan(a[0], a[1], {H});
  else if (op === 'zoom') c.zoom(a[0]);
  else if (op === 'fly') {{ c.keys = new Set(a[0].split('')); c.tick(a[1]); c.keys.clear(); }}
  else if (op === 'fit') c.fit();
  else c.reset();
  out.push([...c.camera.eye, ...c.camera.lookAt]);
}}
console.log(JSON.stringify(out));
"""
    r = subprocess.run(["node", "--input-type=module", "-e", script], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    js = np.array(json.loads(r.stdout))
    py = run_python(OPERATIONS)
    worst = np.abs(js - py).max(axis=1)
    assert worst.max() < 1e-9, f"first differing step: {OPERATIONS[int(np.argmax(worst > 1e-9))]}, {worst.tolist()}"

"""The client-side warp: the reference (warp.py) on known geometry, and the desktop viewer's GL
warp (gl_warp.py, EGL offscreen) against the reference."""
import math

import numpy as np
import pytest

from frameless_client import warp

W, H = 96, 64
CAMERA = {"eye": [0.0, 1.5, 6.0], "look_at": [0.0, 0.8, 0.0], "up": [0, 1, 0], "fov": 40}


def scene_points(camera, width=W, height=H):
    """What a tracer sees of a floor disc (y = 0, radius 6) and a sphere (centre (0, 1, 0), radius 1) under a
    sky: homogeneous points per pixel, as Framebuffer.points holds them, and their colours."""
    eye, forward, right, down = (v.astype(np.float64) for v in warp.camera_basis(camera, width, height))
    top_left = forward - right * (width / 2) - down * (height / 2)
    ys, xs = np.mgrid[0:height, 0:width]
    d = top_left + (xs[..., None] + 0.5) * right + (ys[..., None] + 0.5) * down
    unit = d / np.linalg.norm(d, axis=2, keepdims=True)
    t_floor = np.where(unit[..., 1] < -1e-9, -eye[1] / np.minimum(unit[..., 1], -1e-9), np.inf)
    on_floor_plane = eye + np.where(np.isfinite(t_floor), t_floor, 0)[..., None] * unit
    on_disc = np.hypot(on_floor_plane[..., 0], on_floor_plane[..., 2]) < 6
    t_floor = np.where(on_disc, t_floor, np.inf)  # a floor disc: no far floor to alias at the horizon
    oc = eye - np.array([0.0, 1.0, 0.0])
    b = unit @ oc
    disc = b * b - (oc @ oc - 1.0)
    t_sphere = np.where(disc > 0, -b - np.sqrt(np.maximum(disc, 0)), np.inf)
    t_sphere = np.where(t_sphere > 0, t_sphere, np.inf)
    t = np.minimum(t_floor, t_sphere)
    hit = np.isfinite(t)
    p = eye + np.where(hit, t, 0)[..., None] * unit
    points = np.zeros((height, width, 4), dtype=np.float32)
    points[..., 0:3] = np.where(hit[..., None], p, d)
    points[..., 3] = hit
    # Colours of the surface point only (no view-dependent shading): smooth on the floor, by
    # the normal on the sphere.
    colour = np.zeros((height, width, 3), dtype=np.uint8)
    colour[...] = (90, 110, 160)  # sky
    on_floor, on_sphere = hit & (t == t_floor), hit & (t == t_sphere)
    floor_rgb = np.stack([120 + 60 * np.sin(p[..., 0]), 120 + 60 * np.sin(p[..., 2]), np.full(p.shape[:2], 60.0)], 2)
    normal = p - np.array([0.0, 1.0, 0.0])
    sphere_rgb = np.stack([150 + 100 * normal[..., 0], 60 + 50 * normal[..., 1], 100 + 60 * normal[..., 2]], 2)
    colour[on_floor] = np.clip(floor_rgb[on_floor], 0, 255).astype(np.uint8)
    colour[on_sphere] = np.clip(sphere_rgb[on_sphere], 0, 255).astype(np.uint8)
    return colour, points


def orbited(camera, degrees):
    eye, look_at = np.array(camera["eye"]), np.array(camera["look_at"])
    a = math.radians(degrees)
    v = eye - look_at
    v = np.array([v[0] * math.cos(a) + v[2] * math.sin(a), v[1], -v[0] * math.sin(a) + v[2] * math.cos(a)])
    return {**camera, "eye": (look_at + v).tolist()}


def test_01_the_same_camera_gives_back_the_image():
    colour, points = scene_points(CAMERA)
    assert np.array_equal(warp.warp(colour, points, CAMERA), colour)


def test_02_a_moved_camera_warps_close_to_what_it_sees():
    colour, points = scene_points(CAMERA)
    moved = orbited(CAMERA, 4)
    want, want_points = scene_points(moved)
    warped = warp.warp(colour, points, moved)
    _, keys = warp.splat(colour, points, moved)
    # On the surfaces where points land (away from disocclusions and the edge that came into
    # view), the warp is less than half as far from what the moved camera sees as not warping.
    surface = np.isfinite(keys) & (want_points[..., 3] == 1)
    error = lambda image: float(np.abs(image.astype(int) - want).max(axis=2)[surface].mean())
    assert surface.mean() > 0.4
    assert error(warped) < 0.5 * error(colour), (error(warped), error(colour))


def test_03_splat_keeps_the_nearest_and_cracks_take_the_farthest_neighbour():
    # Two points land in pixel (1, 1): the nearer wins. Pixel (2, 1) has 3 reached neighbours.
    pixels = np.zeros((4, 4, 3), dtype=np.uint8)
    points = np.zeros((4, 4, 4), dtype=np.float32)
    camera = {"eye": [0.0, 0.0, 0.0], "look_at": [0.0, 0.0, -1.0], "up": [0, 1, 0], "fov": 90}
    eye, forward, right, down = warp.camera_basis(camera, 4, 4)
    top_left = forward - right * 2 - down * 2

    def put(source, target, z, rgb):
        d = top_left + (target[0] + 0.5) * right + (target[1] + 0.5) * down
        points[source[1], source[0]] = [*(d * z), 1.0]
        pixels[source[1], source[0]] = rgb

    put((0, 0), (1, 1), 5.0, (10, 0, 0))
    put((3, 3), (1, 1), 2.0, (20, 0, 0))  # nearer: wins pixel (1, 1)
    put((1, 0), (1, 0), 4.0, (30, 0, 0))
    put((2, 0), (2, 0), 9.0, (40, 0, 0))  # the farthest of (2, 1)'s neighbours
    pixels[1, 2] = (99, 99, 99)  # what (2, 1) showed: replaced by the crack fill
    pixels[3, 0] = (77, 77, 77)  # a hole with too few neighbours keeps it
    colour, keys = warp.splat(pixels, points, camera)
    assert tuple(colour[1, 1]) == (20, 0, 0)
    out = warp.fill(pixels, colour, keys)
    assert tuple(out[1, 2]) == (40, 0, 0)
    # A hole with too few neighbours takes its surroundings (step 3), not what the framebuffer
    # showed there: no known pixel in its 2x2 block nor in the next level's, so the mean of
    # all four known ones (30, 20, 40 and the crack's 40): 32.5.
    assert tuple(out[3, 0]) in ((32, 0, 0), (33, 0, 0)), tuple(out[3, 0])
    assert tuple(out[0, 0]) == (25, 0, 0), "its 2x2 block's known pixels (30, 20)"


def test_03b_holes_take_the_means_of_the_pyramid_level_that_knows_them():
    # 5 x 3 (odd sizes: levels 3 x 2, 2 x 1, 1 x 1). Known: (x 0, y 0) grey 10, (4, 2) grey 250.
    shown = np.full((3, 5, 3), 77, dtype=np.uint8)
    colour = np.zeros((3, 5, 3), dtype=np.uint8)
    keys = np.full((3, 5), np.inf, dtype=np.float32)
    colour[0, 0], keys[0, 0] = 10, 0.5
    colour[2, 4], keys[2, 4] = 250, 0.5
    out = warp.fill(shown, colour, keys)[..., 0]
    # Level 1 knows its texels (0, 0) (mean 10) and (2, 1) (250); level 2's (0, 0) covers level
    # 1's first two columns (10), its (1, 0) the third (250). Every pixel takes the finest.
    want = np.array([[10, 10, 10, 10, 250],
                     [10, 10, 10, 10, 250],
                     [10, 10, 10, 10, 250]])
    assert np.array_equal(out, want), out
    # Nothing known at all: the holes keep what the framebuffer shows.
    assert np.array_equal(warp.fill(shown, colour, np.full((3, 5), np.inf, dtype=np.float32)), shown)


@pytest.fixture(scope="module")
def gl():
    moderngl = pytest.importorskip("moderngl")
    ctx = moderngl.create_context(standalone=True, backend="egl")
    yield ctx
    ctx.release()


@pytest.mark.parametrize("degrees", [0, 3, -7, 15])
def test_04_the_gl_warp_equals_the_reference(gl, degrees):
    from frameless_client.gl_warp import GLWarp
    colour, points = scene_points(CAMERA)
    camera = orbited(CAMERA, degrees)
    g = GLWarp(gl, W, H)
    try:
        g.write(colour, points)
        g.render(camera)
        got = g.read()
    finally:
        g.release()
    want = warp.warp(colour, points, camera)
    differs = np.any(got != want, axis=2)
    # Only float rounding may send a point to its neighbour pixel, or a hole's mean to the next
    # 8-bit value.
    assert differs.mean() <= 0.005, f"{differs.sum()} of {W * H} pixels differ, e.g. at {np.argwhere(differs)[:5].tolist()}"
    _, keys = warp.splat(colour, points, camera)
    holes = ~np.isfinite(keys)
    assert np.abs(got.astype(int) - want)[holes].max(initial=0) <= 1, "the holes' push-pull means"
    if degrees:
        assert holes.sum() > 200, "the test must have holes for step 3 to be checked"
    if degrees == 0:
        assert not differs.any()

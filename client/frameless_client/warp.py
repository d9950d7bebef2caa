"""Warping what a client shows to its newest camera (the render cache of Walter, Drettakis and
Parker, 1999, on the client): every pixel with geometry is a world point; each display frame
splats them all into the camera the user has now, nearest first, fills cracks, and keeps what
was shown where no point lands. So the picture follows the camera at the display rate while the
server's pixels catch up, instead of one delivery late.

This is the reference: the desktop viewer's GL warp (viewer_warp.py) and the browser's
(web/js/warp.js) implement the same three steps and are tested against it.

1. Splat: a pixel's point p (homogeneous: w 1 a surface, w 0 the background's direction) is
   projected with the target camera: d = p.xyz - w eye, z = d . forward; it is dropped unless
   z > 1e-6 and its image position (x, y) lies in the image; it lands in pixel (floor x, floor y)
   with the key k = 1 - 1 / (1 + z) (the background: BACKGROUND_KEY, behind every surface).
   The smallest key wins, and among equal keys the source pixel first in row-major order.
2. Cracks: a pixel no point reached, with at least 3 of its 8 neighbours reached, takes the
   colour of its reached neighbour with the largest key (first in the order dy, dx = -1..1):
   where a front surface's edge uncovers what lies behind, that is the one behind.
3. Holes: a pixel neither reached nor filled keeps the colour the framebuffer has there.

All arithmetic is float32, as on a GPU."""
from __future__ import annotations

import math

import numpy as np

BACKGROUND_KEY = np.float32(1.0 - 2.0 ** -20)
MIN_CRACK_NEIGHBOURS = 3


def camera_basis(camera: dict, width: int, height: int):
    """eye, forward (unit), right and down (one pixel each) of a camera message's members, as
    the server's Camera builds them."""
    eye = np.asarray(camera["eye"], dtype=np.float32)
    look_at = np.asarray(camera["look_at"], dtype=np.float32)
    up = np.asarray(camera["up"], dtype=np.float32)
    forward = look_at - eye
    forward = forward / np.linalg.norm(forward)
    right = np.cross(forward, up)
    right = right / np.linalg.norm(right)
    true_up = np.cross(right, forward)
    pixel = np.float32(2.0 * math.tan(math.radians(float(camera["fov"])) * 0.5) / height)
    return eye, forward.astype(np.float32), (right * pixel).astype(np.float32), (-true_up * pixel).astype(np.float32)


def project(points: np.ndarray, camera: dict, width: int, height: int):
    """Image positions x, y and keys of homogeneous points (n, 4), and which ones land."""
    eye, forward, right, down = camera_basis(camera, width, height)
    p = points.astype(np.float32)
    has = np.any(p != 0, axis=1)
    d = p[:, 0:3] - p[:, 3:4] * eye
    z = d @ forward
    lands = has & (z > np.float32(1e-6))
    safe_z = np.where(lands, z, np.float32(1.0))
    q = d / safe_z[:, None]
    x = np.float32(0.5 * width) + (q @ right) / np.float32(right @ right)
    y = np.float32(0.5 * height) + (q @ down) / np.float32(down @ down)
    lands &= (x >= 0) & (y >= 0) & (x < width) & (y < height)
    key = np.where(p[:, 3] == 0, BACKGROUND_KEY, np.float32(1.0) - np.float32(1.0) / (np.float32(1.0) + safe_z))
    return x, y, key.astype(np.float32), lands


def splat(pixels: np.ndarray, points: np.ndarray, camera: dict):
    """Step 1: the colour (h, w, 3) and key (h, w; +inf where nothing landed) of the splat."""
    h, w = pixels.shape[:2]
    x, y, key, lands = project(points.reshape(-1, 4), camera, w, h)
    source = np.nonzero(lands)[0]
    target = np.floor(y[source]).astype(np.intp) * w + np.floor(x[source]).astype(np.intp)
    # Per target, the smallest key, then the first source.
    order = np.lexsort((source, key[source], target))
    target, source = target[order], source[order]
    first = np.ones(len(target), dtype=bool)
    first[1:] = target[1:] != target[:-1]
    colour = np.zeros((h * w, 3), dtype=np.uint8)
    keys = np.full(h * w, np.inf, dtype=np.float32)
    colour[target[first]] = pixels.reshape(-1, 3)[source[first]]
    keys[target[first]] = key[source[first]]
    return colour.reshape(h, w, 3), keys.reshape(h, w)


def fill(shown: np.ndarray, colour: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """Steps 2 and 3: cracks from their farthest reached neighbour, holes from `shown`."""
    h, w = keys.shape
    reached = np.isfinite(keys)
    padded_keys = np.pad(keys, 1, constant_values=np.inf)
    padded_colour = np.pad(colour, ((1, 1), (1, 1), (0, 0)))
    neighbours = np.zeros((h, w), dtype=np.int32)
    best_key = np.full((h, w), -np.inf, dtype=np.float32)
    best_colour = np.zeros_like(colour)
    for dy in (-1, 0, 1):
        for dx in (-1, 0, 1):
            if dx == 0 and dy == 0:
                continue
            k = padded_keys[1 + dy:1 + dy + h, 1 + dx:1 + dx + w]
            c = padded_colour[1 + dy:1 + dy + h, 1 + dx:1 + dx + w]
            ok = np.isfinite(k)
            neighbours += ok
            better = ok & (k > best_key)
            best_key = np.where(better, k, best_key)
            best_colour = np.where(better[..., None], c, best_colour)
    crack = ~reached & (neighbours >= MIN_CRACK_NEIGHBOURS)
    out = np.where(reached[..., None], colour, shown)
    return np.where(crack[..., None], best_colour, out)


def warp(pixels: np.ndarray, points: np.ndarray, camera: dict) -> np.ndarray:
    """What a client shows for `camera`: its framebuffer's pixels (h, w, 3) warped by their
    points (h, w, 4)."""
    colour, keys = splat(pixels, points, camera)
    return fill(pixels, colour, keys)

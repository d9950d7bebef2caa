"""Warping what a client shows to its newest camera (the render cache of Walter, Drettakis and
Parker, 1999, on the client): every pixel with geometry is a world point; each display frame
splats them all into the camera the user has now, nearest first, fills cracks, and fills what
no point reaches from its surroundings. So the picture follows the camera at the display rate while the
server's pixels catch up, instead of one delivery late.

This is the reference: the desktop viewer's GL warp (gl_warp.py) and the browser's
(web/js/warp.js) implement the same three steps and are tested against it.

1. Splat: a pixel's point p (homogeneous: w 1 a surface, w 0 the background's direction) is
   projected with the target camera: d = p.xyz - w eye, z = d . forward; it is dropped unless
   z > 1e-6 and its image position (x, y) lies in the image; it lands in pixel (floor x, floor y)
   with the key k = 1 - 1 / (1 + z) (the background: BACKGROUND_KEY, behind every surface).
   The smallest key wins, and among equal keys the source pixel first in row-major order.
2. Cracks: a pixel no point reached, with at least 3 of its 8 neighbours reached, takes the
   colour of its reached neighbour with the largest key (first in the order dy, dx = -1..1):
   where a front surface's edge uncovers what lies behind, that is the one behind.
3. Holes: a pixel neither reached nor filled takes the colour of its surroundings, by push-pull
   over the known pixels (reached or filled): a pyramid whose level l+1 sums level l's 2x2
   blocks (level sizes ceil(w / 2), ceil(h / 2) down to 1x1; texels outside a level count 0),
   of colour (0..1, the 8-bit value / 255) times known and of known itself; then from the top
   down, a texel's mean is its sum / its count where the count is not 0, else its parent's mean
   (texel (x // 2, y // 2) one level up). A hole shows round(255 mean) of level 0. Where
   nothing is known at all, holes keep the colour the framebuffer has there.
   Why: the framebuffer's tiles were traced for different cameras, and warped they leave whole
   tiles that no point reaches (a third of the picture at 1280x720 while orbiting); the
   framebuffer's colour there is another view's, displaced, where the surroundings are this
   view's (the motion benchmark: orbit 1280x720 RMS p50 10.44 -> 9.30, the same deltas).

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


def pyramid_sums(values: np.ndarray) -> np.ndarray:
    """One push-pull level up: (h, w, c) float32 -> (ceil(h / 2), ceil(w / 2), c), each texel
    (a + b) + (c + d) of its 2x2 block (a, b its top row), texels outside the level 0."""
    h, w = values.shape[:2]
    padded = np.zeros((h + h % 2, w + w % 2, values.shape[2]), dtype=np.float32)
    padded[:h, :w] = values
    return (padded[0::2, 0::2] + padded[0::2, 1::2]) + (padded[1::2, 0::2] + padded[1::2, 1::2])


def push_pull(colour: np.ndarray, known: np.ndarray):
    """Step 3's means: (h, w, 3) float32 (0..1) for every pixel, from the known pixels' colours
    (uint8), or None where no pixel is known."""
    levels = [np.concatenate([colour.astype(np.float32) / np.float32(255.0) * known[..., None],
                              known[..., None].astype(np.float32)], axis=2)]
    while levels[-1].shape[0] > 1 or levels[-1].shape[1] > 1:
        levels.append(pyramid_sums(levels[-1]))
    if not levels[-1][0, 0, 3] > 0:
        return None
    mean = levels[-1][..., :3] / levels[-1][..., 3:]
    for level in reversed(levels[:-1]):
        h, w = level.shape[:2]
        parent = np.repeat(np.repeat(mean, 2, axis=0), 2, axis=1)[:h, :w]
        count = level[..., 3:]
        mean = np.where(count > 0, level[..., :3] / np.where(count > 0, count, np.float32(1.0)), parent)
    return mean.astype(np.float32)


def fill(shown: np.ndarray, colour: np.ndarray, keys: np.ndarray) -> np.ndarray:
    """Steps 2 and 3: cracks from their farthest reached neighbour, holes by push-pull over the
    known pixels (from `shown` where none is known)."""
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
    known = reached | crack
    out = np.where(crack[..., None], best_colour, colour)
    mean = push_pull(out, known)
    holes = shown if mean is None else np.floor(mean * np.float32(255.0) + np.float32(0.5)).clip(0, 255).astype(np.uint8)
    return np.where(known[..., None], out, holes)


def warp(pixels: np.ndarray, points: np.ndarray, camera: dict) -> np.ndarray:
    """What a client shows for `camera`: its framebuffer's pixels (h, w, 3) warped by their
    points (h, w, 4)."""
    colour, keys = splat(pixels, points, camera)
    return fill(pixels, colour, keys)

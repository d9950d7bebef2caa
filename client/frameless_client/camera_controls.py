"""Mouse and keyboard steering, one design shared with the browser client
(client/web/js/camera_controls.js: the same constants and rules, tested in each):

- orbit (left drag) as three.js OrbitControls: a drag across the view's height turns the eye a
  full turn about the target; dragging right swings the eye left (the scene turns with the
  mouse), dragging down lifts the eye (the view looks more downward);
- the polar angle stays within POLAR_MARGIN of either pole, and the eye stays FLOOR_MARGIN of
  the scene's size above its floor (the lowest point of its bounds along up) and within ROOM
  times its size of its centre; the orbit's radius within [MIN_RADIUS, MAX_RADIUS] of it;
- pan (right or shift drag) moves eye and target with the point under the mouse; zoom (wheel);
  fly with WASD (Q/E down and up); Home or H returns to the first camera; F fits the scene's
  bounds in view, looking the same way."""
from __future__ import annotations

import math

import numpy as np

POLAR_MARGIN = 0.01  # radians from either pole
FLOOR_MARGIN = 0.01  # of the scene's size, above its floor
ROOM = 10.0  # the eye within this many sizes of the scene's centre
MIN_RADIUS, MAX_RADIUS = 1e-3, 10.0  # the orbit's radius, in sizes
ROTATE_PER_HEIGHT = 2 * math.pi  # radians for a drag across the view's height


def _normalize(v):
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else v


def _clamp(v, lo, hi):
    return min(hi, max(lo, v))


class CameraControls:
    def __init__(self, eye, look_at, up, fov, fly_speed=0.25, bounds=None):
        """bounds: the hello's scene bounds ({"min", "max"}) or None (only the poles and radius)."""
        self.set(eye, look_at, up, fov)
        self.home = self.camera()
        self.bounds = bounds
        self.fly_speed = fly_speed
        self.changed = False

    def set(self, eye, look_at, up, fov):
        self.eye = np.array(eye, dtype=float)
        self.look_at = np.array(look_at, dtype=float)
        self.up = np.array(up, dtype=float)
        self.fov = float(fov)

    def camera(self):
        return self.eye.tolist(), self.look_at.tolist(), self.up.tolist(), self.fov

    def scene(self):
        """The scene's size (its bounds' diagonal), centre, floor height along up (with the
        margin) and up; None without bounds."""
        if not self.bounds:
            return None
        lo, hi = np.array(self.bounds["min"], dtype=float), np.array(self.bounds["max"], dtype=float)
        up = _normalize(self.up)
        size = max(1e-6, float(np.linalg.norm(hi - lo)))
        floor = min(float(np.dot([x, y, z], up)) for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2]))
        return size, (lo + hi) / 2, floor + FLOOR_MARGIN * size, up

    def orbit(self, dx, dy, view_height):
        up = _normalize(self.up)
        offset = self.eye - self.look_at
        r = float(np.linalg.norm(offset))
        polar0 = math.acos(_clamp(float(np.dot(offset, up)) / (r or 1.0), -1.0, 1.0))
        across = offset - up * float(np.dot(offset, up))
        if np.linalg.norm(across) < 1e-9 * r:
            across = np.cross(up, [1.0, 0, 0] if abs(up[0]) < 0.9 else [0, 1.0, 0])
        u = _normalize(across)
        v = np.cross(up, u)
        turn = ROTATE_PER_HEIGHT / (view_height or 1)
        azimuth = -dx * turn  # about up: the eye swings against the drag
        polar = _clamp(polar0 - dy * turn, POLAR_MARGIN, math.pi - POLAR_MARGIN)
        polar = self._polar_above_floor(polar, r)
        direction = u * math.cos(azimuth) + v * math.sin(azimuth)
        self.eye = self.look_at + up * (r * math.cos(polar)) + direction * (r * math.sin(polar))
        self.changed = True

    def _polar_above_floor(self, polar, r):
        s = self.scene()
        if s is None:
            return polar
        _, _, floor, up = s
        lowest = math.acos(_clamp((floor - float(np.dot(self.look_at, up))) / r, -1.0, 1.0))
        return max(POLAR_MARGIN, min(polar, lowest))

    def pan(self, dx, dy, view_height):
        forward = self.look_at - self.eye
        distance = float(np.linalg.norm(forward))
        right = _normalize(np.cross(forward, self.up))
        up = _normalize(np.cross(right, forward))
        per_pixel = 2 * distance * math.tan(math.radians(self.fov) / 2) / max(1, view_height)
        self.move(right * (-dx * per_pixel) + up * (dy * per_pixel))

    def zoom(self, factor):
        offset = self.eye - self.look_at
        s = self.scene()
        lo, hi = (MIN_RADIUS * s[0], MAX_RADIUS * s[0]) if s else (1e-3, 1e5)
        r = _clamp(float(np.linalg.norm(offset)) * factor, lo, hi)
        direction = _normalize(offset)
        if s is not None and float(np.dot(direction, s[3])) < 0:  # the eye below the target
            room = float(np.dot(self.look_at, s[3])) - s[2]
            if room > 0:
                r = min(r, room / -float(np.dot(direction, s[3])))
        self.eye = self.look_at + direction * r
        self.changed = True

    def move(self, delta):
        """Eye and target by delta, then back above the floor and into the room."""
        delta = np.asarray(delta, dtype=float)
        s = self.scene()
        if s is not None:
            size, centre, floor, up = s
            below = floor - float(np.dot(self.eye + delta, up))
            if below > 0:
                delta = delta + up * below
            away = self.eye + delta - centre
            limit = ROOM * size
            if np.linalg.norm(away) > limit:
                delta = delta + _normalize(away) * (limit - float(np.linalg.norm(away)))
        self.eye = self.eye + delta
        self.look_at = self.look_at + delta
        self.changed = True

    def reset(self):
        self.set(*self.home)
        self.changed = True

    def fit(self):
        """The scene's bounding sphere in view, looking the way the camera looks now."""
        s = self.scene()
        if s is None:
            return
        size, centre, _, _ = s
        forward = _normalize(self.look_at - self.eye)
        distance = (size / 2) / math.sin(math.radians(self.fov) / 2)
        self.look_at = centre.copy()
        self.eye = centre - forward * distance
        self.changed = True

    def fly(self, keys, seconds):
        forward = _normalize(self.look_at - self.eye)
        right = _normalize(np.cross(forward, self.up))
        up = _normalize(self.up)
        move = np.zeros(3)
        for key, direction in (("w", forward), ("s", -forward), ("d", right), ("a", -right), ("e", up), ("q", -up)):
            if key in keys:
                move = move + direction
        if not move.any():
            return
        step = self.fly_speed * max(1.0, float(np.linalg.norm(self.look_at - self.eye))) * seconds * 4
        self.move(_normalize(move) * step)

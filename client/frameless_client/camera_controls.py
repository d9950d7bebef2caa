"""Mouse and keyboard steering, as in the browser client: orbit around the target (left drag),
pan (right or shift drag), zoom (wheel), fly with WASD (Q/E down and up)."""
from __future__ import annotations

import math

import numpy as np


def _normalize(v):
    n = float(np.linalg.norm(v))
    return v / n if n > 0 else v


def _rotate(v, axis, angle):
    """Rodrigues' rotation of v about the unit axis."""
    return v * math.cos(angle) + np.cross(axis, v) * math.sin(angle) + axis * np.dot(axis, v) * (1 - math.cos(angle))


class CameraControls:
    def __init__(self, eye, look_at, up, fov, fly_speed=0.25):
        self.set(eye, look_at, up, fov)
        self.fly_speed = fly_speed
        self.changed = False

    def set(self, eye, look_at, up, fov):
        self.eye = np.array(eye, dtype=float)
        self.look_at = np.array(look_at, dtype=float)
        self.up = np.array(up, dtype=float)
        self.fov = float(fov)

    def camera(self):
        return self.eye.tolist(), self.look_at.tolist(), self.up.tolist(), self.fov

    def orbit(self, yaw, pitch):
        offset = self.eye - self.look_at
        up = _normalize(self.up)
        radius = float(np.linalg.norm(offset))
        offset = _rotate(offset, up, -yaw)
        right = _normalize(np.cross(offset, up))
        turned = _rotate(offset, right, -pitch)
        if abs(float(np.dot(_normalize(turned), up))) < 0.995:  # stop short of the poles
            offset = turned
        self.eye = self.look_at + _normalize(offset) * radius
        self.changed = True

    def pan(self, dx, dy, view_height):
        forward = self.look_at - self.eye
        distance = float(np.linalg.norm(forward))
        right = _normalize(np.cross(forward, self.up))
        up = _normalize(np.cross(right, forward))
        per_pixel = 2 * distance * math.tan(math.radians(self.fov) / 2) / max(1, view_height)
        move = right * (-dx * per_pixel) + up * (dy * per_pixel)
        self.eye = self.eye + move
        self.look_at = self.look_at + move
        self.changed = True

    def zoom(self, factor):
        offset = self.eye - self.look_at
        radius = min(1e5, max(1e-3, float(np.linalg.norm(offset)) * factor))
        self.eye = self.look_at + _normalize(offset) * radius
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
        move = _normalize(move) * step
        self.eye = self.eye + move
        self.look_at = self.look_at + move
        self.changed = True

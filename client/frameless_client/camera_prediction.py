"""Camera prediction for a warping client (PROTOCOL.md, "Warping (informative)").

A warping client shows, at each display frame, what it holds warped to the camera it shows
then; what it holds was traced for cameras it sent some time ago, and the warp gets
view-dependent shading and disocclusions wrong in proportion to how far the camera moved since.
So it sends the camera it expects to show by the time the pixels traced for it are on screen:
the camera extrapolated along its own recent motion by the measured age of what it shows (VR's
pose prediction before its time warp). The warp then corrects the prediction's error in
geometry; only what a warp cannot know differs. A client that does not warp must not predict:
it would show the predicted view itself. The page has the same rule in js/camera_prediction.js.

The rule, for cameras observed at display times t_k:
- velocity v = (c_k - c_{k-1}) / (t_k - t_{k-1}) of eye and look_at, when 0 < dt <= MAX_GAP_S;
  otherwise (the first camera, a pause, a camera set from outside) none;
- lead = the median over the last LEAD_SAMPLES deltas of (latency of the newest camera + age
  of the oldest) / 2, clamped to [0, MAX_LEAD_S];
- predicted = c_k + v * lead for eye and look_at; up and fov as observed.
"""

from __future__ import annotations

MAX_GAP_S = 0.1      # frames further apart than this are no motion to extrapolate
MAX_LEAD_S = 0.1     # past this, extrapolating misses by more than the warp saves
LEAD_SAMPLES = 20


def median(values):
    v = sorted(values)
    return v[len(v) // 2] if v else None


def sample_age_s(latencies_ms, oldest_ages_ms) -> float:
    """How old, typically, the pixels a client shows are: the middle of the newest and oldest
    camera ages of its last deltas, in seconds, clamped to [0, MAX_LEAD_S]."""
    newest = median(latencies_ms[-LEAD_SAMPLES:])
    oldest = median(oldest_ages_ms[-LEAD_SAMPLES:])
    if newest is None and oldest is None:
        return 0.0
    if newest is None or oldest is None:
        age = newest if oldest is None else oldest
    else:
        age = (newest + oldest) / 2
    return min(MAX_LEAD_S, max(0.0, age / 1000.0))


class CameraPredictor:
    """Cameras as dicts with eye, look_at, up (3 floats each) and fov."""

    def __init__(self):
        self.reset()

    def reset(self):
        """Forget the motion (a camera set from outside is no motion of this client's)."""
        self._last = None
        self._velocity = None

    def observe(self, t: float, camera: dict):
        """The camera shown at display time t (seconds)."""
        if self._last is not None:
            t0, c0 = self._last
            dt = t - t0
            if 0 < dt <= MAX_GAP_S:
                self._velocity = {k: [(a - b) / dt for a, b in zip(camera[k], c0[k])] for k in ("eye", "look_at")}
            else:
                self._velocity = None
        self._last = (t, {k: list(v) if isinstance(v, (list, tuple)) else v for k, v in camera.items()})

    def predict(self, lead_s: float) -> dict | None:
        """The last observed camera moved on by lead_s seconds along its velocity."""
        if self._last is None:
            return None
        camera = dict(self._last[1])
        if self._velocity is not None and lead_s > 0:
            for k in ("eye", "look_at"):
                camera[k] = [a + v * lead_s for a, v in zip(camera[k], self._velocity[k])]
        return camera

// Camera prediction for a warping client (PROTOCOL.md, "Warping (informative)"); the same rule
// as client/frameless_client/camera_prediction.py, which says why. A warping page sends the
// camera it expects to show once the pixels traced for it arrive: the camera extrapolated along
// its own recent motion by the measured age of what it shows. The warp corrects the prediction's
// error in geometry. A page that does not warp must not predict.

export const MAX_GAP_S = 0.1;   // frames further apart than this are no motion to extrapolate
export const MAX_LEAD_S = 0.1;  // past this, extrapolating misses by more than the warp saves
export const LEAD_SAMPLES = 20;

function median(values) {
  const v = values.slice(-LEAD_SAMPLES).sort((a, b) => a - b);
  return v.length ? v[Math.floor(v.length / 2)] : null;
}

// The middle of the newest and oldest camera ages (ms) of the last deltas, in seconds, clamped.
export function sampleAgeSeconds(latenciesMs, oldestAgesMs) {
  const newest = median(latenciesMs), oldest = median(oldestAgesMs);
  if (newest === null && oldest === null) return 0;
  const age = newest === null ? oldest : oldest === null ? newest : (newest + oldest) / 2;
  return Math.min(MAX_LEAD_S, Math.max(0, age / 1000));
}

// Cameras as { eye, lookAt, up, fov }.
export class CameraPredictor {
  constructor() { this.reset(); }

  // Forget the motion (a camera set from outside is no motion of this page's).
  reset() {
    this.last = null;
    this.velocity = null;
  }

  // The camera shown at display time t (seconds).
  observe(t, camera) {
    if (this.last) {
      const dt = t - this.last.t;
      this.velocity = dt > 0 && dt <= MAX_GAP_S
        ? { eye: camera.eye.map((a, i) => (a - this.last.camera.eye[i]) / dt),
            lookAt: camera.lookAt.map((a, i) => (a - this.last.camera.lookAt[i]) / dt) }
        : null;
    }
    this.last = { t, camera: copyCamera(camera) };
  }

  // The last observed camera moved on by leadSeconds along its velocity, or null before any.
  predict(leadSeconds) {
    if (!this.last) return null;
    const c = this.last.camera;
    const out = copyCamera(c);
    if (this.velocity && leadSeconds > 0) {
      out.eye = c.eye.map((a, i) => a + this.velocity.eye[i] * leadSeconds);
      out.lookAt = c.lookAt.map((a, i) => a + this.velocity.lookAt[i] * leadSeconds);
    }
    return out;
  }
}

export function copyCamera(c) {
  return { eye: [...c.eye], lookAt: [...c.lookAt], up: [...c.up], fov: c.fov };
}

export function sameCamera(a, b) {
  if (!a || !b) return false;
  for (const k of ['eye', 'lookAt', 'up']) for (let i = 0; i < 3; ++i) if (a[k][i] !== b[k][i]) return false;
  return a.fov === b.fov;
}

// Mouse and keyboard steering: orbit around the target (left drag), pan (right or shift drag),
// zoom (wheel), fly with WASD (Q/E down and up). `changed` tells the client to send the camera.

const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const scale = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const length = (a) => Math.sqrt(dot(a, a));
const normalize = (a) => scale(a, 1 / (length(a) || 1));

export class CameraControls {
  constructor(element, camera, { flySpeed = 0.25 } = {}) {
    this.camera = { eye: [...camera.eye], lookAt: [...camera.lookAt], up: [...camera.up], fov: camera.fov };
    this.changed = false;
    this.keys = new Set();
    this.flySpeed = flySpeed;
    let last = null, mode = null;
    element.addEventListener('contextmenu', (e) => e.preventDefault());
    element.addEventListener('pointerdown', (e) => {
      element.setPointerCapture(e.pointerId);
      element.focus();
      last = [e.clientX, e.clientY];
      mode = e.button === 2 || e.shiftKey ? 'pan' : 'orbit';
    });
    element.addEventListener('pointermove', (e) => {
      if (!last) return;
      const dx = e.clientX - last[0], dy = e.clientY - last[1];
      last = [e.clientX, e.clientY];
      if (mode === 'orbit') this.orbit(dx * 0.008, dy * 0.008);
      else this.pan(dx, dy, element.clientHeight || 1);
    });
    const end = () => { last = null; };
    element.addEventListener('pointerup', end);
    element.addEventListener('pointercancel', end);
    element.addEventListener('wheel', (e) => { e.preventDefault(); this.zoom(Math.exp(e.deltaY * 0.001)); }, { passive: false });
    element.addEventListener('keydown', (e) => this.keys.add(e.key.toLowerCase()));
    element.addEventListener('keyup', (e) => this.keys.delete(e.key.toLowerCase()));
    element.addEventListener('blur', () => this.keys.clear());
  }

  set(camera) {
    this.camera = { eye: [...camera.eye], lookAt: [...camera.lookAt], up: [...camera.up], fov: camera.fov };
  }

  orbit(yaw, pitch) {
    const c = this.camera;
    let offset = sub(c.eye, c.lookAt);
    const up = normalize(c.up);
    const r = length(offset);
    // Yaw about up, then pitch about the right axis, stopping short of the poles.
    const rot = (v, axis, a) => add(add(scale(v, Math.cos(a)), scale(cross(axis, v), Math.sin(a))),
                                     scale(axis, dot(axis, v) * (1 - Math.cos(a))));
    offset = rot(offset, up, -yaw);
    const right = normalize(cross(offset, up));
    const next = rot(offset, right, -pitch);
    if (Math.abs(dot(normalize(next), up)) < 0.995) offset = next;
    c.eye = add(c.lookAt, scale(normalize(offset), r));
    this.changed = true;
  }

  pan(dx, dy, viewHeight) {
    const c = this.camera;
    const forward = sub(c.lookAt, c.eye);
    const distance = length(forward);
    const right = normalize(cross(forward, c.up));
    const up = normalize(cross(right, forward));
    const perPixel = 2 * distance * Math.tan((c.fov * Math.PI) / 360) / viewHeight;
    const move = add(scale(right, -dx * perPixel), scale(up, dy * perPixel));
    c.eye = add(c.eye, move);
    c.lookAt = add(c.lookAt, move);
    this.changed = true;
  }

  zoom(factor) {
    const c = this.camera;
    const offset = sub(c.eye, c.lookAt);
    const r = Math.min(1e5, Math.max(1e-3, length(offset) * factor));
    c.eye = add(c.lookAt, scale(normalize(offset), r));
    this.changed = true;
  }

  // Applies held keys; call once per animation frame with the seconds since the last.
  tick(seconds) {
    const c = this.camera;
    const forward = normalize(sub(c.lookAt, c.eye));
    const right = normalize(cross(forward, c.up));
    const up = normalize(c.up);
    const step = this.flySpeed * Math.max(1, length(sub(c.lookAt, c.eye))) * seconds * 4;
    let move = [0, 0, 0];
    if (this.keys.has('w')) move = add(move, forward);
    if (this.keys.has('s')) move = sub(move, forward);
    if (this.keys.has('d')) move = add(move, right);
    if (this.keys.has('a')) move = sub(move, right);
    if (this.keys.has('e')) move = add(move, up);
    if (this.keys.has('q')) move = sub(move, up);
    if (length(move) === 0) return;
    move = scale(normalize(move), step);
    c.eye = add(c.eye, move);
    c.lookAt = add(c.lookAt, move);
    this.changed = true;
  }
}

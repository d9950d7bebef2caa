// Mouse and keyboard steering, one design shared with the desktop viewer
// (client/frameless_client/camera_controls.py; the same constants and rules, tested in each):
// - orbit (left drag) as three.js OrbitControls: a drag across the view's height turns the eye
//   a full turn about the target; dragging right swings the eye left (the scene turns with the
//   mouse), dragging down lifts the eye (the view looks more downward);
// - the polar angle stays within POLAR_MARGIN of either pole, and the eye stays FLOOR_MARGIN of
//   the scene's size above its floor (the lowest point of its bounds along up) and within
//   ROOM times its size of its centre; the orbit's radius within [MIN_RADIUS, MAX_RADIUS] of it;
// - pan (right or shift drag) moves eye and target with the point under the mouse; zoom (wheel);
//   fly with WASD (Q/E down and up); Home or H returns to the first camera; F fits the scene's
//   bounds in view, looking the same way.
// `changed` tells the client to send the camera; `jumped`, that it moved by a jump (Home, F), no
// motion a client should extrapolate (camera_prediction.js).

const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
const add = (a, b) => [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
const scale = (a, s) => [a[0] * s, a[1] * s, a[2] * s];
const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const length = (a) => Math.sqrt(dot(a, a));
const normalize = (a) => scale(a, 1 / (length(a) || 1));
const clamp = (v, lo, hi) => Math.min(hi, Math.max(lo, v));

export const POLAR_MARGIN = 0.01;     // radians from either pole
export const FLOOR_MARGIN = 0.01;     // of the scene's size, above its floor
export const ROOM = 10;               // the eye within this many sizes of the scene's centre
export const MIN_RADIUS = 1e-3, MAX_RADIUS = 10;  // the orbit's radius, in sizes
export const ROTATE_PER_HEIGHT = 2 * Math.PI;     // radians for a drag across the view's height

const copy = (c) => ({ eye: [...c.eye], lookAt: [...c.lookAt], up: [...c.up], fov: c.fov });

export class CameraControls {
  // bounds: the hello's scene bounds ({min, max}) or null (then only the poles and radius limits).
  constructor(element, camera, { flySpeed = 0.25, bounds = null } = {}) {
    this.camera = copy(camera);
    this.home = copy(camera);
    this.bounds = bounds;
    this.changed = false;
    this.keys = new Set();
    this.flySpeed = flySpeed;
    if (element) this.listen(element);
  }

  listen(element) {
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
      const height = element.clientHeight || 1;
      if (mode === 'orbit') this.orbit(dx, dy, height);
      else this.pan(dx, dy, height);
    });
    const end = () => { last = null; };
    element.addEventListener('pointerup', end);
    element.addEventListener('pointercancel', end);
    element.addEventListener('wheel', (e) => { e.preventDefault(); this.zoom(Math.exp(e.deltaY * 0.001)); }, { passive: false });
    element.addEventListener('keydown', (e) => {
      const key = e.key.toLowerCase();
      if (key === 'home' || key === 'h') this.reset();
      else if (key === 'f') this.fit();
      else this.keys.add(key);
    });
    element.addEventListener('keyup', (e) => this.keys.delete(e.key.toLowerCase()));
    element.addEventListener('blur', () => this.keys.clear());
  }

  // Another client's camera, or a new hello's (home too, with home = true; or homeCamera, the
  // hello's scene camera, where Home goes back to).
  set(camera, { home = false, homeCamera = null, bounds } = {}) {
    this.camera = copy(camera);
    if (homeCamera) this.home = copy(homeCamera);
    else if (home) this.home = copy(camera);
    if (bounds !== undefined) this.bounds = bounds;
  }

  // The scene's size (its bounds' diagonal), centre, and floor height along up; null without bounds.
  scene() {
    if (!this.bounds) return null;
    const { min, max } = this.bounds;
    const up = normalize(this.camera.up);
    const size = Math.max(1e-6, length(sub(max, min)));
    let floor = Infinity;
    for (const x of [min[0], max[0]]) for (const y of [min[1], max[1]]) for (const z of [min[2], max[2]])
      floor = Math.min(floor, dot([x, y, z], up));
    return { size, centre: scale(add(min, max), 0.5), floor: floor + FLOOR_MARGIN * size, up };
  }

  orbit(dx, dy, viewHeight) {
    const c = this.camera;
    const up = normalize(c.up);
    const offset = sub(c.eye, c.lookAt);
    const r = length(offset);
    // Spherical coordinates about up: polar from up, azimuth in the plane across it.
    const polar0 = Math.acos(clamp(dot(offset, up) / (r || 1), -1, 1));
    let across = sub(offset, scale(up, dot(offset, up)));
    if (length(across) < 1e-9 * r) across = normalize(cross(up, Math.abs(up[0]) < 0.9 ? [1, 0, 0] : [0, 1, 0]));
    const u = normalize(across), v = cross(up, u);
    const turn = ROTATE_PER_HEIGHT / (viewHeight || 1);
    const azimuth = -dx * turn;  // about up: the eye swings against the drag
    let polar = clamp(polar0 - dy * turn, POLAR_MARGIN, Math.PI - POLAR_MARGIN);
    polar = this.polarAboveFloor(polar, r);
    const direction = add(scale(u, Math.cos(azimuth)), scale(v, Math.sin(azimuth)));
    c.eye = add(c.lookAt, add(scale(up, r * Math.cos(polar)), scale(direction, r * Math.sin(polar))));
    this.changed = true;
  }

  // The largest polar angle at most `polar` that keeps an eye at radius r above the floor.
  polarAboveFloor(polar, r) {
    const s = this.scene();
    if (!s) return polar;
    const height = dot(this.camera.lookAt, s.up);
    const lowest = Math.acos(clamp((s.floor - height) / r, -1, 1));  // eye at the floor
    return Math.max(POLAR_MARGIN, Math.min(polar, lowest));
  }

  pan(dx, dy, viewHeight) {
    const c = this.camera;
    const forward = sub(c.lookAt, c.eye);
    const distance = length(forward);
    const right = normalize(cross(forward, c.up));
    const up = normalize(cross(right, forward));
    const perPixel = (2 * distance * Math.tan((c.fov * Math.PI) / 360)) / (viewHeight || 1);
    this.move(add(scale(right, -dx * perPixel), scale(up, dy * perPixel)));
  }

  zoom(factor) {
    const c = this.camera;
    const offset = sub(c.eye, c.lookAt);
    const s = this.scene();
    const [lo, hi] = s ? [MIN_RADIUS * s.size, MAX_RADIUS * s.size] : [1e-3, 1e5];
    let r = clamp(length(offset) * factor, lo, hi);
    const direction = normalize(offset);
    if (s && dot(direction, s.up) < 0) {  // the eye below the target: not through the floor
      const room = dot(c.lookAt, s.up) - s.floor;
      if (room > 0) r = Math.min(r, room / -dot(direction, s.up));
    }
    c.eye = add(c.lookAt, scale(direction, r));
    this.changed = true;
  }

  // Eye and target by `delta`, then back above the floor and into the room.
  move(delta) {
    const c = this.camera;
    let eye = add(c.eye, delta);
    const s = this.scene();
    if (s) {
      const below = s.floor - dot(eye, s.up);
      if (below > 0) delta = add(delta, scale(s.up, below));
      eye = add(c.eye, delta);
      const away = sub(eye, s.centre), limit = ROOM * s.size;
      if (length(away) > limit) delta = add(delta, scale(normalize(away), limit - length(away)));
    }
    c.eye = add(c.eye, delta);
    c.lookAt = add(c.lookAt, delta);
    this.changed = true;
  }

  reset() {
    this.camera = copy(this.home);
    this.changed = true;
    this.jumped = true;
  }

  // The scene's bounding sphere in view, looking the way the camera looks now.
  fit() {
    const s = this.scene();
    if (!s) return;
    const c = this.camera;
    const forward = normalize(sub(c.lookAt, c.eye));
    const radius = s.size / 2;
    const distance = radius / Math.sin((c.fov * Math.PI) / 360);
    c.lookAt = [...s.centre];
    c.eye = sub(s.centre, scale(forward, distance));
    this.changed = true;
    this.jumped = true;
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
    this.move(scale(normalize(move), step));
  }
}

// The page: wires transport, protocol client, display and controls, and keeps the HUD.
import { Transport } from './transport.js';
import { StreamClient } from './stream_client.js';
import { Display, decodeJpegInBrowser } from './display.js';
import { CameraControls } from './camera_controls.js';
import { CameraPredictor, copyCamera, sampleAgeSeconds, sameCamera } from './camera_prediction.js';

const $ = (id) => document.getElementById(id);
const params = new URLSearchParams(location.search);
const session = params.get('session');
// The server's token, when it has one, comes in the page's URL (the one `frameless serve`
// prints) and goes on in the WebSocket's; it is then taken out of the address bar.
const token = params.get('token');
const wsQuery = new URLSearchParams();
if (session) wsQuery.set('session', session);
if (token) wsQuery.set('token', token);
const wsUrl = `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/ws${wsQuery.size ? `?${wsQuery}` : ''}`;
if (token) {
  params.delete('token');
  history.replaceState(null, '', `${location.pathname}${params.size ? `?${params}` : ''}`);
}

const canvas = $('view');
const display = new Display(canvas);
const client = new StreamClient(new Transport(wsUrl), { encoding: $('encoding').value, jpegDecoder: decodeJpegInBrowser });
let controls = null;
let viewpoints = [];  // the scene's model cameras (hello scene.cameras), as the controls hold cameras
// While warping, the camera sent is the one this page expects to show when its pixels arrive.
const predictor = new CameraPredictor();
let sentCamera = null;

// What tests and scripts can read: window.frameless.
const state = { cameraSeq: 0, reflectedSeq: 0, deltas: 0, settingsEchoes: 0, session: null, width: 0, height: 0, errors: [] };
window.frameless = state;

// Connection feedback: once the stream was up, losing it dims the stale picture and says why and
// when the next try comes (the close code and reason, a countdown). A refusal (a missing or wrong
// token, say) is said at once, streamed or not: the page does not try again.
let streamedOnce = false, retryAt = 0, lastClose = '', unanswered = false;
function showOffline() {
  const overlay = $('offline');
  const refused = state.connection === 'refused';
  const down = (streamedOnce || refused) && state.connection !== 'streaming';
  overlay.hidden = !down;
  canvas.classList.toggle('stale', down);
  if (!down) return;
  const seconds = Math.max(0, (retryAt - performance.now()) / 1000);
  overlay.textContent = `${refused ? 'refused by the server' : 'disconnected'}${lastClose ? ` (${lastClose})` : ''}` +
    `${unanswered ? '; the server does not answer' : ''}: ` +
    (retryAt ? (seconds > 0 ? `retrying in ${seconds.toFixed(1)} s` : 'retrying…') : 'not retrying');
}
client.onstate = (s, detail) => {
  $('status').textContent = detail ? `${s}: ${detail}` : s;
  state.connection = s;
  if (s === 'streaming') { streamedOnce = true; retryAt = 0; lastClose = ''; unanswered = false; }
  showOffline();
};
client.onclosed = (code, reason) => {
  // A retry that never connected ends as 1006 too: that is not why the stream ended, so the
  // close that ended it (1001, the server shutting down, say) stays shown.
  if (state.connection === 'connecting' && streamedOnce) unanswered = true;
  else lastClose = code ? `${code}${reason ? ` ${reason}` : ''}` : '';
  retryAt = 0;
  $('render-still').disabled = false;  // a still in progress is lost with the connection
  $('still-status').textContent = '';
};
client.transport.onretry = (ms) => { retryAt = performance.now() + ms; };
client.onerror = (e) => { state.errors.push(String(e.message || e)); console.warn(e); };
client.onhello = (h) => {
  display.resize(h.width, h.height);
  const toControls = (c) => ({ eye: c.eye, lookAt: c.look_at, up: c.up, fov: c.fov });
  const camera = toControls(h.camera);
  // Home is the scene's own camera (the session's may have moved since it began).
  const homeCamera = h.scene.camera ? toControls(h.scene.camera) : camera;
  if (!controls) controls = new CameraControls(canvas, camera, { bounds: h.scene.bounds });
  controls.set(camera, { homeCamera, bounds: h.scene.bounds });
  predictor.reset();  // a hello's camera is no motion either
  sentCamera = copyCamera(controls.camera);
  // The scenes this server serves; the picker shows only when there is a choice.
  const scenes = h.scenes || [h.scene.name];
  $('scene').replaceChildren(...scenes.map((name) => new Option(name, name, false, name === h.scene.name)));
  $('scene-label').hidden = scenes.length < 2;
  // A model file's own cameras (hello scene.cameras): picking one sends it as this camera.
  viewpoints = (h.scene.cameras || []).map(toControls);
  $('viewpoint').replaceChildren(new Option('–', ''),
    ...(h.scene.cameras || []).map((c, i) => new Option(c.name || `camera ${i}`, String(i))));
  $('viewpoint-label').hidden = viewpoints.length === 0;
  $('scene-notes').textContent = (h.scene.notes || []).join('\n');
  $('scene-notes').hidden = !(h.scene.notes || []).length;
  $('alpha').value = h.settings.alpha;
  $('alpha-value').textContent = h.settings.alpha;
  $('jitter').checked = h.settings.jitter;
  $('reproject').checked = h.settings.reproject !== false;
  $('shadows').checked = h.settings.shadows;
  showIsovalues(h.scene.volumes || [], h.settings.isovalues || []);
  display.warping = $('warp').checked;
  // Geometry lets the page warp to the camera it shows; in a View of its own the server's
  // reprojection is then redundant (a shared session's is left to all).
  // Warping, it wants geometry, takes JPEG while the camera moves on a slow link (every tile
  // exact once it stands), and needs no server reprojection (unless others share the session).
  if (display.warping) {
    client.sendSettings(session ? { geometry: true, lossy_while_moving: true }
      : { geometry: true, lossy_while_moving: true, reproject: false });
  }
  // The menu offers what this server encodes (the hello's list), with the one in use selected.
  const menu = $('encoding');
  menu.replaceChildren(...h.encodings.map((name) => new Option(name, name, false, name === h.encoding)));
  Object.assign(state, { session: h.session, width: h.width, height: h.height, scene: h.scene.name,
                         hello: { camera: h.camera, bounds: h.scene.bounds, sceneCamera: h.scene.camera } });
  followWindow();
};
client.ondelta = (delta, rgb) => { display.apply(delta, rgb); state.deltas += 1; state.reflectedSeq = client.reflectedSeq; };
client.oncamera = (camera) => {
  if (!controls) return;
  controls.set(camera);
  // Another client's camera: no motion of this page's to extrapolate, nothing to send back.
  predictor.reset();
  sentCamera = copyCamera(controls.camera);
};
client.onsettings = (s) => {
  if (s.jpeg_quality) {
    $('jpeg-quality').value = s.jpeg_quality;
    $('jpeg-quality-value').textContent = s.jpeg_quality;
  }
  $('alpha').value = s.alpha;
  $('alpha-value').textContent = s.alpha;
  $('jitter').checked = s.jitter;
  $('reproject').checked = s.reproject !== false;
  $('shadows').checked = s.shadows;
  state.isovalues = s.isovalues || [];
  state.settingsEchoes += 1;
  // Echoes older than the isovalues this page sent last would move its sliders back (and a slider
  // yet to be sent would send the old value): until the server's echo shows ours, ours stay.
  const values = s.isovalues || [];
  if (isovaluesSent && values.length === isovaluesSent.length &&
      values.every((v, i) => Math.fround(v) === Math.fround(isovaluesSent[i]))) isovaluesSent = null;
  if (isovaluesPending || isovaluesSent) return;
  // Another client's isovalues; a slider being dragged here keeps the user's.
  values.forEach((v, i) => {
    const slider = document.getElementById(`isovalue-${i}`);
    if (slider && document.activeElement !== slider) {
      slider.value = v;
      document.getElementById(`isovalue-${i}-value`).textContent = formatIsovalue(v);
    }
  });
};

// One slider per volume (hello.scene.volumes), over the values of its samples. Values go to the
// server at most once per displayed frame, however fast the slider moves.
const formatIsovalue = (v) => Number(v.toPrecision(4)).toString();
let isovaluesPending = false;  // a move of a slider waits for the next frame to be sent
let isovaluesSent = null;  // the values sent last, until an echo shows them
function showIsovalues(volumes, values) {
  const box = $('isovalues');
  isovaluesSent = null;  // a hello's values are the session's
  box.hidden = volumes.length === 0;
  box.replaceChildren(...volumes.map((v, i) => {
    const label = document.createElement('label');
    const slider = Object.assign(document.createElement('input'), {
      type: 'range', id: `isovalue-${i}`, min: v.min, max: v.max, step: 'any',
      value: values[i] ?? v.isovalue });
    const shown = Object.assign(document.createElement('output'), {
      id: `isovalue-${i}-value`, textContent: formatIsovalue(Number(slider.value)) });
    slider.addEventListener('input', () => {
      shown.textContent = formatIsovalue(Number(slider.value));
      if (isovaluesPending) return;
      isovaluesPending = true;
      requestAnimationFrame(() => {
        isovaluesPending = false;
        const sliders = [...box.querySelectorAll('input[type=range]')];
        isovaluesSent = sliders.map((s) => Number(s.value));
        client.sendSettings({ isovalues: isovaluesSent });
      });
    });
    label.append(volumes.length > 1 ? `isovalue ${i + 1} ` : 'isovalue ', slider, shown);
    return label;
  }));
}

$('alpha').addEventListener('input', (e) => {
  $('alpha-value').textContent = e.target.value;
  client.sendSettings({ alpha: Number(e.target.value) });
});
$('jitter').addEventListener('change', (e) => client.sendSettings({ jitter: e.target.checked }));
$('reproject').addEventListener('change', (e) => client.sendSettings({ reproject: e.target.checked }));
$('shadows').addEventListener('change', (e) => client.sendSettings({ shadows: e.target.checked }));
$('encoding').addEventListener('change', (e) => client.sendSettings({ encoding: e.target.value }));
$('jpeg-quality').addEventListener('input', (e) => {
  $('jpeg-quality-value').textContent = e.target.value;
  client.sendSettings({ jpeg_quality: Number(e.target.value) });
});

// The render size follows the window (its device pixels times the chosen scale, within the
// server's limits) in a View of this page's own; a shared session keeps its size, as the size is
// the session's. `?scale=server` (or the menu) keeps the server's size.
if (params.get('scale')) $('scale').value = params.get('scale');
let resizeTimer = null;
function followWindow() {
  const scale = Number($('scale').value);
  if (!client.hello || session || !scale) return;
  clearTimeout(resizeTimer);
  resizeTimer = setTimeout(() => {  // once the window stops changing, not at every step of a drag
    const l = client.hello.limits, dpr = window.devicePixelRatio || 1;
    const clamp = (v, lo, hi) => Math.min(hi, Math.max(lo, Math.round(v)));
    const width = clamp(window.innerWidth * dpr * scale, l.min_width, l.max_width);
    const height = clamp(window.innerHeight * dpr * scale, l.min_height, l.max_height);
    if (width !== state.width || height !== state.height) client.sendSettings({ width, height });
  }, 250);
}
window.addEventListener('resize', followWindow);
$('scale').addEventListener('change', followWindow);
$('warp').addEventListener('change', (e) => {
  display.warping = e.target.checked;
  client.sendSettings({ geometry: e.target.checked });
});

// One loop at the display's rate: steer, send the camera while it moves, draw, acknowledge.
let lastFrame = performance.now(), frames = 0;
let hudTime = lastFrame, hudStats = { deltas: 0, bytes: 0, pixels: 0 };
function frame(now) {
  const seconds = Math.min(0.1, (now - lastFrame) / 1000);
  lastFrame = now;
  if (controls) {
    controls.tick(seconds);
    state.camera = controls.camera;
    let camera = controls.changed ? controls.camera : null;
    if (controls.jumped) predictor.reset();  // Home or F: a jump, not a motion
    controls.jumped = false;
    if (display.warping && $('predict').checked) {
      predictor.observe(now / 1000, controls.camera);
      const predicted = predictor.predict(sampleAgeSeconds(client.stats.latencies, client.stats.oldestAges));
      // The motion just ended: the real camera goes out once prediction has nothing to add.
      if (controls.changed || (sentCamera && !sameCamera(predicted, sentCamera))) camera = predicted;
    }
    if (camera) {
      client.sendCamera(camera);
      sentCamera = copyCamera(camera);
      state.sentCamera = sentCamera;
      state.cameraSeq = client.cameraSeq;
      controls.changed = false;
    }
  }
  display.draw(controls && controls.camera);
  if (streamedOnce && state.connection !== 'streaming') showOffline();
  frames += 1;
  if (now - hudTime >= 500) updateHud(now);
  requestAnimationFrame(frame);
}

function updateHud(now) {
  const dt = (now - hudTime) / 1000;
  const s = client.stats;
  const fmt = (v, digits = 1) => (Number.isFinite(v) ? v.toFixed(digits) : '–');
  $('hud-fps').textContent = fmt(frames / dt, 0);
  $('hud-deltas').textContent = fmt((s.deltas - hudStats.deltas) / dt, 0);
  $('hud-pixels').textContent = fmt((s.pixels - hudStats.pixels) / dt / 1e6, 2);
  $('hud-mbits').textContent = fmt(((s.bytes - hudStats.bytes) * 8) / dt / 1e6, 1);
  const recent = s.latencies.slice(-20).sort((a, b) => a - b);
  $('hud-latency').textContent = recent.length ? fmt(recent[Math.floor(recent.length / 2)], 0) : '–';
  const oldest = s.oldestAges.slice(-20).sort((a, b) => a - b);
  $('hud-oldest').textContent = oldest.length ? fmt(oldest[Math.floor(oldest.length / 2)], 0) : '–';
  if (s.oldestAges.length > 1000) s.oldestAges.splice(0, s.oldestAges.length - 1000);
  $('hud-seq').textContent = String(client.cameraSeq);
  // The server's estimate of this link (stats.link, PROTOCOL.md) and what the stream sends.
  const link = client.serverStats?.link ?? {};
  $('hud-link-rate').textContent = fmt(link.rate_mbit_per_s ?? NaN, 1);
  $('hud-link-rtt').textContent = fmt(link.min_rtt_ms ?? NaN, 0);
  $('hud-link-flight').textContent = link.in_flight_bytes === undefined ? '–'
    : `${fmt(link.in_flight_bytes / 1e3, 0)} / ${fmt(link.window_bytes / 1e3, 0)}`;
  // The quality is the server's choice for JPEG while moving (stats.link.jpeg_quality).
  $('hud-encoding').textContent = s.encoding === 'jpeg' && link.jpeg_quality
    ? `jpeg q${link.jpeg_quality}` : (s.encoding ?? '–');
  if (s.latencies.length > 1000) s.latencies.splice(0, s.latencies.length - 1000);
  Object.assign(state, { fps: frames / dt, latencies: [...s.latencies] });
  hudStats = { deltas: s.deltas, bytes: s.bytes, pixels: s.pixels };
  hudTime = now;
  frames = 0;
}

// Help, the panel and fullscreen: keys anywhere on the page (the canvas's own keys steer).
const toggle = (id, show = $(id).hidden) => { $(id).hidden = !show; };
window.addEventListener('keydown', (e) => {
  if (e.target instanceof HTMLInputElement || e.target instanceof HTMLSelectElement) return;
  if (e.key === '?') toggle('help');
  else if (e.key === 'Escape') toggle('help', false);
  else if (e.key.toLowerCase() === 'p') toggle('panel');
});
$('help-button').addEventListener('click', () => toggle('help'));
$('hide-panel').addEventListener('click', () => toggle('panel', false));
$('fullscreen').addEventListener('click', () => {
  if (document.fullscreenElement) document.exitFullscreen();
  else document.documentElement.requestFullscreen().catch((e) => state.errors.push(String(e)));
});

// Stills: what is shown, as a PNG; the camera, as the JSON `frameless render --camera` takes.
$('save-png').addEventListener('click', () => {
  canvas.toBlob((blob) => {
    const link = document.createElement('a');
    link.href = URL.createObjectURL(blob);
    link.download = `frameless-${state.session || 'view'}-${state.width}x${state.height}.png`;
    link.click();
    setTimeout(() => URL.revokeObjectURL(link.href), 10000);
  }, 'image/png');
});
// Scenes by name: the picker, and N for the next one. The picker shows the scene asked for last
// (the session's again on its hello, or on a refusal), so N pressed twice while a View is built
// steps twice, not to the same scene again.
$('scene').addEventListener('change', (e) => client.switchScene(e.target.value));
$('viewpoint').addEventListener('change', (e) => {
  const chosen = viewpoints[Number(e.target.value)];
  if (!chosen || !controls) return;
  controls.set(chosen);
  controls.changed = true;
  controls.jumped = true;
});
canvas.addEventListener('keydown', (e) => {
  if (e.key.toLowerCase() !== 'n' || !client.hello || !client.hello.scenes || client.hello.scenes.length < 2) return;
  const names = client.hello.scenes;
  const asked = names.includes($('scene').value) ? $('scene').value : client.hello.scene.name;
  $('scene').value = names[(names.indexOf(asked) + 1) % names.length];
  client.switchScene($('scene').value);
});

// Stills rendered by the server at N samples per pixel, from the view shown; saved as a PNG.
const stillStatus = (text) => { $('still-status').textContent = text; };
$('render-still').addEventListener('click', () => {
  const samples = Number($('still-samples').value);
  if (client.requestStill(samples)) {
    $('render-still').disabled = true;
    stillStatus('rendering…');
  }
});
client.onstillprogress = (m) => stillStatus(`${Math.round((100 * m.rows_done) / Math.max(1, m.rows))}%`);
client.onstill = ({ metadata, png }) => {
  $('render-still').disabled = false;
  const m = metadata;
  stillStatus(`${m.width}x${m.height}, ${m.samples} spp, ${m.seconds.toFixed(1)} s`);
  state.still = { metadata: m, bytes: png.length, png: Array.from(png.subarray(0, 8)) };
  const link = document.createElement('a');
  link.href = URL.createObjectURL(new Blob([png], { type: 'image/png' }));
  link.download = `frameless-${m.scene}-${m.width}x${m.height}-${m.samples}spp.png`;
  link.click();
  setTimeout(() => URL.revokeObjectURL(link.href), 10000);
};
client.onservererror = (m) => {
  state.errors.push(`${m.code}: ${m.message}`);
  if (m.for === 'still') {
    $('render-still').disabled = false;
    stillStatus(m.message.replace(/^still: /, ''));
  }
  if (m.for === 'scene' && client.hello) $('scene').value = client.hello.scene.name;
  if (m.for === 'settings' && m.field === 'isovalues') isovaluesSent = null;  // refused: the next echo is the session's
};

$('copy-camera').addEventListener('click', () => {
  if (!controls) return;
  const c = controls.camera;
  state.copiedCamera = JSON.stringify({ eye: c.eye, look_at: c.lookAt, up: c.up, fov: c.fov });
  if (navigator.clipboard) navigator.clipboard.writeText(state.copiedCamera).catch((e) => state.errors.push(String(e)));
});

client.start();
requestAnimationFrame(frame);

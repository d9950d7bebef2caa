// Camera prediction (js/camera_prediction.js) against the cases the Python client is tested on
// too (proto/vectors/camera_prediction.json).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { CameraPredictor, sampleAgeSeconds, sameCamera, copyCamera } from '../js/camera_prediction.js';

const file = fileURLToPath(new URL('../../../proto/vectors/camera_prediction.json', import.meta.url));
const { cases } = JSON.parse(readFileSync(file, 'utf8'));
const near = (a, b, what) => assert.ok(Math.abs(a - b) <= 1e-9, `${what}: ${a} against ${b}`);

for (const c of cases) {
  test(`camera prediction: ${c.name}`, () => {
    const lead = sampleAgeSeconds(c.latencies_ms, c.oldest_ages_ms);
    near(lead, c.lead_s, 'the lead');
    const p = new CameraPredictor();
    for (const o of c.observed) p.observe(o.t, { eye: o.eye, lookAt: o.look_at, up: o.up, fov: o.fov });
    const got = p.predict(lead);
    if (c.predicted === null) {
      assert.equal(got, null);
      return;
    }
    for (let i = 0; i < 3; ++i) {
      near(got.eye[i], c.predicted.eye[i], `eye[${i}]`);
      near(got.lookAt[i], c.predicted.look_at[i], `lookAt[${i}]`);
      near(got.up[i], c.predicted.up[i], `up[${i}]`);
    }
    assert.equal(got.fov, c.predicted.fov);
  });
}

test('camera prediction: reset forgets the motion, and predictions are copies', () => {
  const p = new CameraPredictor();
  p.observe(1.0, { eye: [0, 0, 0], lookAt: [0, 0, -1], up: [0, 1, 0], fov: 40 });
  p.observe(1.016, { eye: [1, 0, 0], lookAt: [1, 0, -1], up: [0, 1, 0], fov: 40 });
  assert.ok(p.predict(0.05).eye[0] > 1);
  p.reset();
  assert.equal(p.predict(0.05), null);
  const shown = { eye: [5, 0, 0], lookAt: [5, 0, -1], up: [0, 1, 0], fov: 40 };
  p.observe(1.03, shown);
  assert.ok(sameCamera(p.predict(0.05), shown), 'a camera after a reset is not extrapolated from the one before');
  p.predict(0.05).eye[0] = 99;
  shown.eye[1] = 7;
  assert.equal(p.predict(0).eye[0], 5);
  assert.equal(p.predict(0).eye[1], 0, 'the observed camera was copied');
  const c = copyCamera(shown);
  assert.ok(sameCamera(c, shown));
  c.fov = 41;
  assert.ok(!sameCamera(c, shown));
});

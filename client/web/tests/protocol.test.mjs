// The shared golden vectors of proto/vectors/, decoded by the browser client's protocol module
// (the C++ server and the Python client decode the same files in their own tests).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import * as protocol from '../js/protocol.js';

const vectorsDir = fileURLToPath(new URL('../../../proto/vectors/', import.meta.url));
const { vectors } = JSON.parse(readFileSync(vectorsDir + 'vectors.json', 'utf8'));
const read = (name) => new Uint8Array(readFileSync(vectorsDir + name));

function expectedRgb(v) {
  const out = [];
  for (const t of v.tiles) {
    const r = protocol.tileRect(v.width, v.height, v.tile_size, t);
    for (let y = r.y0; y < r.y0 + r.h; y++)
      for (let x = r.x0; x < r.x0 + r.w; x++) out.push((x * 6) % 256, (y * 12) % 256, (40 + 70 * t) % 256);
  }
  return Uint8Array.from(out);
}

for (const v of vectors.filter((x) => x.kind === 'delta' && x.encoding !== 'jpeg')) {
  test(`delta ${v.file} decodes to what it describes`, async () => {
    const d = protocol.parseDelta(read(v.file));
    assert.equal(d.encoding, v.encoding);
    assert.equal(d.sequence, v.sequence);
    assert.equal(d.cameraSequence, v.camera_sequence);
    assert.equal(d.cameraClientTime, v.camera_client_time);
    assert.equal(d.oldestCameraSequence, v.oldest_camera_sequence);
    assert.equal(d.oldestCameraClientTime, v.oldest_camera_client_time);
    assert.equal(d.serverTimeMs, v.server_time_ms);
    assert.deepEqual([d.width, d.height, d.tileSize], [v.width, v.height, v.tile_size]);
    assert.deepEqual(d.tiles, v.tiles);
    const rgb = await protocol.decodePayload(d);
    assert.deepEqual(Uint8Array.from(rgb), expectedRgb(v));
    assert.equal(d.geometry !== null, 'geometry' in v);
    if (d.geometry) {
      assert.deepEqual(d.geometry.cameras.map((c) => Array.from(c)), v.geometry.cameras);
      assert.deepEqual(Array.from(d.geometry.depth), v.geometry.depth.map((x) => (x === null ? Infinity : x)));
      assert.deepEqual(Array.from(d.geometry.cameraOf), v.geometry.camera_of);
    }
  });
}

test('geometry becomes homogeneous world points: eye + depth dir, the direction for the sky, zeros for none', () => {
  const v = vectors.find((x) => x.file === 'delta_geometry.bin');
  const d = protocol.parseDelta(read(v.file));
  const points = new Float32Array(v.width * v.height * 4);
  protocol.applyGeometry(d, points);
  const at = (x, y) => Array.from(points.subarray((y * v.width + x) * 4, (y * v.width + x) * 4 + 4));
  // (1, 0): camera 1, depth 1 + 1/4; (0, 0): camera 0, x % 7 == 0: the background; (2, 0): none.
  const c = v.geometry.cameras[1], depth = v.geometry.depth[1]; // 1.25 as decoded
  const dir = [0, 1, 2].map((k) => c[3 + k] + 1.5 * c[6 + k] + 0.5 * c[9 + k]);
  at(1, 0).slice(0, 3).forEach((value, k) => assert.ok(Math.abs(value - (c[k] + depth * dir[k])) < 1e-5, `${k}: ${value}`));
  assert.equal(at(1, 0)[3], 1);
  const c0 = v.geometry.cameras[0];
  const sky = [0, 1, 2].map((k) => c0[3 + k] + 0.5 * c0[6 + k] + 0.5 * c0[9 + k]);
  at(0, 0).slice(0, 3).forEach((value, k) => assert.ok(Math.abs(value - sky[k]) < 1e-6));
  assert.equal(at(0, 0)[3], 0);
  assert.deepEqual(at(2, 0), [0, 0, 0, 0]);
  assert.deepEqual(at(16, 16), [0, 0, 0, 0], 'tile 4 was not in the delta');
});

test('the jpeg delta parses and hands its atlas to the injected decoder', async () => {
  const v = vectors.find((x) => x.file === 'delta_jpeg.bin');
  const d = protocol.parseDelta(read(v.file));
  assert.deepEqual(d.tiles, v.tiles);
  let seen = null;
  // A stand-in decoder: the real one is the browser's (checked by the browser test).
  const cols = Math.ceil(Math.sqrt(v.tiles.length)), rows = Math.ceil(v.tiles.length / cols);
  const fake = async (bytes) => {
    seen = bytes;
    return { width: cols * v.tile_size, height: rows * v.tile_size, data: new Uint8ClampedArray(cols * rows * v.tile_size ** 2 * 4) };
  };
  const rgb = await protocol.decodePayload(d, fake);
  assert.equal(rgb.length, v.rgb_bytes);
  assert.equal(seen[0], 0xff);
  assert.equal(seen[1], 0xd8, 'the payload is a JPEG');
});

test('tiles land where the protocol says', async () => {
  const v = vectors.find((x) => x.file === 'delta_raw.bin');
  const d = protocol.parseDelta(read(v.file));
  const fb = new Uint8Array(v.width * v.height * 3);
  const rows = protocol.applyTiles(d, await protocol.decodePayload(d), fb);
  assert.deepEqual(rows, { top: 0, bottom: 20 });
  const at = (x, y) => Array.from(fb.subarray((y * v.width + x) * 3, (y * v.width + x) * 3 + 3));
  assert.deepEqual(at(32, 16), [(32 * 6) % 256, (16 * 12) % 256, (40 + 70 * 5) % 256]);
  assert.deepEqual(at(16, 16), [0, 0, 0], 'tile 4 was not in the delta');
});

for (const v of vectors.filter((x) => x.kind === 'bad_delta')) {
  test(`bad delta ${v.file} is refused`, async () => {
    await assert.rejects(async () => protocol.decodePayload(protocol.parseDelta(read(v.file))), protocol.ProtocolError);
  });
}

for (const v of vectors.filter((x) => x.kind === 'server_message')) {
  test(`server message ${v.file} parses`, () => {
    assert.equal(protocol.parseServerMessage(readFileSync(vectorsDir + v.file, 'utf8')).type, v.type);
  });
}

test('client message builders match the vectors', () => {
  const camera = JSON.parse(readFileSync(vectorsDir + 'client_camera.json', 'utf8'));
  const built = JSON.parse(protocol.cameraMessage(camera.seq, camera.time,
    { eye: camera.eye, lookAt: camera.look_at, up: camera.up, fov: camera.fov }));
  assert.deepEqual(built, camera);
  assert.deepEqual(JSON.parse(protocol.ack(41)), JSON.parse(readFileSync(vectorsDir + 'client_ack.json', 'utf8')));
  assert.throws(() => protocol.parseServerMessage('{"type":"hello","version":1}'), protocol.ProtocolError);
});

test('the still vector decodes to its metadata and PNG; damaged ones are refused', () => {
  const v = vectors.find((x) => x.kind === 'still');
  const data = read(v.file);
  assert.ok(protocol.isStill(data));
  assert.ok(!protocol.isStill(read('delta_raw.bin')));
  const still = protocol.decodeStill(data);
  assert.deepEqual(still.metadata, v.metadata);
  assert.equal(still.png.length, v.png_bytes);
  const length = data.length - v.png_bytes - 8;
  const damaged = [
    data.subarray(0, 6),
    Uint8Array.from([...data.subarray(0, 4), 0xff, 0xff, 0xff, 0x7f, ...data.subarray(8)]),
    Uint8Array.from([...data.subarray(0, 8), 0x5b, 0x5d, ...data.subarray(10)]),
    Uint8Array.from([...data.subarray(0, 8 + length), 0x47, 0x49, 0x46, 0x38, 0x39, 0x61]),
  ];
  for (const bad of damaged) assert.throws(() => protocol.decodeStill(bad), protocol.ProtocolError);
});

test('scene and still builders match the vectors', () => {
  const json = (name) => JSON.parse(readFileSync(vectorsDir + name, 'utf8'));
  assert.deepEqual(JSON.parse(protocol.sceneMessage('bouncing')), json('client_scene.json'));
  assert.deepEqual(JSON.parse(protocol.stillMessage(16)), json('client_still.json'));
});

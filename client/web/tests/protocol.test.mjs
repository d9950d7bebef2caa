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
  });
}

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
  assert.deepEqual(at(16, 0), [0, 0, 0], 'tile 1 was not in the delta');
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

// The Frameless streaming protocol, version 2 (proto/PROTOCOL.md): message builders and delta
// decoding, geometry included. No DOM here, so node's test runner checks it against proto/vectors/.
import { decompress as zstdDecompress } from 'fzstd';

export const VERSION = 3;
export const HEADER_BYTES = 60;
export const ENCODINGS = ['raw', 'zstd', 'jpeg'];
export const HAS_GEOMETRY = 1;  // header byte 5, the flags
export const NO_CAMERA = 255;

export class ProtocolError extends Error {}

export function tileRect(width, height, tileSize, tile) {
  const cols = Math.ceil(width / tileSize);
  const x0 = (tile % cols) * tileSize;
  const y0 = Math.floor(tile / cols) * tileSize;
  return { x0, y0, w: Math.min(tileSize, width - x0), h: Math.min(tileSize, height - y0) };
}

export function rawPayloadBytes(width, height, tileSize, tiles) {
  let total = 0;
  for (const t of tiles) {
    const r = tileRect(width, height, tileSize, t);
    total += r.w * r.h * 3;
  }
  return total;
}

// Parses a delta's header and tile list; `payload` is still encoded (see decodePayload).
export function parseDelta(buffer) {
  const bytes = buffer instanceof Uint8Array ? buffer : new Uint8Array(buffer);
  if (bytes.length < HEADER_BYTES) throw new ProtocolError('delta shorter than its header');
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const magic = String.fromCharCode(bytes[0], bytes[1], bytes[2], bytes[3]);
  if (magic !== 'FLD2') throw new ProtocolError(`bad delta magic ${JSON.stringify(magic)}`);
  const encoding = ENCODINGS[bytes[4]];
  if (!encoding) throw new ProtocolError(`unknown delta encoding ${bytes[4]}`);
  const flags = bytes[5];
  if (flags & ~HAS_GEOMETRY) throw new ProtocolError(`unknown delta flags ${flags}`);
  const geometryBytes = view.getUint32(36, true);
  if (!(flags & HAS_GEOMETRY) && geometryBytes) throw new ProtocolError('a geometry length without the geometry flag');
  const d = {
    encoding,
    tileSize: view.getUint16(6, true),
    sequence: view.getUint32(8, true),
    cameraSequence: view.getUint32(12, true),
    cameraClientTime: view.getFloat64(16, true),
    serverTimeMs: view.getFloat64(24, true),
    oldestCameraSequence: view.getUint32(32, true),
    oldestCameraClientTime: view.getFloat64(40, true),
    width: view.getUint32(48, true),
    height: view.getUint32(52, true),
  };
  const n = view.getUint32(56, true);
  if (!d.tileSize || !d.width || !d.height) throw new ProtocolError('zero image or tile size');
  const count = Math.ceil(d.width / d.tileSize) * Math.ceil(d.height / d.tileSize);
  if (n > count || bytes.length < HEADER_BYTES + 4 * n) throw new ProtocolError('bad tile count');
  d.tiles = new Array(n);
  for (let i = 0; i < n; i++) {
    const t = view.getUint32(HEADER_BYTES + 4 * i, true);
    if (t >= count || (i > 0 && t <= d.tiles[i - 1])) throw new ProtocolError('tile indices not ascending within the image');
    d.tiles[i] = t;
  }
  d.rawBytes = rawPayloadBytes(d.width, d.height, d.tileSize, d.tiles);
  const start = HEADER_BYTES + 4 * n;
  if (geometryBytes > bytes.length - start) throw new ProtocolError('geometry longer than the delta');
  d.geometry = flags & HAS_GEOMETRY ? parseGeometry(bytes.subarray(start, start + geometryBytes), d) : null;
  d.payload = bytes.subarray(start + geometryBytes);
  return d;
}

// The compact geometry section (PROTOCOL.md, "Geometry"): {cameras: [Float32Array(12)],
// depth: Float32Array (+Infinity: the background, 0: none), cameraOf: Uint8Array}.
export const DEPTH_CODE_MAX = 65535;
const DEPTH_CODE_NEAR = 4;
const RUN_BYTES = 4; // camera, kind (0 surface, 1 background), run length (uint16)

// The prediction of code (x, y) of a w-wide tile from the codes before it; `left` (codes and
// width) is its left neighbour's when the tile before it in the delta is that.
function predicted(codes, x, y, w, left) {
  const at = (cx, cy) => (cx >= 0 ? codes[cy * w + cx] : left.codes[cy * left.w + left.w + cx]);
  const minX = left ? -Math.min(left.w, 2) : 0;
  let p = 0;
  if (x - 1 >= minX && y > 0) p = at(x - 1, y) + at(x, y - 1) - at(x - 1, y - 1);
  else if (x - 2 >= minX) p = 2 * at(x - 1, y) - at(x - 2, y);
  else if (y > 1) p = 2 * at(x, y - 1) - at(x, y - 2);
  else if (x - 1 >= minX) p = at(x - 1, y);
  else if (y > 0) p = at(x, y - 1);
  return Math.min(DEPTH_CODE_MAX, Math.max(0, p));
}

function parseGeometry(section, d) {
  const pixels = d.rawBytes / 3;
  if (section.length < 4) throw new ProtocolError('geometry shorter than its camera count');
  const view = new DataView(section.buffer, section.byteOffset, section.byteLength);
  const m = view.getUint32(0, true);
  if (m > 255) throw new ProtocolError(`${m} geometry cameras, at most 255`);
  const fixed = 4 + 48 * m + 4;
  if (section.length < fixed) throw new ProtocolError('geometry shorter than its cameras and scale');
  const cameras = [];
  for (let c = 0; c < m; c++) {
    const record = new Float32Array(12);
    for (let k = 0; k < 12; k++) record[k] = view.getFloat32(4 + 48 * c + 4 * k, true);
    cameras.push(record);
  }
  const scale = view.getFloat32(4 + 48 * m, true);
  if (!(scale > 0 && Number.isFinite(scale))) throw new ProtocolError('geometry depth scale not a positive number');
  let content;
  try {
    content = zstdDecompress(section.subarray(fixed));
  } catch (e) {
    throw new ProtocolError(`geometry frame: ${e.message}`);
  }
  if (content.length < 2 * pixels || (content.length - 2 * pixels) % RUN_BYTES !== 0)
    throw new ProtocolError('geometry content size does not match the tiles');
  const cameraOf = new Uint8Array(pixels);
  const background = new Uint8Array(pixels);
  let filled = 0;
  for (let r = 2 * pixels; r < content.length; r += RUN_BYTES) {
    const camera = content[r], kind = content[r + 1], run = content[r + 2] | (content[r + 3] << 8);
    if (run === 0) throw new ProtocolError('a geometry camera run of length 0');
    if (camera !== NO_CAMERA && camera >= m) throw new ProtocolError('a geometry camera index beyond the table');
    if (kind > 1 || (kind === 1 && camera === NO_CAMERA)) throw new ProtocolError('a geometry run of an unknown kind');
    if (filled + run > pixels) throw new ProtocolError('geometry camera runs longer than the tiles');
    cameraOf.fill(camera, filled, filled + run);
    background.fill(kind, filled, filled + run);
    filled += run;
  }
  if (filled !== pixels) throw new ProtocolError('geometry camera runs shorter than the tiles');
  // Each tile's codes: the prediction plus the residual's steps (surfaces), the prediction
  // itself elsewhere; then depth = scale x 65535 / code.
  const depth = new Float32Array(pixels);
  const step = 2 * DEPTH_CODE_NEAR + 1;
  const tilesX = Math.ceil(d.width / d.tileSize);
  let offset = 0, previous = null, previousW = 0;
  for (let k = 0; k < d.tiles.length; k++) {
    const t = d.tiles[k];
    const { w, h } = tileRect(d.width, d.height, d.tileSize, t);
    const left = k > 0 && d.tiles[k - 1] + 1 === t && t % tilesX !== 0 ? { codes: previous, w: previousW } : null;
    const codes = new Uint16Array(w * h);
    for (let y = 0; y < h; y++) {
      for (let x = 0; x < w; x++) {
        const i = y * w + x, p = offset + i;
        const z = content[p] | (content[pixels + p] << 8);
        const residual = z & 1 ? -(z >>> 1) - 1 : z >>> 1;
        const surface = cameraOf[p] !== NO_CAMERA && !background[p];
        if (!surface && residual !== 0) throw new ProtocolError('a geometry residual where no surface is');
        const prediction = predicted(codes, x, y, w, left);
        codes[i] = surface ? Math.min(DEPTH_CODE_MAX, Math.max(1, prediction + residual * step)) : prediction;
        depth[p] = cameraOf[p] === NO_CAMERA ? 0 : !surface ? Infinity : (scale * DEPTH_CODE_MAX) / codes[i];
      }
    }
    offset += w * h;
    previous = codes;
    previousW = w;
  }
  return { cameras, depth, cameraOf };
}

// Writes the delta's geometry as homogeneous world points into `points` (Float32Array of
// width x height x 4): (p, 1) on a surface, (direction, 0) for the background, zeros where a
// pixel has none (PROTOCOL.md, "Geometry"). Returns the rows touched.
export function applyGeometry(d, points) {
  const g = d.geometry;
  let i = 0, top = d.height, bottom = 0;
  for (const t of d.tiles) {
    const r = tileRect(d.width, d.height, d.tileSize, t);
    for (let y = r.y0; y < r.y0 + r.h; y++) {
      for (let x = r.x0; x < r.x0 + r.w; x++, i++) {
        const o = (y * d.width + x) * 4;
        const index = g.cameraOf[i];
        if (index === NO_CAMERA) { points[o] = points[o + 1] = points[o + 2] = points[o + 3] = 0; continue; }
        const c = g.cameras[index], px = x + 0.5, py = y + 0.5;
        const dx = c[3] + px * c[6] + py * c[9], dy = c[4] + px * c[7] + py * c[10], dz = c[5] + px * c[8] + py * c[11];
        const depth = g.depth[i];
        if (depth === Infinity) { points[o] = dx; points[o + 1] = dy; points[o + 2] = dz; points[o + 3] = 0; }
        else { points[o] = c[0] + depth * dx; points[o + 1] = c[1] + depth * dy; points[o + 2] = c[2] + depth * dz; points[o + 3] = 1; }
      }
    }
    top = Math.min(top, r.y0);
    bottom = Math.max(bottom, r.y0 + r.h);
  }
  return { top, bottom };
}

// The raw RGB8 payload (each tile's pixels in turn). jpegDecoder(bytes) must resolve to
// {width, height, data: RGBA Uint8ClampedArray}: the browser's image decoder, injected.
export async function decodePayload(d, jpegDecoder) {
  let rgb;
  if (d.encoding === 'raw') rgb = d.payload;
  else if (d.encoding === 'zstd') rgb = zstdDecompress(d.payload);
  else rgb = await decodeJpegAtlas(d, jpegDecoder);
  if (rgb.length !== d.rawBytes) throw new ProtocolError(`payload holds ${rgb.length} bytes of pixels, the tiles need ${d.rawBytes}`);
  return rgb;
}

async function decodeJpegAtlas(d, jpegDecoder) {
  if (d.tiles.length === 0) return new Uint8Array(0);
  if (!jpegDecoder) throw new ProtocolError('no JPEG decoder');
  const cols = Math.max(1, Math.ceil(Math.sqrt(d.tiles.length)));
  const rows = Math.ceil(d.tiles.length / cols);
  const atlas = await jpegDecoder(d.payload);
  if (atlas.width !== cols * d.tileSize || atlas.height !== rows * d.tileSize)
    throw new ProtocolError(`jpeg atlas is ${atlas.width}x${atlas.height}, expected ${cols * d.tileSize}x${rows * d.tileSize}`);
  const out = new Uint8Array(d.rawBytes);
  let o = 0;
  d.tiles.forEach((t, k) => {
    const r = tileRect(d.width, d.height, d.tileSize, t);
    const ax = (k % cols) * d.tileSize, ay = Math.floor(k / cols) * d.tileSize;
    for (let y = 0; y < r.h; y++) {
      let i = ((ay + y) * atlas.width + ax) * 4;
      for (let x = 0; x < r.w; x++, i += 4) {
        out[o++] = atlas.data[i];
        out[o++] = atlas.data[i + 1];
        out[o++] = atlas.data[i + 2];
      }
    }
  });
  return out;
}

// Writes decoded tiles into an RGB8 framebuffer of width x height; returns the rows touched.
export function applyTiles(d, rgb, framebuffer) {
  let o = 0, top = d.height, bottom = 0;
  for (const t of d.tiles) {
    const r = tileRect(d.width, d.height, d.tileSize, t);
    for (let y = 0; y < r.h; y++) {
      const row = ((r.y0 + y) * d.width + r.x0) * 3;
      framebuffer.set(rgb.subarray(o, o + r.w * 3), row);
      o += r.w * 3;
    }
    top = Math.min(top, r.y0);
    bottom = Math.max(bottom, r.y0 + r.h);
  }
  return { top, bottom };
}

export const hello = (client = 'frameless-web/1', encoding) =>
  JSON.stringify(encoding ? { type: 'hello', version: VERSION, client, encoding } : { type: 'hello', version: VERSION, client });
export const cameraMessage = (seq, time, c) =>
  JSON.stringify({ type: 'camera', seq, time, eye: c.eye, look_at: c.lookAt, up: c.up, fov: c.fov });
export const settingsMessage = (members) => JSON.stringify({ type: 'settings', ...members });
export const ack = (seq) => JSON.stringify({ type: 'ack', seq });
export const sceneMessage = (name) => JSON.stringify({ type: 'scene', name });
export const stillMessage = (samples) => JSON.stringify({ type: 'still', samples });

// The still message (binary): magic FLS2, the metadata's length (uint32 LE), the metadata (JSON),
// then a PNG file to the end.
export const STILL_MAGIC = 'FLS2';
export function isStill(buffer) {
  const b = buffer instanceof Uint8Array ? buffer : new Uint8Array(buffer);
  return b.length >= 4 && String.fromCharCode(b[0], b[1], b[2], b[3]) === STILL_MAGIC;
}
export function decodeStill(buffer) {
  const b = buffer instanceof Uint8Array ? buffer : new Uint8Array(buffer);
  if (b.length < 8 || !isStill(b)) throw new ProtocolError('not a still message');
  const length = new DataView(b.buffer, b.byteOffset, b.byteLength).getUint32(4, true);
  if (8 + length > b.length) throw new ProtocolError(`still metadata of ${length} bytes in a message of ${b.length}`);
  let metadata;
  try { metadata = JSON.parse(new TextDecoder('utf-8', { fatal: true }).decode(b.subarray(8, 8 + length))); } catch (e) {
    throw new ProtocolError(`still metadata is not JSON: ${e.message}`);
  }
  if (typeof metadata !== 'object' || metadata === null || metadata.type !== 'still') throw new ProtocolError('still metadata is not a still object');
  const png = b.subarray(8 + length);
  const signature = [0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a];
  if (png.length < 8 || signature.some((v, i) => png[i] !== v)) throw new ProtocolError("a still's image is not a PNG file");
  return { metadata, png };
}

const REQUIRED = {
  hello: ['version', 'session', 'width', 'height', 'tile_size', 'tiles_x', 'tiles_y', 'encodings', 'max_unacked',
          'scene', 'camera', 'settings', 'limits'],
  camera: ['seq', 'eye', 'look_at', 'up', 'fov'],
  settings: ['alpha', 'jitter', 'shadows', 'width', 'height'],
  stats: ['session_clients', 'render_pixels_per_s', 'deltas_sent', 'bytes_sent'],
  error: ['code', 'message'],
  still_progress: ['rows_done', 'rows'],
};

export function parseServerMessage(text) {
  let m;
  try { m = JSON.parse(text); } catch (e) { throw new ProtocolError(`server sent invalid JSON: ${e.message}`); }
  if (typeof m !== 'object' || m === null || typeof m.type !== 'string') throw new ProtocolError('server message without a type');
  const required = REQUIRED[m.type];
  if (!required) throw new ProtocolError(`unknown server message type ${JSON.stringify(m.type)}`);
  const missing = required.filter((k) => !(k in m));
  if (missing.length) throw new ProtocolError(`${m.type} message lacks ${missing.join(', ')}`);
  if (m.type === 'hello' && m.version !== VERSION) throw new ProtocolError(`server speaks version ${m.version}, this client ${VERSION}`);
  return m;
}

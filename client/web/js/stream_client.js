// The protocol's state machine over a Transport: hello, then deltas in and camera, settings and
// acks out. One failure path (the transport's close) leads back to connecting. Decoding is
// serialized through a queue so deltas apply in order; each is acknowledged once applied (the
// server measures the link by the acks: one held until the next frame is drawn would add up to
// a display frame to every round trip it sees, PROTOCOL.md "ack").
import * as protocol from './protocol.js';
import { REFUSALS } from './transport.js';

export class StreamClient {
  constructor(transport, { encoding = 'zstd', jpegDecoder = null, now = () => performance.now() } = {}) {
    this.transport = transport;
    this.encoding = encoding;
    this.jpegDecoder = jpegDecoder;
    this.now = now;
    this.state = 'connecting';
    this.hello = null;
    this.cameraSeq = 0;
    this.sentCameras = new Map();  // seq -> client time, until a delta reflects it
    this.reflectedSeq = 0;
    this.decoding = Promise.resolve();
    this.stats = { deltas: 0, bytes: 0, pixels: 0, latencies: [], oldestAges: [] };
    this.onhello = () => {};
    this.ondelta = () => {};     // (delta, rgb): apply to the display
    this.oncamera = () => {};    // another client of the session steered
    this.onsettings = () => {};
    this.onstate = () => {};
    this.onerror = () => {};
    this.onclosed = () => {};  // (code, reason) of the socket's close, before reconnecting
    this.onstill = () => {};   // ({metadata, png}): the still asked for with requestStill()
    this.onstillprogress = () => {};  // ({rows_done, rows})
    this.onservererror = (m) => this.onerror(new Error(`${m.code}: ${m.message}`));  // an error message
    transport.onopen = () => {
      this.setState('awaiting_hello');
      transport.send(protocol.hello('frameless-web/1', this.encoding));
    };
    transport.onmessage = (data) => this.receive(data);
    // Closed: connecting again, unless the server refused what this client sent ('refused': a
    // missing or wrong token, say, which a retry would repeat) or the client closed it ('closed').
    transport.onclose = (code, reason, retrying = true) => {
      this.onclosed(code, reason);
      const closed = code ? `closed (${code}${reason ? ': ' + reason : ''})` : '';
      if (retrying) this.setState('connecting', closed ? `${closed}, reconnecting` : 'reconnecting');
      else this.setState(REFUSALS.includes(code) ? 'refused' : 'closed', closed);
      };
  }

  start() { this.transport.connect(); }

  setState(state, detail = '') {
    this.state = state;
    this.onstate(state, detail);
  }

  receive(data) {
    if (typeof data === 'string') return this.receiveText(data);
    if (this.state !== 'streaming') return;
    if (protocol.isStill(data)) {
      try { this.onstill(protocol.decodeStill(data)); } catch (e) { this.onerror(e); }
      return;
    }
    const bytes = data.byteLength;
    // Chain decodes so they finish in arrival order even when JPEG decoding is asynchronous.
    this.decoding = this.decoding.then(async () => {
      const delta = protocol.parseDelta(data);
      const rgb = await protocol.decodePayload(delta, this.jpegDecoder);
      this.stats.deltas += 1;
      this.stats.bytes += bytes;
      this.stats.pixels += rgb.length / 3;
      this.noteLatency(delta);
      this.stats.encoding = delta.encoding;
      this.ondelta(delta, rgb);
      if (this.state === 'streaming') this.transport.send(protocol.ack(delta.sequence));
    }).catch((e) => this.onerror(e));
  }

  receiveText(text) {
    let m;
    try { m = protocol.parseServerMessage(text); } catch (e) { return this.onerror(e); }
    if (m.type === 'hello') {
      this.hello = m;
        this.setState('streaming', `session ${m.session}, ${m.width}x${m.height}`);
      this.onhello(m);
    } else if (m.type === 'camera') {
      this.oncamera({ eye: m.eye, lookAt: m.look_at, up: m.up, fov: m.fov });
    } else if (m.type === 'settings') {
      this.onsettings(m);
    } else if (m.type === 'still_progress') {
      this.onstillprogress(m);
    } else if (m.type === 'error') {
      this.onservererror(m);
    } else if (m.type === 'stats') {
      this.serverStats = m; // the server's estimate of this link, for the HUD
    }
  }

  // A delta's pixels reflect cameras from its oldest to its newest sequence. Latency is measured
  // to the first delta whose newest is a camera; the oldest tells how stale the stalest pixel
  // just received is (proto/PROTOCOL.md, "delta").
  noteLatency(delta) {
    const oldest = this.sentCameras.get(delta.oldestCameraSequence);
    if (oldest !== undefined && delta.oldestCameraSequence > 0) this.stats.oldestAges.push(this.now() - oldest);
    for (const seq of this.sentCameras.keys()) if (seq < delta.oldestCameraSequence) this.sentCameras.delete(seq);
    if (delta.cameraSequence <= this.reflectedSeq) return;
    this.reflectedSeq = delta.cameraSequence;
    const sent = this.sentCameras.get(delta.cameraSequence);
    if (sent !== undefined) this.stats.latencies.push(this.now() - sent);
  }

  sendCamera(camera) {
    if (this.state !== 'streaming') return;
    this.cameraSeq += 1;
    const time = this.now();
    this.sentCameras.set(this.cameraSeq, time);
    if (this.sentCameras.size > 512) this.sentCameras.delete(this.sentCameras.keys().next().value);
    this.transport.send(protocol.cameraMessage(this.cameraSeq, time, camera));
  }

  // The session's scene, by a name of the hello's scenes; a new hello follows.
  switchScene(name) {
    if (this.state === 'streaming') this.transport.send(protocol.sceneMessage(name));
  }

  requestStill(samples) {
    if (this.state !== 'streaming') return false;
    this.transport.send(protocol.stillMessage(samples));
    return true;
  }

  sendSettings(members) {
    if (members.encoding) this.encoding = members.encoding;
    if (this.state === 'streaming') this.transport.send(protocol.settingsMessage(members));
  }
}

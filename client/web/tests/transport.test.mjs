// The transport with a fake socket: frames go up, closes lead to reconnects unless the server
// refused what the client sent.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { Transport } from '../js/transport.js';

class FakeSocket {
  constructor(url, log) { this.url = url; this.readyState = 0; this.sent = []; log.push(this); }
  send(t) { this.sent.push(t); }
  close() {}
}

test('reconnects after a drop, not after a refusal', async () => {
  const made = [];
  const t = new Transport('ws://x/ws', { createSocket: (u) => new FakeSocket(u, made), maxBackoffMs: 10 });
  const received = [], retries = [], closes = [];
  t.onmessage = (d) => received.push(d);
  t.onretry = (ms) => retries.push(ms);
  t.onclose = (code, reason, retrying) => closes.push([code, retrying]);
  t.connect();
  made[0].readyState = 1;
  made[0].onopen();
  made[0].onmessage({ data: 'hello' });
  t.send('ack');
  assert.deepEqual(received, ['hello']);
  assert.deepEqual(made[0].sent, ['ack']);
  made[0].onclose({ code: 1006, reason: '' });
  await new Promise((r) => setTimeout(r, 400));
  assert.equal(made.length, 2, 'reconnected after an abnormal close');
  assert.deepEqual(retries, [250], 'the retry was announced with its delay (for the countdown)');
  made[1].onclose({ code: 1008, reason: 'policy' });
  await new Promise((r) => setTimeout(r, 100));
  assert.equal(made.length, 2, 'no reconnect after a policy close');
  assert.deepEqual(retries, [250], 'and no retry announced');
  assert.deepEqual(closes, [[1006, true], [1008, false]], 'each close says whether a retry follows');
});

test('the stream client says refused when the server refused it, closed when the page closed it', async () => {
  const { StreamClient } = await import('../js/stream_client.js');
  const made = [];
  const t = new Transport('ws://x/ws', { createSocket: (u) => new FakeSocket(u, made), maxBackoffMs: 10 });
  const client = new StreamClient(t);
  const states = [];
  client.onstate = (s, detail) => states.push([s, detail]);
  const closes = [];
  client.onclosed = (code, reason) => closes.push([code, reason]);
  client.start();
  made[0].readyState = 1;
  made[0].onopen();
  assert.equal(JSON.parse(made[0].sent[0]).type, 'hello');
  made[0].onclose({ code: 1006, reason: '' });
  assert.deepEqual(states.at(-1), ['connecting', 'closed (1006), reconnecting']);
  await new Promise((r) => setTimeout(r, 400));
  assert.equal(made.length, 2);
  made[1].readyState = 1;
  made[1].onopen();
  made[1].onclose({ code: 1008, reason: 'a valid token is needed' });
  assert.deepEqual(states.at(-1), ['refused', 'closed (1008: a valid token is needed)']);
  assert.deepEqual(closes, [[1006, ''], [1008, 'a valid token is needed']]);
  await new Promise((r) => setTimeout(r, 100));
  assert.equal(made.length, 2, 'no reconnect after the refusal');

  const made2 = [];
  const t2 = new Transport('ws://x/ws', { createSocket: (u) => new FakeSocket(u, made2) });
  const client2 = new StreamClient(t2);
  client2.start();
  t2.close();
  made2[0].onclose({ code: 1000, reason: '' });
  assert.equal(client2.state, 'closed', 'closed by the page: not refused, not reconnecting');
  assert.equal(made2.length, 1);
});

// The handshake vectors (proto/vectors): each way a server closes a refused first message is a
// close this client does not retry, as PROTOCOL.md's close codes say.
import { readFileSync } from 'node:fs';
import { fileURLToPath } from 'node:url';
import { REFUSALS } from '../js/transport.js';

const vectorsFile = fileURLToPath(new URL('../../../proto/vectors/vectors.json', import.meta.url));
const handshakes = JSON.parse(readFileSync(vectorsFile, 'utf8')).vectors.filter((v) => v.kind === 'handshake');

test('every refused first message of the vectors closes with a code this client does not retry', async () => {
  assert.equal(handshakes.length, 11);
  for (const v of handshakes) {
    assert.equal(REFUSALS.includes(v.close), !v.retry, v.file);
    const made = [];
    const t = new Transport('ws://x/ws', { createSocket: (u) => new FakeSocket(u, made), maxBackoffMs: 10 });
    const closes = [];
    t.onclose = (code, reason, retrying) => closes.push([code, reason, retrying]);
    t.connect();
    made[0].readyState = 1;
    made[0].onopen();
    made[0].onclose({ code: v.close, reason: v.reason });
    await new Promise((r) => setTimeout(r, 30));
    assert.equal(made.length, 1, `${v.file}: no reconnect after ${v.close}`);
    assert.deepEqual(closes, [[v.close, v.reason, false]], v.file);
  }
});

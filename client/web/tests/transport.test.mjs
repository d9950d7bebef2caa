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
  const received = [], retries = [];
  t.onmessage = (d) => received.push(d);
  t.onretry = (ms) => retries.push(ms);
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
});

// The WebSocket under the client, and nothing else: connect, reconnect after the server goes
// away (backing off up to a few seconds), hand frames up. The socket factory is injectable so
// tests can substitute a fake.

// Close codes that refuse what this client sent (PROTOCOL.md, close codes): trying again would
// only repeat them.
export const REFUSALS = [1003, 1007, 1008, 1009];

export class Transport {
  constructor(url, { createSocket = (u) => new WebSocket(u), maxBackoffMs = 3000 } = {}) {
    this.url = url;
    this.createSocket = createSocket;
    this.maxBackoffMs = maxBackoffMs;
    this.backoffMs = 250;
    this.onopen = () => {};
    this.onmessage = () => {};
    this.onclose = () => {};  // (code, reason, retrying): retrying unless stopped or refused
    this.onretry = () => {};  // (delayMs): a reconnect is scheduled that far ahead
    this.socket = null;
    this.stopped = false;
  }

  connect() {
    if (this.stopped) return;
    const socket = this.createSocket(this.url);
    socket.binaryType = 'arraybuffer';
    socket.onopen = () => { this.backoffMs = 250; this.onopen(); };
    socket.onmessage = (e) => this.onmessage(e.data);
    socket.onclose = (e) => {
      this.socket = null;
      const retrying = !this.stopped && !REFUSALS.includes(e.code);
      this.onclose(e.code, e.reason, retrying);
      if (retrying) {
        this.onretry(this.backoffMs);
        setTimeout(() => this.connect(), this.backoffMs);
        this.backoffMs = Math.min(this.maxBackoffMs, this.backoffMs * 2);
      }
    };
    this.socket = socket;
  }

  send(text) {
    if (this.socket && this.socket.readyState === 1) this.socket.send(text);
  }

  get open() { return !!this.socket && this.socket.readyState === 1; }

  close() {
    this.stopped = true;
    if (this.socket) this.socket.close(1000);
  }
}

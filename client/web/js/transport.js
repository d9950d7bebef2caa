// The WebSocket under the client, and nothing else: connect, reconnect after the server goes
// away (backing off up to a few seconds), hand frames up. The socket factory is injectable so
// tests can substitute a fake.

export class Transport {
  constructor(url, { createSocket = (u) => new WebSocket(u), maxBackoffMs = 3000 } = {}) {
    this.url = url;
    this.createSocket = createSocket;
    this.maxBackoffMs = maxBackoffMs;
    this.backoffMs = 250;
    this.onopen = () => {};
    this.onmessage = () => {};
    this.onclose = () => {};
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
      this.onclose(e.code, e.reason);
      // Refusals of what this client sent (1003, 1007, 1008, 1009) would only repeat.
      if (!this.stopped && ![1003, 1007, 1008, 1009].includes(e.code)) {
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

"""The settings a viewer's keys asked for, laid over the server's last `settings` message until an
echo shows them.

A key computes its change from the session's settings (the next alpha, the isovalue one step
up, a toggle). Reading only the last echo, two presses within one round trip would both step
from the same value and give one step; so what was asked for counts as the session's settings
until an echo carries it, or until `hold_s` has passed without one (the server refused it, or
another client of the session set something else since, and the echo is then the truth)."""
from __future__ import annotations

import math
import threading
import time


def _same(a, b) -> bool:
    """Equal as the protocol means it: numbers to float precision (the server keeps isovalues
    and alpha as 32-bit floats, so an echo may differ from the double sent in the last bits)."""
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        return math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-9)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    return a == b


class AskedSettings:
    """Shared by the GL thread (`ask`, `now`) and the network thread (`take`, `echoed`)."""

    def __init__(self, hold_s: float = 2.0, clock=time.monotonic):
        self.hold_s, self.clock = hold_s, clock
        self.lock = threading.Lock()
        self.echo: dict | None = None  # the server's last settings message
        self.pending: dict = {}  # asked for and not yet sent
        self.asked: dict = {}  # member -> (value, when asked): not yet seen in an echo

    def ask(self, members: dict):
        with self.lock:
            self.pending.update(members)
            when = self.clock()
            for name, value in members.items():
                self.asked[name] = (value, when)

    def take(self) -> dict:
        """What to send now (each asked member once, merged since the last take)."""
        with self.lock:
            members, self.pending = self.pending, {}
            return members

    def echoed(self, message: dict):
        with self.lock:
            self.echo = message
            self.asked = {name: asked for name, asked in self.asked.items()
                          if name not in message or not _same(message[name], asked[0])}

    def now(self) -> dict | None:
        """The settings to compute a key's change from: the echo with what was asked for over it
        (None before the first echo)."""
        with self.lock:
            if self.echo is None:
                return None
            now = self.clock()
            self.asked = {name: asked for name, asked in self.asked.items() if now - asked[1] < self.hold_s}
            return {**self.echo, **{name: asked[0] for name, asked in self.asked.items()}}

"""frameless-view: the desktop viewer. A window (glfw + moderngl), or an offscreen EGL context
with --headless, showing the stream and steering the camera at the display's own rate.

One thread owns the socket (an asyncio loop): it decodes deltas into the framebuffer and sends
the newest camera. The GL thread (main) uploads what changed and draws; it never waits on the
network, taking the framebuffer lock only to copy rows. Unless --no-warp, it asks the server
for geometry and warps what it has to the camera it shows now at every frame (gl_warp.py), so
the picture follows the mouse at the display's rate while the server's pixels catch up."""
from __future__ import annotations

import argparse
import asyncio
import os
import sys
import threading
import time

import moderngl
import numpy as np
from PIL import Image

from . import protocol
from .asked_settings import AskedSettings
from .camera_controls import CameraControls
from .camera_prediction import CameraPredictor, sample_age_s
from .gl_warp import GLWarp
from .stream import Stream, encoding_text, percentile, websocket_url

VERTEX = """#version 330
in vec2 corner;
out vec2 uv;
void main() {
    uv = vec2(corner.x * 0.5 + 0.5, 0.5 - corner.y * 0.5);
    gl_Position = vec4(corner, 0.0, 1.0);
}"""
FRAGMENT = """#version 330
uniform sampler2D image;
uniform bool bottom_up;  // a render target's texture: row 0 is the image's bottom row
in vec2 uv;
out vec4 color;
void main() { color = vec4(texture(image, bottom_up ? vec2(uv.x, 1.0 - uv.y) : uv).rgb, 1.0); }"""


class Network(threading.Thread):
    """Owns the connection; reconnects (backing off) until stopped. Shares with the GL thread:
    `lock` over the framebuffer, `camera` (the newest to send), `settings` (asked_settings.py),
    `drawn_seq`, and `status`."""

    def __init__(self, url, session, encoding, token=None, geometry=False, scene=None, still_out=None):
        super().__init__(daemon=True, name="frameless-network")
        self.url, self.session, self.encoding, self.token = url, session, encoding, token
        self.geometry = geometry
        self.scene = scene  # the scene to show: the session is switched to it on connecting
        self.scene_to_send = None  # from the GL thread (N)
        self.still_to_request = None  # samples per pixel, from --still or S
        self.still_out = still_out  # where a still is saved (default: named after it, here)
        self.stills_saved: list[str] = []
        self.size_to_send = None  # (width, height) the window asks for (--scale)
        self.lock = threading.Lock()
        self.stream: Stream | None = None
        self.camera = None
        self.settings = AskedSettings()  # the session's settings; the keys' changes, until sent and echoed
        self.remote_camera = None
        self.status = "connecting"
        self.connected_once = False
        self.stop_requested = threading.Event()
        self.loop = None

    refused = None  # why the server refused this client, when it did: no reconnecting then

    def say(self, status):
        if status != self.status:
            self.status = status
            print(f"frameless-view: {status}", file=sys.stderr, flush=True)

    def run(self):
        self.loop = asyncio.new_event_loop()
        self.loop.run_until_complete(self.connect_forever())

    async def connect_forever(self):
        backoff = 0.25
        while not self.stop_requested.is_set():
            try:
                stream = Stream(self.url, self.session, self.encoding, client="frameless-view/1",
                                token=self.token)
                async with stream:
                    with self.lock:
                        self.stream = stream
                    self.connected_once = True
                    backoff = 0.25
                    h = stream.hello
                    self.say(f"connected to {self.url}: session {h['session']}, {h['width']}x{h['height']}")
                    stream.on_text = self.on_text
                    stream.on_still = self.on_still
                    if self.scene and self.scene != h["scene"]["name"]:
                        await stream.switch_scene(self.scene)
                    if self.geometry:
                        # Warping here makes the server's own reprojection redundant: in a View of
                        # its own this client turns it off (a shared session's is left to all).
                        await stream.send_settings(geometry=True, lossy_while_moving=True,
                                                   **({} if self.session else {"reproject": False}))
                    await asyncio.gather(stream.receive(lock=self.lock), self.send_loop(stream))
            except asyncio.CancelledError:
                return
            except Exception as e:  # every way a connection ends: refused, closed, protocol
                code = getattr(getattr(e, "rcvd", None), "code", None)
                status = getattr(getattr(e, "response", None), "status_code", None)
                # The server refused what this client sends (a bad token, Origin, URL or message):
                # trying again would only repeat it (PROTOCOL.md, close codes and HTTP refusals).
                if code in protocol.REFUSALS or status in (400, 401, 403, 404):
                    why = getattr(getattr(e, "rcvd", None), "reason", "") or \
                        (getattr(e.response, "body", b"") or b"").decode(errors="replace").strip()
                    self.refused = f"refused by {self.url} ({code or status}): {why}"
                    self.say(self.refused)
                    return
                reason = f"closed by the server ({code})" if code else (str(e) or type(e).__name__)
                self.say(f"cannot reach {self.url}: {reason}; retrying" if not self.connected_once
                         else f"connection to {self.url} lost: {reason}; reconnecting")
            await asyncio.sleep(backoff)
            backoff = min(3.0, backoff * 2)

    def on_text(self, message):
        if message["type"] == "camera":
            self.remote_camera = (message["eye"], message["look_at"], message["up"], message["fov"])
        elif message["type"] == "settings":
            self.settings.echoed(message)
        elif message["type"] == "hello":
            self.say(f"session {message['session']}: {message['scene']['name']}, {message['width']}x{message['height']}")
        elif message["type"] == "still_progress":
            self.say(f"rendering a still: {100 * message['rows_done'] // max(1, message['rows'])}%")
        elif message["type"] == "error":
            print(f"frameless-view: the server says: {message['message']}", file=sys.stderr, flush=True)

    def on_still(self, still):
        m = still.metadata
        path = self.still_out or f"frameless-{m['scene']}-{m['width']}x{m['height']}-{m['samples']}spp.png"
        with open(path, "wb") as f:
            f.write(still.png)
        self.stills_saved.append(path)
        self.say(f"saved a still ({m['width']}x{m['height']}, {m['samples']} spp, {m['seconds']:.1f} s) -> {path}")

    async def send_loop(self, stream):
        """The newest camera from the GL thread, and acknowledgements of what it drew."""
        while not self.stop_requested.is_set():
            camera, self.camera = self.camera, None
            if camera is not None:
                await stream.send_camera(*camera)
            settings = self.settings.take()
            size, self.size_to_send = self.size_to_send, None
            if size and size != (stream.hello["width"], stream.hello["height"]):
                settings.update(width=size[0], height=size[1])
            if settings:
                await stream.send_settings(**settings)
            scene, self.scene_to_send = self.scene_to_send, None
            if scene:
                self.scene = scene
                await stream.switch_scene(scene)
            # A still of the scene asked for: after the switch to it, not of the one before.
            if self.still_to_request and (not self.scene or stream.hello["scene"]["name"] == self.scene):
                samples, self.still_to_request = self.still_to_request, None
                await stream.request_still(samples)
            await stream.flush_acks()
            await asyncio.sleep(0.004)

    def stop(self):
        self.stop_requested.set()


# Keys for run-time settings (the page's panel), beside the camera's (camera_controls.py).
SETTING_KEYS = {"j": "jitter", "k": "shadows", "r": "reproject", "v": "warp here", "[": "alpha down", "]": "alpha up",
                "c": "next encoding", ",": "JPEG quality down", ".": "JPEG quality up", "n": "next scene",
                "p": "render a still", "-": "isovalue down", "=": "isovalue up", "i": "next volume (for - =)"}
ALPHAS = [0.05, 0.1, 0.25, 0.5, 0.75, 1.0]
STILL_SAMPLES = 16  # per pixel, for a still asked for by key
SCENE_HOLD_S = 10.0  # how long N steps on from the scene it asked for, with no hello of it (a refusal)
ISOVALUE_STEPS = 50  # presses of - or = across a volume's values


def key_action(name: str | None, key_is_escape: bool, settings: dict | None, encoding: str, warping: bool,
               hello: dict | None = None, volume: int = 0, scene_asked: str | None = None):
    """What a key press does: ("settings", members), ("warp", on), ("scene", name), ("still",
    samples), ("volume", index), ("quit",) or None. `settings` is the session's settings (None
    before the server's first), `hello` the last hello (None before one), `volume` the index of
    the volume whose isovalue - and = step (I picks the next), `scene_asked` the scene N asked for
    last while its View is built (N steps on from it, not from the hello's)."""
    if key_is_escape:
        return ("quit",)
    name = (name or "").lower()
    if name not in SETTING_KEYS:
        return None
    if name == "v":
        return ("warp", not warping)
    if name == "n":
        scenes = (hello or {}).get("scenes") or []
        if len(scenes) < 2:
            return None
        current = scene_asked if scene_asked in scenes else hello["scene"]["name"]
        return ("scene", scenes[(scenes.index(current) + 1) % len(scenes)] if current in scenes else scenes[0])
    if name == "p":
        return ("still", STILL_SAMPLES) if hello else None
    if settings is None:
        return None
    if name in ("j", "k", "r"):
        member = {"j": "jitter", "k": "shadows", "r": "reproject"}[name]
        return ("settings", {member: not bool(settings.get(member, member != "jitter"))})
    if name in ("[", "]"):
        alpha = float(settings.get("alpha", 1.0))
        lower = [a for a in ALPHAS if a < alpha - 1e-6]
        higher = [a for a in ALPHAS if a > alpha + 1e-6]
        target = (lower[-1] if lower else ALPHAS[0]) if name == "[" else (higher[0] if higher else ALPHAS[-1])
        return ("settings", {"alpha": target})
    volumes = ((hello or {}).get("scene") or {}).get("volumes") or []
    if name == "i":
        return ("volume", (volume + 1) % len(volumes)) if len(volumes) > 1 else None
    if name in ("-", "="):
        values = list(settings.get("isovalues") or [])
        if not volumes or len(values) != len(volumes):
            return None
        v = volume if 0 <= volume < len(volumes) else 0
        low, high = volumes[v]["min"], volumes[v]["max"]
        step = (high - low) / ISOVALUE_STEPS
        values[v] = min(high, max(low, values[v] + (step if name == "=" else -step)))
        return ("settings", {"isovalues": values})
    if name in (",", "."):
        quality = int(settings.get("jpeg_quality", 80))
        return ("settings", {"jpeg_quality": max(10, quality - 10) if name == "," else min(100, quality + 10)})
    names = list(protocol.ENCODING_IDS)
    return ("settings", {"encoding": names[(names.index(encoding) + 1) % len(names)] if encoding in names else names[0]})


def controls_for(hello: dict) -> CameraControls:
    """Camera controls at the hello's camera, within its scene's bounds, Home at the scene's own
    camera."""
    c = hello["camera"]
    controls = CameraControls(c["eye"], c["look_at"], c["up"], c["fov"], bounds=hello["scene"].get("bounds"))
    home = hello["scene"].get("camera")
    if home:
        controls.home = (home["eye"], home["look_at"], home["up"], home["fov"])
    return controls


def render_size(framebuffer_size, scale: float, limits: dict) -> tuple[int, int]:
    """--scale: the render size for a window of these pixels, within the hello's limits."""
    clamp = lambda v, lo, hi: min(hi, max(lo, round(v)))
    return (clamp(framebuffer_size[0] * scale, limits["min_width"], limits["max_width"]),
            clamp(framebuffer_size[1] * scale, limits["min_height"], limits["max_height"]))


def letterbox(image_size, target_size):
    """The viewport (x, y, w, h) that shows an image of image_size whole, centred, aspect kept."""
    iw, ih = image_size
    tw, th = target_size
    scale = min(tw / iw, th / ih)
    w, h = max(1, round(iw * scale)), max(1, round(ih * scale))
    return (tw - w) // 2, (th - h) // 2, w, h


def link_text(stream) -> str:
    """What the server estimates of this client's link (its stats message) and the encoding of
    the newest delta, as the HUD shows them; empty before the first stats message."""
    link = (stream.server_stats or {}).get("link") or {}
    if not link:
        return ""
    figure = lambda v, unit: "-" if v is None else f"{v:g} {unit}"
    return (f" | link est. {figure(link.get('rate_mbit_per_s'), 'Mbit/s')}, RTT {figure(link.get('min_rtt_ms'), 'ms')}"
            f", {link.get('in_flight_bytes', 0) / 1e3:.0f} of {link.get('window_bytes', 0) / 1e3:.0f} kB in flight"
            f" | {encoding_text(stream.last_encoding, link)}")


class Hud:
    """The browser HUD's figures: display fps, deltas/s, pixel updates/s, Mbit/s, latency, and
    the server's estimate of the link."""

    def __init__(self):
        self.time, self.frames, self.last = time.monotonic(), 0, (0, 0, 0)
        self.text = "waiting for the server"

    def tick(self, stream):
        self.frames += 1
        now = time.monotonic()
        if now - self.time < 0.5 or stream is None:
            return False
        dt = now - self.time
        s = stream.stats
        deltas, pixels, nbytes = s.deltas - self.last[0], s.pixels - self.last[1], s.bytes - self.last[2]
        latency = percentile(s.latencies_ms[-20:], 0.5)
        oldest = percentile(s.oldest_ages_ms[-20:], 0.5)
        ms = lambda v: "-" if v is None else f"{v:.0f} ms"
        self.text = (f"{self.frames / dt:.0f} fps | {deltas / dt:.0f} deltas/s | {pixels / dt / 1e6:.2f} Mpx/s | "
                     f"{nbytes * 8 / dt / 1e6:.1f} Mbit/s | latency {ms(latency)} | oldest {ms(oldest)}"
                     + link_text(stream))
        del s.oldest_ages_ms[:-1000]
        self.time, self.frames, self.last = now, 0, (s.deltas, s.pixels, s.bytes)
        return True


class Renderer:
    """The GL side: a texture of the framebuffer, or with `warp` the framebuffer warped to the
    camera shown now, drawn over the whole target."""

    def __init__(self, ctx, warp=False):
        self.ctx, self.warp_enabled = ctx, warp
        self.program = ctx.program(vertex_shader=VERTEX, fragment_shader=FRAGMENT)
        quad = ctx.buffer(np.array([-1, -1, 1, -1, -1, 1, 1, 1], dtype="f4").tobytes())
        self.vao = ctx.vertex_array(self.program, [(quad, "2f", "corner")])
        self.texture = None
        self.warp: GLWarp | None = None
        self.version = -1

    def set_warp(self, on: bool):
        """Warp or not from the next upload on (which then writes everything again)."""
        self.warp_enabled = on
        if not on and self.warp is not None:
            self.warp.release()
            self.warp = None
        if on and self.warp is None and self.texture is not None:
            self.warp = GLWarp(self.ctx, *self.texture.size)
        self.version = -1

    @property
    def size(self):
        return None if self.texture is None else self.texture.size

    def upload(self, network: Network):
        stream = network.stream
        if stream is None or stream.framebuffer is None or stream.framebuffer_version == self.version:
            return False
        with network.lock:
            fb = stream.framebuffer
            if self.texture is None or self.texture.size != (fb.width, fb.height):
                if self.texture is not None:
                    self.texture.release()
                self.texture = self.ctx.texture((fb.width, fb.height), 3)
                self.texture.filter = (moderngl.LINEAR, moderngl.LINEAR)
                self.texture.repeat_x = self.texture.repeat_y = False
                if self.warp is not None:
                    self.warp.release()
                self.warp = GLWarp(self.ctx, fb.width, fb.height) if self.warp_enabled else None
            if self.warp is not None:
                self.warp.write(fb.pixels, fb.points)
            else:
                self.texture.write(fb.pixels.tobytes())
            self.version = stream.framebuffer_version
            drawn = stream.last_applied_seq
        stream.mark_drawn(drawn)
        return True

    def draw(self, target, camera: dict | None = None, viewport=None):
        """camera: the one shown now (eye, look_at, up, fov), which the warp warps to; viewport:
        where in the target (the whole target by default)."""
        if self.warp is not None and camera is not None:
            self.warp.render(camera)
        target.use()
        target.clear(0.07, 0.07, 0.07)  # the whole target: the letterbox bars too
        if viewport is not None:
            self.ctx.viewport = viewport
        if self.texture is not None:
            warped = self.warp is not None and camera is not None
            (self.warp.output if warped else self.warp.colours if self.warp else self.texture).use(0)
            self.program["bottom_up"] = warped
            self.vao.render(moderngl.TRIANGLE_STRIP)


OVERLAY_FRAGMENT = """#version 330
uniform sampler2D image;
in vec2 uv;
out vec4 color;
void main() { color = texture(image, uv); }"""


class HudOverlay:
    """The HUD drawn in the window (a window manager's title bar may not exist): text rendered
    by Pillow into a texture, blended over the top-left corner."""

    def __init__(self, ctx):
        self.ctx = ctx
        self.program = ctx.program(vertex_shader=VERTEX, fragment_shader=OVERLAY_FRAGMENT)
        quad = ctx.buffer(np.array([-1, -1, 1, -1, -1, 1, 1, 1], dtype="f4").tobytes())
        self.vao = ctx.vertex_array(self.program, [(quad, "2f", "corner")])
        self.texture = None
        self.text = None

    def update(self, lines):
        text = "\n".join(lines)
        if text == self.text:
            return
        from PIL import ImageDraw
        self.text = text
        probe = ImageDraw.Draw(Image.new("RGBA", (1, 1)))
        left, top, right, bottom = probe.multiline_textbbox((0, 0), text)
        image = Image.new("RGBA", (right + 16, bottom + 12), (0, 0, 0, 150))
        ImageDraw.Draw(image).multiline_text((8, 6), text, fill=(230, 230, 230, 255))
        if self.texture is not None:
            self.texture.release()
        self.texture = self.ctx.texture(image.size, 4, image.tobytes())

    def draw(self, target_size):
        if self.texture is None:
            return
        w, h = self.texture.size
        self.ctx.viewport = (8, max(0, target_size[1] - 8 - h), w, h)
        self.ctx.enable(moderngl.BLEND)
        self.ctx.blend_func = moderngl.SRC_ALPHA, moderngl.ONE_MINUS_SRC_ALPHA
        self.texture.use(0)
        self.vao.render(moderngl.TRIANGLE_STRIP)
        self.ctx.disable(moderngl.BLEND)


def isovalue_part(values: list, volume: int) -> str:
    """The HUD's isovalue: the one - and = step, and which of how many volumes it is."""
    if not values:
        return ""
    v = volume if 0 <= volume < len(values) else 0
    which = f" (volume {v + 1} of {len(values)}, I next)" if len(values) > 1 else ""
    return f"isovalue {values[v]:.4g}{which} - =  "


def settings_line(settings: dict | None, warping: bool, volume: int = 0) -> str:
    if not settings:
        return "settings: waiting for the server"
    on = lambda v: "on" if v else "off"
    return (f"alpha {settings.get('alpha', 1):g} [ ]  jitter {on(settings.get('jitter'))} J  shadows "
            f"{on(settings.get('shadows'))} K  reproject {on(settings.get('reproject'))} R  warp here {on(warping)} V  "
            f"{settings.get('encoding', '?')} C  q {settings.get('jpeg_quality', '?')} , .  "
            + isovalue_part(settings.get("isovalues") or [], volume)
            + "|  N scene  P still  Esc quits")


def save_screenshot(target, path):
    w, h = target.size
    pixels = np.frombuffer(target.read(components=3), dtype=np.uint8).reshape(h, w, 3)
    Image.fromarray(np.flipud(pixels)).save(path)


def shown_camera(network: Network) -> dict | None:
    """Headless: the session's camera as last heard (the hello's, or another client's)."""
    stream = network.stream
    if network.remote_camera is not None:
        eye, look_at, up, fov = network.remote_camera
        return {"eye": eye, "look_at": look_at, "up": up, "fov": fov}
    if stream is not None and stream.hello is not None:
        return stream.hello["camera"]
    return None


def as_camera(eye, look_at, up, fov) -> dict:
    return {"eye": list(eye), "look_at": list(look_at), "up": list(up), "fov": fov}


def run_headless(network: Network, args) -> int:
    ctx = moderngl.create_context(standalone=True, backend="egl")
    renderer, hud = Renderer(ctx, warp=not args.no_warp), Hud()
    fbo = None
    deadline = time.monotonic() + args.seconds if args.seconds else None
    while (deadline is None or time.monotonic() < deadline) and not network.refused and not still_done(network, args):
        renderer.upload(network)
        if renderer.texture is not None and (fbo is None or fbo.size != renderer.texture.size):
            fbo = ctx.simple_framebuffer(renderer.texture.size)
        if fbo is not None:
            renderer.draw(fbo, shown_camera(network))
        if hud.tick(network.stream) and args.verbose:
            print(f"frameless-view: {hud.text}", flush=True)
        time.sleep(1 / 60)
    return finish(network, fbo, args)


def still_done(network, args) -> bool:
    """--still without --seconds: the viewer's work ends once the still is saved."""
    return bool(args.still and not args.seconds and network.stills_saved)


def finish(network, target, args) -> int:
    network.stop()
    if network.refused:
        return 2
    if args.screenshot:
        if target is None:
            print(f"frameless-view: nothing to save: no image arrived from {args.url}", file=sys.stderr)
            return 1
        save_screenshot(target, args.screenshot)
        print(f"frameless-view: saved {args.screenshot}")
    return 0 if network.connected_once else 1


def run_window(network: Network, args) -> int:
    import glfw

    if not glfw.init():
        print("frameless-view: cannot open a window (no display?); try --headless", file=sys.stderr)
        return 1
    glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
    glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
    glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
    glfw.window_hint(glfw.RESIZABLE, True)
    # One window pixel per image pixel: wait (briefly) for the hello to know the image's size.
    waited_until = time.monotonic() + min(5.0, args.seconds or 5.0)
    while network.stream is None and time.monotonic() < waited_until:
        time.sleep(0.02)
    width, height = (network.stream.hello["width"], network.stream.hello["height"]) if network.stream \
        else (args.width, args.height)
    if args.size:
        width, height = args.size
    window = glfw.create_window(width, height, "frameless-view", None, None)
    if not window:
        glfw.terminate()
        print("frameless-view: cannot create an OpenGL 3.3 window; try --headless", file=sys.stderr)
        return 1
    glfw.make_context_current(window)
    glfw.swap_interval(1)
    ctx = moderngl.create_context()
    renderer, hud = Renderer(ctx, warp=not args.no_warp), Hud()
    overlay = None if args.no_hud else HudOverlay(ctx)
    controls: CameraControls | None = None
    keys, drag = set(), {"last": None, "mode": None}
    sized_for = (width, height)
    hello_seen = None
    volume = [0]  # the volume whose isovalue - and = step (I: the next; the first again in a new scene)
    scene_asked = [None, 0.0]  # the scene N asked for and when, until its hello comes (or SCENE_HOLD_S)
    asked_for, window_changed = [None], [0.0]  # --scale: the size last asked for; when the window last changed

    def on_resize(win, w, h):
        window_changed[0] = time.monotonic()

    def apply_key(name, escape):
        stream = network.stream
        action = key_action(name, escape, network.settings.now(), network.encoding, renderer.warp_enabled,
                            stream.hello if stream is not None else None, volume[0],
                            scene_asked[0] if time.monotonic() - scene_asked[1] < SCENE_HOLD_S else None)
        if action is None:
            return False
        if action[0] == "quit":
            glfw.set_window_should_close(window, True)
        elif action[0] == "scene":
            network.scene_to_send = action[1]
            scene_asked[:] = [action[1], time.monotonic()]
        elif action[0] == "still":
            network.still_to_request = action[1]
        elif action[0] == "volume":
            volume[0] = action[1]
        elif action[0] == "settings":
            network.settings.ask(action[1])
            if "encoding" in action[1]:
                network.encoding = action[1]["encoding"]
        else:  # the warp here, on or off: geometry with it
            renderer.set_warp(action[1])
            network.settings.ask({"geometry": action[1]})
        return True

    def on_button(win, button, action, mods):
        if action == glfw.PRESS:
            # Where the pointer was when the button went down: the last motion event's position
            # (querying it now would give where it is after events still queued).
            drag["last"] = drag.get("pointer") or glfw.get_cursor_pos(win)
            drag["mode"] = "pan" if button == glfw.MOUSE_BUTTON_RIGHT or mods & glfw.MOD_SHIFT else "orbit"
        elif action == glfw.RELEASE:
            drag["last"] = None

    def on_cursor(win, x, y):
        drag["pointer"] = (x, y)
        if drag["last"] is None or controls is None:
            return
        dx, dy = x - drag["last"][0], y - drag["last"][1]
        drag["last"] = (x, y)
        if drag["mode"] == "orbit":
            controls.orbit(dx, dy, glfw.get_window_size(win)[1])
        else:
            controls.pan(dx, dy, glfw.get_window_size(win)[1])

    def on_scroll(win, dx, dy):
        if controls is not None:
            controls.zoom(float(np.exp(-dy * 0.1)))

    def on_key(win, key, scancode, action, mods):
        name = glfw.get_key_name(key, scancode)
        lowered = (name or "").lower()
        if action == glfw.PRESS and controls is not None and (key == glfw.KEY_HOME or lowered in ("h", "f")):
            controls.fit() if lowered == "f" else controls.reset()
            predictor.reset()  # a jump, no motion to extrapolate
            return
        if action == glfw.PRESS and apply_key(name, key == glfw.KEY_ESCAPE):
            return
        if not name:
            return
        if action == glfw.PRESS:
            keys.add(name.lower())
        elif action == glfw.RELEASE:
            keys.discard(name.lower())

    glfw.set_mouse_button_callback(window, on_button)
    glfw.set_cursor_pos_callback(window, on_cursor)
    glfw.set_scroll_callback(window, on_scroll)
    glfw.set_key_callback(window, on_key)
    glfw.set_framebuffer_size_callback(window, on_resize)

    predictor, sent = CameraPredictor(), None
    start = last = time.monotonic()
    while not glfw.window_should_close(window) and not network.refused and not still_done(network, args):
        now = time.monotonic()
        if args.seconds and now - start >= args.seconds:
            break
        glfw.poll_events()
        stream = network.stream
        if stream is not None and stream.hello is not None:
            if stream.hello is not hello_seen:
                # A new hello (connected, resized, or another scene): its camera, bounds and home.
                if hello_seen is None or hello_seen["scene"]["name"] != stream.hello["scene"]["name"]:
                    volume[0] = 0
                if stream.hello["scene"]["name"] == scene_asked[0]:
                    scene_asked[0] = None
                hello_seen = stream.hello
                controls = controls_for(hello_seen)
                predictor.reset()  # a hello's camera is no motion to extrapolate
                sent = controls.camera()
            size = (stream.hello["width"], stream.hello["height"])
            if size != sized_for and not args.size and not args.scale:
                glfw.set_window_size(window, *size)  # one window pixel per image pixel
                sized_for = size
            if args.scale and not network.session:
                wanted = render_size(glfw.get_framebuffer_size(window), args.scale, stream.hello["limits"])
                if wanted != asked_for[0] and now - window_changed[0] >= 0.25:
                    network.size_to_send = asked_for[0] = wanted
        if controls is not None:
            if network.remote_camera is not None:
                controls.set(*network.remote_camera)
                network.remote_camera = None
                predictor.reset()  # another client's camera: nothing to extrapolate, nothing to send back
                sent = controls.camera()
            controls.fly(keys, now - last)
            camera = controls.camera() if controls.changed else None
            if renderer.warp_enabled and not args.no_predict:
                # Warping: send the camera it expects to show when the pixels arrive (camera_prediction.py).
                eye, look_at, up, fov = controls.camera()
                predictor.observe(now, {"eye": eye, "look_at": look_at, "up": up, "fov": fov})
                p = predictor.predict(sample_age_s(stream.stats.latencies_ms, stream.stats.oldest_ages_ms)
                                      if stream is not None else 0.0)
                predicted = (p["eye"], p["look_at"], p["up"], p["fov"])
                if controls.changed or (sent is not None and predicted != sent):
                    camera = predicted  # when the motion stops, the shown camera itself
            if camera is not None:
                network.camera = sent = camera  # the newest wins; the network thread sends it
                controls.changed = False
        last = now
        renderer.upload(network)
        fw, fh = glfw.get_framebuffer_size(window)
        ctx.viewport = (0, 0, fw, fh)
        viewport = letterbox(renderer.size, (fw, fh)) if renderer.size else None
        renderer.draw(ctx.screen, as_camera(*controls.camera()) if controls is not None else None, viewport)
        if hud.tick(network.stream):
            glfw.set_window_title(window, f"frameless-view: {network.status} | {hud.text}")
        if overlay is not None:
            overlay.update([f"{network.status}", hud.text, settings_line(network.settings.now(), renderer.warp_enabled, volume[0])])
            overlay.draw((fw, fh))
        if args.screenshot and args.seconds and time.monotonic() - start >= args.seconds - 0.05:
            break
        glfw.swap_buffers(window)
    code = finish(network, ctx.screen if renderer.texture is not None else None, args)
    glfw.terminate()
    return code


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="frameless-view", description="Desktop viewer of a Frameless server")
    parser.add_argument("url", nargs="?", default="ws://127.0.0.1:8080/ws",
                        help="the server's WebSocket URL, or the page's http:// URL that `frameless serve` prints")
    parser.add_argument("--session", help="join the shared session NAME")
    parser.add_argument("--token", help="the server's token (default: $FRAMELESS_TOKEN)")
    parser.add_argument("--encoding", default="zstd", choices=list(protocol.ENCODING_IDS))
    parser.add_argument("--headless", action="store_true",
                        help="render offscreen through EGL (the default when there is no DISPLAY)")
    parser.add_argument("--screenshot", metavar="OUT.png", help="save what the window shows after --seconds")
    parser.add_argument("--seconds", type=float, default=0.0, help="exit after this many seconds (0: run until closed)")
    parser.add_argument("--width", type=int, default=1280, help="window width before the first hello")
    parser.add_argument("--height", type=int, default=720, help="window height before the first hello")
    parser.add_argument("--verbose", action="store_true", help="print the HUD figures (headless)")
    parser.add_argument("--size", type=lambda s: tuple(int(v) for v in s.lower().split("x")), metavar="WxH",
                        help="the window's size (default: the image's; the image is letterboxed into it)")
    parser.add_argument("--no-hud", action="store_true", help="no HUD drawn in the window (the title keeps it)")
    parser.add_argument("--no-warp", action="store_true",
                        help="show the server's pixels as they are, without asking for geometry and warping "
                             "them to the camera shown now")
    parser.add_argument("--no-predict", action="store_true",
                        help="while warping, send the camera shown, not the one expected when its pixels arrive")
    parser.add_argument("--scale", type=float, metavar="F",
                        help="the render size follows the window: its pixels times F (0.1 to 1; a session of its own "
                             "only). Default: the server's size, the window one pixel per image pixel")
    parser.add_argument("--scene", help="show this scene (one the server serves, by name)")
    parser.add_argument("--still", type=int, metavar="SPP",
                        help="have the server render a still of the view at SPP samples per pixel once connected")
    parser.add_argument("--still-out", metavar="OUT.png",
                        help="where a still is saved (default: frameless-SCENE-WxH-SPPspp.png here)")
    args = parser.parse_args(argv)
    if args.scale is not None and not 0.1 <= args.scale <= 1:
        parser.error("--scale is between 0.1 and 1")
    if args.still is not None and not 1 <= args.still <= 256:
        parser.error("--still is 1 to 256 samples per pixel")
    if args.screenshot and not args.seconds:
        parser.error("--screenshot needs --seconds")
    args.url, session, token = websocket_url(args.url)
    network = Network(args.url, args.session or session, args.encoding, args.token or token,
                      geometry=not args.no_warp, scene=args.scene, still_out=args.still_out)
    network.still_to_request = args.still
    network.start()
    try:
        if args.headless or not os.environ.get("DISPLAY"):
            return run_headless(network, args)
        return run_window(network, args)
    except KeyboardInterrupt:
        return 0
    finally:
        network.stop()


if __name__ == "__main__":
    sys.exit(main())

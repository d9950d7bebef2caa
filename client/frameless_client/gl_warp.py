"""The desktop viewer's warp on the GPU (moderngl): warp.py's three steps, splat, cracks, holes,
as two passes. The splat draws one point per framebuffer pixel into an offscreen target, the
point's key as its depth (LESS: the nearest wins, and among equal keys the first drawn, which
is the first in row-major order); the fill pass reads that target and the framebuffer.
tests/client/test_gl_warp.py checks it against warp.warp."""
from __future__ import annotations

import moderngl
import numpy as np

from . import warp

SPLAT_VERTEX = """#version 330
uniform sampler2D points;   // RGBA32F: xyz, w (1 surface, 0 background, all 0: none)
uniform sampler2D colours;  // RGB8: the framebuffer
uniform vec3 eye, forward, right_step, down_step;
uniform vec2 size;
uniform float background_key;
flat out vec3 colour;
flat out float key;
void main() {
    int w = int(size.x);
    ivec2 source = ivec2(gl_VertexID % w, gl_VertexID / w);
    vec4 p = texelFetch(points, source, 0);
    colour = texelFetch(colours, source, 0).rgb;
    gl_PointSize = 1.0;
    gl_Position = vec4(2.0, 2.0, 2.0, 1.0);  // outside: dropped
    key = 1.0;
    if (p == vec4(0.0)) return;
    vec3 d = p.xyz - p.w * eye;
    float z = dot(d, forward);
    if (!(z > 1e-6)) return;
    vec3 q = d / z;
    float x = 0.5 * size.x + dot(q, right_step) / dot(right_step, right_step);
    float y = 0.5 * size.y + dot(q, down_step) / dot(down_step, down_step);
    if (!(x >= 0.0 && y >= 0.0 && x < size.x && y < size.y)) return;
    key = p.w == 0.0 ? background_key : 1.0 - 1.0 / (1.0 + z);
    // The centre of pixel (floor x, floor y), row 0 at the top.
    vec2 centre = floor(vec2(x, y)) + 0.5;
    gl_Position = vec4(2.0 * centre.x / size.x - 1.0, 1.0 - 2.0 * centre.y / size.y, 0.0, 1.0);
}"""

SPLAT_FRAGMENT = """#version 330
flat in vec3 colour;
flat in float key;
out vec4 result;
void main() {
    gl_FragDepth = key;
    result = vec4(colour, 1.0);
}"""

FILL_VERTEX = """#version 330
in vec2 corner;
void main() { gl_Position = vec4(corner, 0.0, 1.0); }"""

FILL_FRAGMENT = """#version 330
uniform sampler2D splat_colour, splat_key, shown;
uniform vec2 size;
uniform int min_neighbours;
out vec4 result;
void main() {
    // Window row 0 is the image's bottom row: flip to image rows (row 0 at the top).
    ivec2 p = ivec2(int(gl_FragCoord.x), int(size.y) - 1 - int(gl_FragCoord.y));
    ivec2 t = ivec2(p.x, int(size.y) - 1 - p.y);  // the splat target is drawn in window rows
    if (texelFetch(splat_key, t, 0).r < 1.0) { result = vec4(texelFetch(splat_colour, t, 0).rgb, 1.0); return; }
    int neighbours = 0;
    float best = -1.0;
    vec3 colour = vec3(0.0);
    for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
            ivec2 n = p + ivec2(dx, dy);
            if ((dx == 0 && dy == 0) || n.x < 0 || n.y < 0 || n.x >= int(size.x) || n.y >= int(size.y)) continue;
            ivec2 nt = ivec2(n.x, int(size.y) - 1 - n.y);
            float k = texelFetch(splat_key, nt, 0).r;
            if (!(k < 1.0)) continue;
            ++neighbours;
            if (k > best) { best = k; colour = texelFetch(splat_colour, nt, 0).rgb; }
        }
    result = vec4(neighbours >= min_neighbours ? colour : texelFetch(shown, p, 0).rgb, 1.0);
}"""


class GLWarp:
    """Keeps the framebuffer's colours and points as textures (written by the caller) and warps
    them into `output`, a texture the size of the image, for a camera."""

    def __init__(self, ctx: moderngl.Context, width: int, height: int):
        self.ctx, self.width, self.height = ctx, width, height
        self.colours = ctx.texture((width, height), 3)
        self.points = ctx.texture((width, height), 4, dtype="f4")
        for t in (self.colours, self.points):
            t.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.splat_colour = ctx.texture((width, height), 4)
        self.splat_key = ctx.depth_texture((width, height))
        self.splat_key.compare_func = ""
        self.splat_key.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.splat_target = ctx.framebuffer([self.splat_colour], self.splat_key)
        self.output = ctx.texture((width, height), 4)
        self.output.filter = (moderngl.LINEAR, moderngl.LINEAR)
        self.output_target = ctx.framebuffer([self.output])
        self.splat = ctx.program(vertex_shader=SPLAT_VERTEX, fragment_shader=SPLAT_FRAGMENT)
        self.fill = ctx.program(vertex_shader=FILL_VERTEX, fragment_shader=FILL_FRAGMENT)
        self.splat["points"], self.splat["colours"] = 0, 1
        self.fill["splat_colour"], self.fill["splat_key"], self.fill["shown"] = 0, 1, 2
        self.splat["size"] = self.fill["size"] = (float(width), float(height))
        self.splat["background_key"] = float(warp.BACKGROUND_KEY)
        self.fill["min_neighbours"] = warp.MIN_CRACK_NEIGHBOURS
        self.points_vao = ctx.vertex_array(self.splat, [])
        quad = ctx.buffer(np.array([-1, -1, 1, -1, -1, 1, 1, 1], dtype="f4").tobytes())
        self.quad_vao = ctx.vertex_array(self.fill, [(quad, "2f", "corner")])

    def write(self, pixels: np.ndarray, points: np.ndarray):
        """The whole framebuffer: pixels (h, w, 3) uint8 and points (h, w, 4) float32, row 0 at
        the top (texture row 0 is image row 0; the passes index by image rows)."""
        self.colours.write(np.ascontiguousarray(pixels).tobytes())
        self.points.write(np.ascontiguousarray(points, dtype=np.float32).tobytes())

    def render(self, camera: dict):
        """Warps into self.output (its row 0 is the image's bottom row, as any render target)."""
        eye, forward, right, down = warp.camera_basis(camera, self.width, self.height)
        self.splat["eye"], self.splat["forward"] = tuple(map(float, eye)), tuple(map(float, forward))
        self.splat["right_step"], self.splat["down_step"] = tuple(map(float, right)), tuple(map(float, down))
        ctx = self.ctx
        self.splat_target.use()
        ctx.viewport = (0, 0, self.width, self.height)
        self.splat_target.clear(0.0, 0.0, 0.0, 0.0, depth=1.0)
        ctx.enable(moderngl.DEPTH_TEST)
        ctx.depth_func = "<"
        self.points.use(0)
        self.colours.use(1)
        self.points_vao.render(moderngl.POINTS, vertices=self.width * self.height)
        ctx.disable(moderngl.DEPTH_TEST)
        self.output_target.use()
        ctx.viewport = (0, 0, self.width, self.height)
        self.splat_colour.use(0)
        self.splat_key.use(1)
        self.colours.use(2)
        self.quad_vao.render(moderngl.TRIANGLE_STRIP)

    def read(self) -> np.ndarray:
        """The last output as (h, w, 3) uint8, row 0 at the top."""
        data = np.frombuffer(self.output.read(), dtype=np.uint8).reshape(self.height, self.width, 4)
        return np.flipud(data)[..., :3].copy()

    def release(self):
        for o in (self.colours, self.points, self.splat_colour, self.splat_key, self.splat_target, self.output,
                  self.output_target, self.splat, self.fill, self.points_vao, self.quad_vao):
            o.release()

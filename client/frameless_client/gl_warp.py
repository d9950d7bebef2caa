"""The desktop viewer's warp on the GPU (moderngl): warp.py's three steps, splat, cracks, holes.
The splat draws one point per framebuffer pixel into an offscreen target, the point's key as
its depth (LESS: the nearest wins, and among equal keys the first drawn, which is the first in
row-major order); the crack pass reads that target and writes the known pixels (colour, 1) and
the others (0, 0) as float texels, the pyramid's level 0; push passes sum 2x2 blocks level by
level up to 1x1, pull passes take each level's means from the top down, and the last pass puts
the known pixels, the holes' means and (where nothing is known) the framebuffer together.
Every pyramid texture holds image row y at texel row y, so its 2x2 blocks are the reference's.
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

CRACK_FRAGMENT = """#version 330
uniform sampler2D splat_colour, splat_key;
uniform vec2 size;
uniform int min_neighbours;
out vec4 result;
void main() {
    // Drawn in image rows (texel row y is image row y); the splat target is in window rows.
    ivec2 p = ivec2(gl_FragCoord.xy);
    ivec2 t = ivec2(p.x, int(size.y) - 1 - p.y);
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
    result = neighbours >= min_neighbours ? vec4(colour, 1.0) : vec4(0.0);
}"""

PUSH_FRAGMENT = """#version 330
uniform sampler2D finer;  // (colour x known, known) sums, one level down
out vec4 result;
vec4 at(ivec2 q, ivec2 n) { return q.x < n.x && q.y < n.y ? texelFetch(finer, q, 0) : vec4(0.0); }
void main() {
    ivec2 n = textureSize(finer, 0), q = 2 * ivec2(gl_FragCoord.xy);
    result = (at(q, n) + at(q + ivec2(1, 0), n)) + (at(q + ivec2(0, 1), n) + at(q + ivec2(1, 1), n));
}"""

PULL_FRAGMENT = """#version 330
uniform sampler2D sums;    // this level's (colour x known, known)
uniform sampler2D parent;  // the means one level up (alpha 1: defined)
uniform int top;
out vec4 result;
void main() {
    ivec2 p = ivec2(gl_FragCoord.xy);
    vec4 s = texelFetch(sums, p, 0);
    if (s.a > 0.0) result = vec4(s.rgb / s.a, 1.0);
    else result = top != 0 ? vec4(0.0) : texelFetch(parent, p / 2, 0);
}"""

COMPOSE_FRAGMENT = """#version 330
uniform sampler2D known, means, shown;  // all in image rows
uniform vec2 size;
out vec4 result;
void main() {
    // Window row 0 is the image's bottom row.
    ivec2 p = ivec2(int(gl_FragCoord.x), int(size.y) - 1 - int(gl_FragCoord.y));
    vec4 k = texelFetch(known, p, 0), m = texelFetch(means, p, 0);
    result = vec4(k.a > 0.0 ? k.rgb : m.a > 0.0 ? m.rgb : texelFetch(shown, p, 0).rgb, 1.0);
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
        # The push-pull pyramid: level 0 the image, each next ceil(half) of it, down to 1x1.
        sizes = [(width, height)]
        while sizes[-1] != (1, 1):
            sizes.append(((sizes[-1][0] + 1) // 2, (sizes[-1][1] + 1) // 2))
        self.sums = [ctx.texture(size, 4, dtype="f4") for size in sizes]
        self.means = [ctx.texture(size, 4, dtype="f4") for size in sizes]
        for t in self.sums + self.means:
            t.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self.sum_targets = [ctx.framebuffer([t]) for t in self.sums]
        self.mean_targets = [ctx.framebuffer([t]) for t in self.means]
        self.splat = ctx.program(vertex_shader=SPLAT_VERTEX, fragment_shader=SPLAT_FRAGMENT)
        self.crack = ctx.program(vertex_shader=FILL_VERTEX, fragment_shader=CRACK_FRAGMENT)
        self.push = ctx.program(vertex_shader=FILL_VERTEX, fragment_shader=PUSH_FRAGMENT)
        self.pull = ctx.program(vertex_shader=FILL_VERTEX, fragment_shader=PULL_FRAGMENT)
        self.compose = ctx.program(vertex_shader=FILL_VERTEX, fragment_shader=COMPOSE_FRAGMENT)
        self.splat["points"], self.splat["colours"] = 0, 1
        self.crack["splat_colour"], self.crack["splat_key"] = 0, 1
        self.push["finer"] = 0
        self.pull["sums"], self.pull["parent"] = 0, 1
        self.compose["known"], self.compose["means"], self.compose["shown"] = 0, 1, 2
        self.splat["size"] = self.crack["size"] = self.compose["size"] = (float(width), float(height))
        self.splat["background_key"] = float(warp.BACKGROUND_KEY)
        self.crack["min_neighbours"] = warp.MIN_CRACK_NEIGHBOURS
        self.points_vao = ctx.vertex_array(self.splat, [])
        self.quad = ctx.buffer(np.array([-1, -1, 1, -1, -1, 1, 1, 1], dtype="f4").tobytes())
        self.quads = {name: ctx.vertex_array(program, [(self.quad, "2f", "corner")])
                      for name, program in (("crack", self.crack), ("push", self.push), ("pull", self.pull),
                                            ("compose", self.compose))}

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
        self.sum_targets[0].use()
        ctx.viewport = (0, 0, self.width, self.height)
        self.splat_colour.use(0)
        self.splat_key.use(1)
        self.quads["crack"].render(moderngl.TRIANGLE_STRIP)
        for level in range(1, len(self.sums)):
            self.sum_targets[level].use()
            ctx.viewport = (0, 0, *self.sums[level].size)
            self.sums[level - 1].use(0)
            self.quads["push"].render(moderngl.TRIANGLE_STRIP)
        for level in reversed(range(len(self.sums))):
            self.mean_targets[level].use()
            ctx.viewport = (0, 0, *self.means[level].size)
            self.pull["top"] = int(level == len(self.sums) - 1)
            self.sums[level].use(0)
            # The top has no parent (and must not read its own target): any other texture.
            (self.means[level + 1] if level + 1 < len(self.means) else self.sums[level]).use(1)
            self.quads["pull"].render(moderngl.TRIANGLE_STRIP)
        self.output_target.use()
        ctx.viewport = (0, 0, self.width, self.height)
        self.sums[0].use(0)
        self.means[0].use(1)
        self.colours.use(2)
        self.quads["compose"].render(moderngl.TRIANGLE_STRIP)

    def read(self) -> np.ndarray:
        """The last output as (h, w, 3) uint8, row 0 at the top."""
        data = np.frombuffer(self.output.read(), dtype=np.uint8).reshape(self.height, self.width, 4)
        return np.flipud(data)[..., :3].copy()

    def release(self):
        for o in (self.colours, self.points, self.splat_colour, self.splat_key, self.splat_target, self.output,
                  self.output_target, self.splat, self.crack, self.push, self.pull, self.compose, self.points_vao,
                  self.quad, *self.quads.values(), *self.sums, *self.means, *self.sum_targets, *self.mean_targets):
            o.release()

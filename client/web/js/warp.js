// The page's warp on the GPU (WebGL2): what it holds, warped to the camera it shows now at every
// frame, so the picture follows the mouse at the display's rate while new pixels arrive. The
// three steps of client/frameless_client/warp.py (the reference; PROTOCOL.md, "Warping"): splat
// every pixel's point nearest first, fill cracks from the farthest of >= 3 reached neighbours,
// fill the holes left by push-pull over the known pixels (a pyramid of 2x2 sums, then means from
// the top down), as gl_warp.py does. The pyramid renders into float textures
// (EXT_color_buffer_float); without that extension holes keep the framebuffer's colour.
// tests/browser checks it against the reference.

export const BACKGROUND_KEY = 1 - 2 ** -20;
export const MIN_CRACK_NEIGHBOURS = 3;

const SPLAT_VERTEX = `#version 300 es
precision highp float;
precision highp int;
uniform highp sampler2D points;   // RGBA32F: xyz, w (1 surface, 0 background, all 0: none)
uniform highp sampler2D colours;  // RGB8: the framebuffer, row 0 at the top
uniform vec3 eye, forward, rightStep, downStep;
uniform vec2 size;
uniform float backgroundKey;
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
  float x = 0.5 * size.x + dot(q, rightStep) / dot(rightStep, rightStep);
  float y = 0.5 * size.y + dot(q, downStep) / dot(downStep, downStep);
  if (!(x >= 0.0 && y >= 0.0 && x < size.x && y < size.y)) return;
  key = p.w == 0.0 ? backgroundKey : 1.0 - 1.0 / (1.0 + z);
  vec2 centre = floor(vec2(x, y)) + 0.5;  // image row 0 at the top
  gl_Position = vec4(2.0 * centre.x / size.x - 1.0, 1.0 - 2.0 * centre.y / size.y, 0.0, 1.0);
}`;

const SPLAT_FRAGMENT = `#version 300 es
precision highp float;
flat in vec3 colour;
flat in float key;
out vec4 result;
void main() {
  gl_FragDepth = key;
  result = vec4(colour, 1.0);
}`;

const FILL_VERTEX = `#version 300 es
in vec2 corner;
void main() { gl_Position = vec4(corner, 0.0, 1.0); }`;

const CRACK_FRAGMENT = `#version 300 es
precision highp float;
precision highp int;
uniform highp sampler2D splatColour, splatKey;
uniform vec2 size;
uniform int minNeighbours;
out vec4 result;
void main() {
  int h = int(size.y);
  // Drawn in image rows (texel row y is image row y, so the pyramid's 2x2 blocks are the
  // reference's); the splat target is in window rows: t = (x, h - 1 - y).
  ivec2 p = ivec2(gl_FragCoord.xy);
  ivec2 t = ivec2(p.x, h - 1 - p.y);
  if (texelFetch(splatKey, t, 0).r < 1.0) { result = vec4(texelFetch(splatColour, t, 0).rgb, 1.0); return; }
  int neighbours = 0;
  float best = -1.0;
  vec3 colour = vec3(0.0);
  for (int dy = -1; dy <= 1; ++dy)
    for (int dx = -1; dx <= 1; ++dx) {
      ivec2 n = p + ivec2(dx, dy);
      if ((dx == 0 && dy == 0) || n.x < 0 || n.y < 0 || n.x >= int(size.x) || n.y >= h) continue;
      ivec2 nt = ivec2(n.x, h - 1 - n.y);
      float k = texelFetch(splatKey, nt, 0).r;
      if (!(k < 1.0)) continue;
      ++neighbours;
      if (k > best) { best = k; colour = texelFetch(splatColour, nt, 0).rgb; }
    }
  result = neighbours >= minNeighbours ? vec4(colour, 1.0) : vec4(0.0);
}`;

const PUSH_FRAGMENT = `#version 300 es
precision highp float;
precision highp int;
uniform highp sampler2D finer;  // (colour x known, known) sums, one level down
out vec4 result;
vec4 at(ivec2 q, ivec2 n) { return q.x < n.x && q.y < n.y ? texelFetch(finer, q, 0) : vec4(0.0); }
void main() {
  ivec2 n = textureSize(finer, 0), q = 2 * ivec2(gl_FragCoord.xy);
  result = (at(q, n) + at(q + ivec2(1, 0), n)) + (at(q + ivec2(0, 1), n) + at(q + ivec2(1, 1), n));
}`;

const PULL_FRAGMENT = `#version 300 es
precision highp float;
precision highp int;
uniform highp sampler2D sums;    // this level's (colour x known, known)
uniform highp sampler2D parent;  // the means one level up (alpha 1: defined)
uniform int top;
out vec4 result;
void main() {
  ivec2 p = ivec2(gl_FragCoord.xy);
  vec4 s = texelFetch(sums, p, 0);
  if (s.a > 0.0) result = vec4(s.rgb / s.a, 1.0);
  else result = top != 0 ? vec4(0.0) : texelFetch(parent, p / 2, 0);
}`;

const COMPOSE_FRAGMENT = `#version 300 es
precision highp float;
precision highp int;
uniform highp sampler2D known, means, shown;  // all in image rows
uniform vec2 size;
uniform int pushPull;
out vec4 result;
void main() {
  // Window row 0 is the image's bottom row.
  ivec2 p = ivec2(int(gl_FragCoord.x), int(size.y) - 1 - int(gl_FragCoord.y));
  vec4 k = texelFetch(known, p, 0), m = pushPull != 0 ? texelFetch(means, p, 0) : vec4(0.0);
  result = vec4(k.a > 0.0 ? k.rgb : m.a > 0.0 ? m.rgb : texelFetch(shown, p, 0).rgb, 1.0);
}`;

function compile(gl, type, source) {
  const shader = gl.createShader(type);
  gl.shaderSource(shader, source);
  gl.compileShader(shader);
  if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) throw new Error(`warp shader: ${gl.getShaderInfoLog(shader)}`);
  return shader;
}

function link(gl, vertex, fragment) {
  const program = gl.createProgram();
  gl.attachShader(program, compile(gl, gl.VERTEX_SHADER, vertex));
  gl.attachShader(program, compile(gl, gl.FRAGMENT_SHADER, fragment));
  gl.bindAttribLocation(program, 0, 'corner');  // one quad vertex array serves every pass
  gl.linkProgram(program);
  if (!gl.getProgramParameter(program, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(program));
  return program;
}

function texture(gl, internal, format, type, width, height) {
  const t = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D, t);
  gl.texImage2D(gl.TEXTURE_2D, 0, internal, width, height, 0, format, type, null);
  for (const [k, v] of [[gl.TEXTURE_MIN_FILTER, gl.NEAREST], [gl.TEXTURE_MAG_FILTER, gl.NEAREST],
    [gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE], [gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE]]) gl.texParameteri(gl.TEXTURE_2D, k, v);
  return t;
}

function target(gl, colour) {
  const framebuffer = gl.createFramebuffer();
  gl.bindFramebuffer(gl.FRAMEBUFFER, framebuffer);
  gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, colour, 0);
  gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  return framebuffer;
}

// eye, forward (unit), right and down (one pixel each), as the server's Camera builds them.
export function cameraBasis(camera, width, height) {
  const sub = (a, b) => a.map((v, i) => v - b[i]);
  const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
  const unit = (a) => { const n = Math.hypot(...a); return a.map((v) => v / n); };
  const forward = unit(sub(camera.lookAt, camera.eye));
  const right = unit(cross(forward, camera.up));
  const up = cross(right, forward);
  const pixel = (2 * Math.tan((camera.fov * Math.PI) / 360)) / height;
  return { eye: camera.eye, forward, right: right.map((v) => v * pixel), down: up.map((v) => -v * pixel) };
}

export class Warp {
  // colours: the caller's RGB8 texture of the framebuffer (row 0 at the top), width x height.
  constructor(gl, colours, width, height) {
    this.gl = gl;
    this.colours = colours;
    this.width = width;
    this.height = height;
    this.points = texture(gl, gl.RGBA32F, gl.RGBA, gl.FLOAT, width, height);
    this.splatColour = texture(gl, gl.RGBA8, gl.RGBA, gl.UNSIGNED_BYTE, width, height);
    this.splatKey = texture(gl, gl.DEPTH_COMPONENT32F, gl.DEPTH_COMPONENT, gl.FLOAT, width, height);
    this.splatTarget = gl.createFramebuffer();
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.splatTarget);
    gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, this.splatColour, 0);
    gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.TEXTURE_2D, this.splatKey, 0);
    this.output = texture(gl, gl.RGBA8, gl.RGBA, gl.UNSIGNED_BYTE, width, height);
    this.outputTarget = target(gl, this.output);
    // Step 3's pyramid: level 0 the image, each next ceil(half) of it, down to 1x1; without float
    // render targets, level 0 alone (the known pixels) in RGBA8 and no means.
    this.pushPull = !!gl.getExtension('EXT_color_buffer_float');
    this.sizes = [[width, height]];
    while (this.pushPull && (this.sizes.at(-1)[0] > 1 || this.sizes.at(-1)[1] > 1))
      this.sizes.push([Math.ceil(this.sizes.at(-1)[0] / 2), Math.ceil(this.sizes.at(-1)[1] / 2)]);
    const level = ([w, h]) => (this.pushPull ? texture(gl, gl.RGBA32F, gl.RGBA, gl.FLOAT, w, h)
      : texture(gl, gl.RGBA8, gl.RGBA, gl.UNSIGNED_BYTE, w, h));
    this.sums = this.sizes.map(level);
    this.means = this.pushPull ? this.sizes.map(level) : [];
    this.sumTargets = this.sums.map((t) => target(gl, t));
    this.meanTargets = this.means.map((t) => target(gl, t));
    this.splat = link(gl, SPLAT_VERTEX, SPLAT_FRAGMENT);
    this.crack = link(gl, FILL_VERTEX, CRACK_FRAGMENT);
    this.push = link(gl, FILL_VERTEX, PUSH_FRAGMENT);
    this.pull = link(gl, FILL_VERTEX, PULL_FRAGMENT);
    this.compose = link(gl, FILL_VERTEX, COMPOSE_FRAGMENT);
    this.empty = gl.createVertexArray();
    this.quad = gl.createVertexArray();
    gl.bindVertexArray(this.quad);
    this.quadBuffer = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, this.quadBuffer);
    gl.bufferData(gl.ARRAY_BUFFER, new Float32Array([-1, -1, 1, -1, -1, 1, 1, 1]), gl.STATIC_DRAW);
    gl.enableVertexAttribArray(0);  // `corner`, bound to location 0 in every program (link)
    gl.vertexAttribPointer(0, 2, gl.FLOAT, false, 0, 0);
    gl.bindVertexArray(null);
  }

  // Rows top..bottom of the points (Float32Array, width x height x 4, row 0 at the top).
  uploadPoints(points, top, bottom) {
    const gl = this.gl;
    gl.bindTexture(gl.TEXTURE_2D, this.points);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 4);
    gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, top, this.width, bottom - top, gl.RGBA, gl.FLOAT,
                     points.subarray(top * this.width * 4, bottom * this.width * 4));
  }

  // Warps into this.output (its row 0 is the image's bottom row, as any render target's).
  render(camera) {
    const gl = this.gl;
    const b = cameraBasis(camera, this.width, this.height);
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.splatTarget);
    gl.viewport(0, 0, this.width, this.height);
    gl.clearColor(0, 0, 0, 0);
    gl.clearDepth(1);
    gl.depthMask(true);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    gl.depthFunc(gl.LESS);
    gl.useProgram(this.splat);
    const u = (name) => gl.getUniformLocation(this.splat, name);
    gl.uniform3fv(u('eye'), b.eye);
    gl.uniform3fv(u('forward'), b.forward);
    gl.uniform3fv(u('rightStep'), b.right);
    gl.uniform3fv(u('downStep'), b.down);
    gl.uniform2f(u('size'), this.width, this.height);
    gl.uniform1f(u('backgroundKey'), BACKGROUND_KEY);
    gl.uniform1i(u('points'), 0);
    gl.uniform1i(u('colours'), 1);
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, this.points);
    gl.activeTexture(gl.TEXTURE1);
    gl.bindTexture(gl.TEXTURE_2D, this.colours);
    gl.bindVertexArray(this.empty);
    gl.drawArrays(gl.POINTS, 0, this.width * this.height);
    gl.disable(gl.DEPTH_TEST);

    const quad = (program, framebuffer, [w, h], textures, uniforms = {}) => {
      gl.bindFramebuffer(gl.FRAMEBUFFER, framebuffer);
      gl.viewport(0, 0, w, h);
      gl.useProgram(program);
      textures.forEach(([name, t], unit) => {
        gl.uniform1i(gl.getUniformLocation(program, name), unit);
        gl.activeTexture(gl.TEXTURE0 + unit);
        gl.bindTexture(gl.TEXTURE_2D, t);
      });
      for (const [name, [kind, ...v]] of Object.entries(uniforms)) gl[kind](gl.getUniformLocation(program, name), ...v);
      gl.bindVertexArray(this.quad);
      gl.drawArrays(gl.TRIANGLE_STRIP, 0, 4);
    };
    const size = [this.width, this.height];
    quad(this.crack, this.sumTargets[0], size, [['splatColour', this.splatColour], ['splatKey', this.splatKey]],
      { size: ['uniform2f', this.width, this.height], minNeighbours: ['uniform1i', MIN_CRACK_NEIGHBOURS] });
    for (let l = 1; l < this.sums.length; l++)
      quad(this.push, this.sumTargets[l], this.sizes[l], [['finer', this.sums[l - 1]]]);
    for (let l = this.pushPull ? this.sums.length - 1 : -1; l >= 0; l--) {
      const top = l === this.sums.length - 1;
      // The top has no parent (and must not read its own target): any other texture.
      quad(this.pull, this.meanTargets[l], this.sizes[l],
        [['sums', this.sums[l]], ['parent', top ? this.sums[l] : this.means[l + 1]]], { top: ['uniform1i', top ? 1 : 0] });
    }
    // Without the pyramid the means are never read (pushPull 0), but the unit must not hold
    // the target: level 0's sums stand in.
    quad(this.compose, this.outputTarget, size,
      [['known', this.sums[0]], ['means', this.pushPull ? this.means[0] : this.sums[0]], ['shown', this.colours]],
      { size: ['uniform2f', this.width, this.height], pushPull: ['uniform1i', this.pushPull ? 1 : 0] });
    gl.bindVertexArray(null);
    gl.activeTexture(gl.TEXTURE0);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  }

  // Frees what the warp holds on the GPU (its float pyramid is tens of MB at 1280x720); the
  // caller's colour texture stays.
  release() {
    const gl = this.gl;
    for (const t of [this.points, this.splatColour, this.splatKey, this.output, ...this.sums,
      ...this.means]) gl.deleteTexture(t);
    for (const f of [this.splatTarget, this.outputTarget, ...this.sumTargets, ...this.meanTargets]) gl.deleteFramebuffer(f);
    for (const p of [this.splat, this.crack, this.push, this.pull, this.compose]) gl.deleteProgram(p);
    for (const v of [this.empty, this.quad]) gl.deleteVertexArray(v);
    gl.deleteBuffer(this.quadBuffer);
  }

  // The last output, RGB8, row 0 at the top (tests).
  read() {
    const gl = this.gl;
    const rgba = new Uint8Array(this.width * this.height * 4);
    gl.bindFramebuffer(gl.FRAMEBUFFER, this.outputTarget);
    gl.readPixels(0, 0, this.width, this.height, gl.RGBA, gl.UNSIGNED_BYTE, rgba);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    const rgb = new Uint8Array(this.width * this.height * 3);
    for (let y = 0; y < this.height; y++)
      for (let x = 0; x < this.width; x++) {
        const i = ((this.height - 1 - y) * this.width + x) * 4, o = (y * this.width + x) * 3;
        rgb[o] = rgba[i]; rgb[o + 1] = rgba[i + 1]; rgb[o + 2] = rgba[i + 2];
      }
    return rgb;
  }
}

// The display: an RGB8 framebuffer that deltas are written into, uploaded to a WebGL2 texture
// (only the rows that changed) and drawn once per animation frame. Decoding never piles up:
// deltas queue and are applied in order, each at most once, before the next draw. With
// geometry, each pixel's world point is kept too, and every draw warps what the framebuffer
// holds to the camera shown now (warp.js).
import { applyGeometry, applyTiles } from './protocol.js';
import { Warp } from './warp.js';

const VERTEX = `#version 300 es
in vec2 corner;
out vec2 uv;
void main() {
  uv = vec2(corner.x * 0.5 + 0.5, 0.5 - corner.y * 0.5);
  gl_Position = vec4(corner, 0.0, 1.0);
}`;

const FRAGMENT = `#version 300 es
precision highp float;
uniform sampler2D image;
uniform bool bottomUp;  // a render target's texture: row 0 is the image's bottom row
in vec2 uv;
out vec4 color;
void main() { color = vec4(texture(image, bottomUp ? vec2(uv.x, 1.0 - uv.y) : uv).rgb, 1.0); }`;

function compile(gl, type, source) {
  const shader = gl.createShader(type);
  gl.shaderSource(shader, source);
  gl.compileShader(shader);
  if (!gl.getShaderParameter(shader, gl.COMPILE_STATUS)) {
    const lines = source.split('\n').map((l, i) => `${i + 1}: ${l}`).join('\n');
    throw new Error(`shader does not compile: ${gl.getShaderInfoLog(shader)}\n${lines}`);
  }
  return shader;
}

export class Display {
  constructor(canvas) {
    this.canvas = canvas;
    const gl = canvas.getContext('webgl2', { antialias: false, preserveDrawingBuffer: true });
    if (!gl) throw new Error('WebGL2 is not available');
    this.gl = gl;
    const program = gl.createProgram();
    gl.attachShader(program, compile(gl, gl.VERTEX_SHADER, VERTEX));
    gl.attachShader(program, compile(gl, gl.FRAGMENT_SHADER, FRAGMENT));
    gl.linkProgram(program);
    if (!gl.getProgramParameter(program, gl.LINK_STATUS)) throw new Error(gl.getProgramInfoLog(program));
    this.program = program;
    const vao = gl.createVertexArray();
    gl.bindVertexArray(vao);
    const quad = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, quad);
    gl.bufferData(gl.ARRAY_BUFFER, new Float32Array([-1, -1, 1, -1, -1, 1, 1, 1]), gl.STATIC_DRAW);
    const corner = gl.getAttribLocation(program, 'corner');
    gl.enableVertexAttribArray(corner);
    gl.vertexAttribPointer(corner, 2, gl.FLOAT, false, 0, 0);
    this.texture = gl.createTexture();
    this.width = 0;
    this.height = 0;
    this.dirty = null;
    this.dirtyPoints = null;
    this.warp = null;
    this.warping = true;  // warp when the stream has geometry
    this.hasGeometry = false;
    this.vao = vao;
  }

  resize(width, height) {
    const gl = this.gl;
    this.width = width;
    this.height = height;
    this.framebuffer = new Uint8Array(width * height * 3);
    this.canvas.width = width;
    this.canvas.height = height;
    gl.bindTexture(gl.TEXTURE_2D, this.texture);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGB8, width, height, 0, gl.RGB, gl.UNSIGNED_BYTE, this.framebuffer);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.LINEAR);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_S, gl.CLAMP_TO_EDGE);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_WRAP_T, gl.CLAMP_TO_EDGE);
    this.dirty = { top: 0, bottom: height };
    this.points = new Float32Array(width * height * 4);
    this.dirtyPoints = null;
    this.hasGeometry = false;
    this.warp?.release();  // a resize: the old size's textures go
    this.warp = new Warp(gl, this.texture, width, height);
  }

  // Writes a decoded delta into the framebuffer; the texture catches up at the next draw.
  apply(delta, rgb) {
    if (delta.width !== this.width || delta.height !== this.height) return false;
    const rows = applyTiles(delta, rgb, this.framebuffer);
    const merge = (a, b) => (a ? { top: Math.min(a.top, b.top), bottom: Math.max(a.bottom, b.bottom) } : b);
    this.dirty = merge(this.dirty, rows);
    if (delta.geometry) {
      this.dirtyPoints = merge(this.dirtyPoints, applyGeometry(delta, this.points));
      this.hasGeometry = true;
    }
    return true;
  }

  // camera: the one shown now ({eye, lookAt, up, fov}), which the warp warps to.
  draw(camera) {
    const gl = this.gl;
    if (!this.width) return;
    gl.bindTexture(gl.TEXTURE_2D, this.texture);
    if (this.dirty && this.dirty.bottom > this.dirty.top) {
      const { top, bottom } = this.dirty;
      gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
      gl.texSubImage2D(gl.TEXTURE_2D, 0, 0, top, this.width, bottom - top, gl.RGB, gl.UNSIGNED_BYTE,
                       this.framebuffer.subarray(top * this.width * 3, bottom * this.width * 3));
    }
    this.dirty = null;
    if (this.dirtyPoints && this.dirtyPoints.bottom > this.dirtyPoints.top)
      this.warp.uploadPoints(this.points, this.dirtyPoints.top, this.dirtyPoints.bottom);
    this.dirtyPoints = null;
    const warped = this.warping && this.hasGeometry && camera;
    if (warped) this.warp.render(camera);
    gl.viewport(0, 0, this.canvas.width, this.canvas.height);
    gl.useProgram(this.program);
    gl.bindVertexArray(this.vao);
    gl.activeTexture(gl.TEXTURE0);
    gl.bindTexture(gl.TEXTURE_2D, warped ? this.warp.output : this.texture);
    gl.uniform1i(gl.getUniformLocation(this.program, 'bottomUp'), warped ? 1 : 0);
    gl.drawArrays(gl.TRIANGLE_STRIP, 0, 4);
  }
}

// The browser's JPEG decoder, for protocol.decodePayload.
export async function decodeJpegInBrowser(bytes) {
  const bitmap = await createImageBitmap(new Blob([bytes], { type: 'image/jpeg' }));
  const canvas = new OffscreenCanvas(bitmap.width, bitmap.height);
  const context = canvas.getContext('2d');
  context.drawImage(bitmap, 0, 0);
  const image = context.getImageData(0, 0, bitmap.width, bitmap.height);
  bitmap.close();
  return { width: image.width, height: image.height, data: image.data };
}

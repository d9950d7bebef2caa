// Runs the page's WebGL2 warp (js/warp.js, as the server serves it) on given inputs:
//   node warp_in_page.mjs URL INPUT.json OUTPUT.json
// INPUT: {width, height, colour (base64 RGB8, row 0 at the top), points (base64 float32 x 4),
// cameras: [{eye, lookAt, up, fov}]}. OUTPUT: {outputs: [base64 RGB8 per camera], pushPull (the
// page could render step 3's float pyramid), problems}.
import { readFileSync, writeFileSync } from 'node:fs';
import { launchChromium } from './chromium.mjs';

const [url, inputFile, outputFile] = process.argv.slice(2);
const input = JSON.parse(readFileSync(inputFile, 'utf8'));
const browser = await launchChromium();
try {
  const page = await browser.newPage();
  const problems = [];
  page.on('pageerror', (e) => problems.push(e.message));
  await page.goto(url);
  const { outputs, pushPull } = await page.evaluate(async ({ width, height, colour, points, cameras }) => {
    const { Warp } = await import('/js/warp.js');
    const bytes = (b64) => Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
    const canvas = document.createElement('canvas');
    const gl = canvas.getContext('webgl2');
    const colours = gl.createTexture();
    gl.bindTexture(gl.TEXTURE_2D, colours);
    gl.pixelStorei(gl.UNPACK_ALIGNMENT, 1);
    gl.texImage2D(gl.TEXTURE_2D, 0, gl.RGB8, width, height, 0, gl.RGB, gl.UNSIGNED_BYTE, bytes(colour));
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MIN_FILTER, gl.NEAREST);
    gl.texParameteri(gl.TEXTURE_2D, gl.TEXTURE_MAG_FILTER, gl.NEAREST);
    const warp = new Warp(gl, colours, width, height);
    warp.uploadPoints(new Float32Array(bytes(points).buffer), 0, height);
    const outputs = cameras.map((camera) => {
      warp.render(camera);
      const rgb = warp.read();
      let s = '';
      for (let i = 0; i < rgb.length; i += 8192) s += String.fromCharCode(...rgb.subarray(i, i + 8192));
      return btoa(s);
    });
    const pushPull = warp.pushPull;
    warp.release();  // as the page does on a resize
    const error = gl.getError();
    if (error !== gl.NO_ERROR) throw new Error(`WebGL error ${error}`);
    return { outputs, pushPull };
  }, input);
  writeFileSync(outputFile, JSON.stringify({ outputs, pushPull, problems }));
} finally {
  await browser.close();
}

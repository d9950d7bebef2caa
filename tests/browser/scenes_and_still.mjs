// Scenes by name and the server's stills in the page:  node scenes_and_still.mjs URL OUT_DIR
// Picks "knot" in the scene menu and waits for its hello; moves the camera, then H (back to the
// knot's own camera); then "render still" at 4 spp (the download lands in OUT_DIR/still.png).
// Then picks "iso", moves its isovalue slider to 0.3 and renders a 1 spp still (OUT_DIR/iso.png);
// then presses N twice at once (two scenes on).
// Prints {pickerHidden, scenes, after, homeCamera, sceneCamera, suggested, status, still, iso, byN, problems}.
import { launchChromium, openStreamingPage } from './chromium.mjs';

const [url, outDir] = process.argv.slice(2);
const browser = await launchChromium();
try {
  const { page, problems } = await openStreamingPage(browser, url);
  const pickerHidden = await page.evaluate(() => document.getElementById('scene-label').hidden);
  const scenes = await page.evaluate(() => [...document.getElementById('scene').options].map((o) => o.value));
  await page.selectOption('#scene', 'knot');
  await page.waitForFunction(() => window.frameless.scene === 'knot', null, { timeout: 30000 });
  const after = await page.evaluate(() => ({ scene: window.frameless.scene, selected: document.getElementById('scene').value }));
  // Drag, then H: the knot's own camera, not the default scene's.
  const box = await page.locator('#view').boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 + 80, box.y + box.height / 2 + 30, { steps: 5 });
  await page.mouse.up();
  await page.keyboard.press('h');
  await page.waitForFunction(() => {
    const c = window.frameless.camera, s = window.frameless.hello.sceneCamera;
    return c && s && c.eye.every((v, i) => Math.abs(v - s.eye[i]) < 1e-9);
  }, null, { timeout: 10000 });
  const homeCamera = await page.evaluate(() => window.frameless.camera);
  const sceneCamera = await page.evaluate(() => window.frameless.hello.sceneCamera);
  await page.selectOption('#still-samples', '4');
  const [download] = await Promise.all([page.waitForEvent('download', { timeout: 60000 }), page.click('#render-still')]);
  await download.saveAs(`${outDir}/still.png`);
  const status = await page.evaluate(() => document.getElementById('still-status').textContent);
  const still = await page.evaluate(() => window.frameless.still);
  // A volume's scene: one isovalue slider over its values; moving it moves the surface.
  await page.selectOption('#scene', 'iso');
  await page.waitForFunction(() => window.frameless.scene === 'iso' && !document.getElementById('isovalues').hidden,
                             null, { timeout: 30000 });
  const slider = await page.evaluate(() => {
    const s = document.getElementById('isovalue-0');
    return { min: Number(s.min), max: Number(s.max), value: Number(s.value), count: document.querySelectorAll('#isovalues input').length };
  });
  // The move waits for the next frame to be sent; an echo of an older settings message (here the
  // encoding menu's, answered with the old isovalue) lands meanwhile, and must not move it back.
  const echoes = await page.evaluate(() => {
    window.heldFrames = [];
    window.realRequestAnimationFrame = window.requestAnimationFrame;
    window.requestAnimationFrame = (f) => window.heldFrames.push(f);
    const s = document.getElementById('isovalue-0');
    s.value = 0.3;
    s.dispatchEvent(new Event('input'));
    document.getElementById('encoding').dispatchEvent(new Event('change'));
    return window.frameless.settingsEchoes;
  });
  await page.waitForFunction((n) => window.frameless.settingsEchoes > n, echoes, { timeout: 30000 });
  const staleEcho = await page.evaluate(() => window.frameless.isovalues[0]);
  const released = await page.evaluate(() => {
    window.requestAnimationFrame = window.realRequestAnimationFrame;
    for (const f of window.heldFrames) f(performance.now());
    return window.frameless.settingsEchoes;
  });
  const sent = await page.evaluate(() => Number(document.getElementById('isovalue-0').value));
  // The server's settings echo says what the session took; a still asked for after shows it.
  await page.waitForFunction((n) => window.frameless.settingsEchoes > n, released, { timeout: 30000 });
  const taken = await page.evaluate(() => window.frameless.isovalues[0]);
  await page.selectOption('#still-samples', '1');
  await page.waitForFunction(() => !document.getElementById('render-still').disabled, null, { timeout: 60000 });
  const [isoDownload] = await Promise.all([page.waitForEvent('download', { timeout: 60000 }), page.click('#render-still')]);
  await isoDownload.saveAs(`${outDir}/iso.png`);
  const isoStill = await page.evaluate(() => window.frameless.still);
  // N twice, the second before the first's View is built: two scenes on, the picker showing it.
  await page.focus('#view');
  await page.keyboard.press('n');
  const pickedByN = await page.evaluate(() => document.getElementById('scene').value);
  await page.keyboard.press('n');
  const twoOn = scenes[(scenes.indexOf('iso') + 2) % scenes.length];
  await page.waitForFunction((name) => window.frameless.scene === name, twoOn, { timeout: 30000 });
  const byN = { pickedByN, scene: await page.evaluate(() => window.frameless.scene),
                selected: await page.evaluate(() => document.getElementById('scene').value) };
  console.log(JSON.stringify({ pickerHidden, scenes, after, homeCamera, sceneCamera, suggested: download.suggestedFilename(),
                               status, still, iso: { slider, staleEcho, sent, taken, still: isoStill }, byN, problems }));
} finally {
  await browser.close();
}

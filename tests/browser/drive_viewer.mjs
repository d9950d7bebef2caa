// Drives the browser client in Debian's headless Chromium through playwright-core:
//   node drive_viewer.mjs URL OUT_DIR
// waits until the canvas stops changing (converged), saves it as before.png, drags the mouse
// across it, waits for deltas reflecting the new camera, saves after.png, and prints the
// client's state (window.frameless) before and after as one JSON line.
import { launchChromium, openPage } from './chromium.mjs';
import { writeFileSync } from 'node:fs';

const [url, outDir] = process.argv.slice(2);
const browser = await launchChromium();
try {
  const { page, problems } = await openPage(browser, url, { width: 900, height: 700 });
  const canvasPng = async () => Buffer.from((await page.evaluate(() =>
    document.getElementById('view').toDataURL('image/png'))).split(',')[1], 'base64');
  const waitFor = async (predicate, limitMs) => {
    const deadline = Date.now() + limitMs;
    while (Date.now() < deadline) {
      if (await page.evaluate(predicate)) return true;
      await page.waitForTimeout(50);
    }
    return false;
  };
  const streaming = await waitFor(() => window.frameless && window.frameless.deltas > 0, 30000);  // a converged view sends no more
  // Converged: two canvas reads a second apart are identical.
  let previous = null, before = null;
  for (let i = 0; i < 30 && streaming; i++) {
    await page.waitForTimeout(700);
    const png = await canvasPng();
    if (previous && png.equals(previous)) { before = png; break; }
    previous = png;
  }
  const stateBefore = await page.evaluate(() => ({ ...window.frameless, latencies: undefined }));
  if (before) writeFileSync(`${outDir}/before.png`, before);

  const box = await page.locator('#view').boundingBox();
  await page.mouse.move(box.x + box.width / 2, box.y + box.height / 2);
  await page.mouse.down();
  await page.mouse.move(box.x + box.width / 2 + 150, box.y + box.height / 2 + 20, { steps: 15 });
  await page.mouse.up();
  await waitFor(() => window.frameless.cameraSeq > 0 && window.frameless.reflectedSeq >= window.frameless.cameraSeq, 30000);
  await page.waitForTimeout(1000);
  writeFileSync(`${outDir}/after.png`, await canvasPng());
  const stateAfter = await page.evaluate(() => window.frameless);
  // The HUD shows the server's estimate of the link once a stats message measured it.
  await waitFor(() => !Number.isNaN(parseFloat(document.getElementById('hud-link-rate').textContent)), 30000);
  const hud = await page.evaluate(() => Object.fromEntries(['hud-link-rate', 'hud-link-rtt', 'hud-link-flight', 'hud-encoding']
    .map((id) => [id, document.getElementById(id).textContent])));
  console.log(JSON.stringify({ streaming, converged: !!before, before: stateBefore, after: stateAfter, hud, problems }));
} finally {
  await browser.close();
}

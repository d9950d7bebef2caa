// The page's HUD and panel boxes at several window sizes:  node layout.mjs URL
// Prints {sizes: [{width, height, hud, panel}], problems} as one JSON line.
import { launchChromium } from './chromium.mjs';

const [url] = process.argv.slice(2);
const browser = await launchChromium();
try {
  const sizes = [];
  const problems = [];
  for (const [width, height] of [[420, 600], [640, 480], [1280, 720]]) {
    const page = await browser.newPage({ viewport: { width, height } });
    page.on('pageerror', (e) => problems.push(e.message));
    await page.goto(url);
    await page.waitForFunction(() => window.frameless && window.frameless.deltas > 0, null, { timeout: 30000 });
    const box = (id) => page.locator(id).boundingBox();
    sizes.push({ width, height, hud: await box('#hud'), panel: await box('#panel') });
    await page.close();
  }
  console.log(JSON.stringify({ sizes, problems }));
} finally {
  await browser.close();
}

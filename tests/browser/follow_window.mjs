// The page's render size as its window changes:  node follow_window.mjs URL
// Opens at 600x400, then grows the window to 800x400; prints {first, resized, problems}: the
// page's image size (window.frameless.width/height) once each settled.
import { launchChromium, openPage } from './chromium.mjs';

const [url] = process.argv.slice(2);
const browser = await launchChromium();
try {
  const { page, problems } = await openPage(browser, url, { width: 600, height: 400 });
  const size = () => page.evaluate(() => [window.frameless.width, window.frameless.height]);
  const settle = (w, h) => page.waitForFunction(([w, h]) => window.frameless && window.frameless.width === w &&
    window.frameless.height === h && window.frameless.deltas > 0, [w, h], { timeout: 30000 }).catch(() => null);
  await settle(300, 200);
  const first = await size();
  await page.setViewportSize({ width: 800, height: 400 });
  await settle(400, 200);
  const resized = await size();
  console.log(JSON.stringify({ first, resized, problems }));
} finally {
  await browser.close();
}

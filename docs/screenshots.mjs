// The page's screenshots for the README:  node docs/screenshots.mjs URL SERVER_PID OUT_DIR
// The first view (converged), the help overlay, a narrow window, and the page after the server
// (SERVER_PID, sent SIGTERM here) went away.
import { launchChromium } from '../tests/browser/chromium.mjs';

const [url, serverPid, outDir] = process.argv.slice(2);
const browser = await launchChromium();

async function converged(page) {
  await page.waitForFunction(() => window.frameless && window.frameless.deltas > 0, null, { timeout: 30000 });
  for (const deadline = Date.now() + 30000; Date.now() < deadline;) {
    const metrics = await (await page.request.get(new URL('/metrics', url).href)).text();
    const resting = Number((metrics.match(/^frameless_render_threads_resting (\S+)/m) || [])[1]);
    const sent = Number((metrics.match(/^frameless_deltas_sent_total (\S+)/m) || [])[1]);
    const views = Number((metrics.match(/^frameless_views_active (\S+)/m) || [])[1]);
    const got = await page.evaluate(() => window.frameless.deltas);
    if (resting >= 2 && views >= 1 && got >= 1 && got === sent) return;
    await page.waitForTimeout(100);  // the polling interval
  }
}

try {
  const wide = await browser.newPage({ viewport: { width: 800, height: 500 } });
  await wide.goto(url);
  await converged(wide);
  await wide.screenshot({ path: `${outDir}/page.png` });
  await wide.focus('#view');
  await wide.keyboard.press('?');
  await wide.waitForSelector('#help:not([hidden])');
  await wide.screenshot({ path: `${outDir}/page-help.png` });
  await wide.keyboard.press('Escape');
  await wide.close();

  const narrow = await browser.newPage({ viewport: { width: 420, height: 560 } });
  await narrow.goto(url);
  await converged(narrow);
  await narrow.screenshot({ path: `${outDir}/page-narrow.png` });
  process.kill(Number(serverPid), 'SIGTERM');
  await narrow.waitForFunction(() => (document.getElementById('offline').textContent || '').includes('retrying in'), null,
                               { timeout: 30000 });
  await narrow.screenshot({ path: `${outDir}/page-disconnected.png` });
} finally {
  await browser.close();
}

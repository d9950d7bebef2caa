// Opens the browser client and reports its connection state over time, so a test can restart
// the server underneath it:  node reconnect_viewer.mjs URL SECONDS
// Prints one JSON line per 250 ms: {t, connection, deltas, session}.
import { launchChromium } from './chromium.mjs';

const [url, seconds] = process.argv.slice(2);
const browser = await launchChromium();
try {
  const page = await browser.newPage({ viewport: { width: 400, height: 300 } });
  await page.goto(url);
  const start = Date.now();
  while (Date.now() - start < Number(seconds) * 1000) {
    const s = await page.evaluate(() => window.frameless && { connection: window.frameless.connection,
      deltas: window.frameless.deltas, session: window.frameless.session });
    console.log(JSON.stringify({ t: (Date.now() - start) / 1000, ...s }));
    await page.waitForTimeout(250);
  }
} finally {
  await browser.close();
}

// Opens the browser client and reports its connection state as it changes, so a test can
// restart the server underneath it:  node reconnect_viewer.mjs URL MAX_SECONDS
// Prints one JSON line per 100 ms poll: {t, connection, deltas, session, offline (the overlay's
// text, null when hidden), dimmed}; stops at a line on
// stdin (or its end) or after MAX_SECONDS, whichever comes first.
import { launchChromium } from './chromium.mjs';

const [url, seconds] = process.argv.slice(2);
let stop = false;
process.stdin.on('data', () => { stop = true; });
process.stdin.on('end', () => { stop = true; });
const browser = await launchChromium();
try {
  const page = await browser.newPage({ viewport: { width: 400, height: 300 } });
  await page.goto(url);
  const start = Date.now();
  while (!stop && Date.now() - start < Number(seconds) * 1000) {
    const s = await page.evaluate(() => window.frameless && { connection: window.frameless.connection,
      deltas: window.frameless.deltas, session: window.frameless.session,
      offline: document.getElementById('offline').hidden ? null : document.getElementById('offline').textContent,
      dimmed: document.getElementById('view').classList.contains('stale') });
    console.log(JSON.stringify({ t: (Date.now() - start) / 1000, ...s }));
    await page.waitForTimeout(100);  // the polling interval, not a wait for anything
  }
} finally {
  await browser.close();
  process.exit(0);
}

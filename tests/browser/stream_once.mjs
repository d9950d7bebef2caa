// Opens the browser client at URL and waits until deltas stream or the server refuses it:
//   node stream_once.mjs URL [--ignore-https-errors]
// prints {streaming, refused, offline, location, problems} as one JSON line (refused: the page's
// connection state says so; offline: the text the page shows over the picture, null while hidden;
// location: the address bar after load).
// --ignore-https-errors: trust a self-signed certificate (the TLS proxy test).
import { launchChromium } from './chromium.mjs';

const [url, ...flags] = process.argv.slice(2);
const browser = await launchChromium();
try {
  const page = await browser.newPage({ viewport: { width: 400, height: 300 },
                                       ignoreHTTPSErrors: flags.includes('--ignore-https-errors') });
  const problems = [];
  page.on('pageerror', (e) => problems.push(e.message));
  await page.goto(url);
  let streaming = false, refused = false;
  for (const deadline = Date.now() + 30000; Date.now() < deadline && !streaming && !refused;) {
    [streaming, refused] = await page.evaluate(() => [!!window.frameless && window.frameless.deltas > 0,
                                                      !!window.frameless && window.frameless.connection === 'refused']);
    if (!streaming && !refused) await page.waitForTimeout(50);
  }
  const offline = await page.evaluate(() => { const o = document.getElementById('offline'); return o.hidden ? null : o.textContent; });
  const location = await page.evaluate(() => window.location.href);
  console.log(JSON.stringify({ streaming, refused, offline, location, problems }));
} finally {
  await browser.close();
}

// Opens the browser client at URL and waits until deltas stream:
//   node stream_once.mjs URL [--ignore-https-errors]
// prints {streaming, location, problems} as one JSON line (location: the address bar after load).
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
  let streaming = false;
  for (const deadline = Date.now() + 30000; Date.now() < deadline && !streaming;) {
    streaming = await page.evaluate(() => !!window.frameless && window.frameless.deltas > 0);
    if (!streaming) await page.waitForTimeout(50);
  }
  const location = await page.evaluate(() => window.location.href);
  console.log(JSON.stringify({ streaming, location, problems }));
} finally {
  await browser.close();
}

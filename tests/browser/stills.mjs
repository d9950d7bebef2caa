// The page's stills:  node stills.mjs URL OUT_DIR
// Clicks "save PNG" (the download lands in OUT_DIR/saved.png) and "copy camera"; prints
// {suggested, copied, canvas: [w, h], problems}.
import { launchChromium, openStreamingPage } from './chromium.mjs';

const [url, outDir] = process.argv.slice(2);
const browser = await launchChromium();
try {
  const { page, problems } = await openStreamingPage(browser, url);
  // Converged and all of it shown: the server's threads rest and the page has every delta sent.
  for (const deadline = Date.now() + 30000; Date.now() < deadline;) {
    const metrics = await (await page.request.get(new URL('/metrics', url).href)).text();
    const value = (name) => Number((metrics.match(new RegExp(`^${name} (\\S+)`, 'm')) || [])[1]);
    const deltas = await page.evaluate(() => window.frameless.deltas);
    if (value('frameless_render_threads_resting') >= 2 && deltas === value('frameless_deltas_sent_total')) break;
    await page.waitForTimeout(50);  // the polling interval
  }
  const [download] = await Promise.all([page.waitForEvent('download', { timeout: 30000 }), page.click('#save-png')]);
  await download.saveAs(`${outDir}/saved.png`);
  await page.click('#copy-camera');
  await page.waitForFunction(() => window.frameless.copiedCamera, null, { timeout: 10000 });
  const copied = await page.evaluate(() => window.frameless.copiedCamera);
  const canvas = await page.evaluate(() => [document.getElementById('view').width, document.getElementById('view').height]);
  console.log(JSON.stringify({ suggested: download.suggestedFilename(), copied, canvas, problems }));
} finally {
  await browser.close();
}

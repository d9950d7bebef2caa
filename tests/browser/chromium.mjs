// Debian's chromium under playwright-core, headless with SwiftShader WebGL2 (DESIGN.md's flags):
// the one launch both browser drivers use.
import { chromium } from 'playwright-core';

export function launchChromium() {
  return chromium.launch({
    executablePath: '/usr/bin/chromium',
    args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--disable-background-networking',
           '--disable-component-update', '--no-first-run'],
  });
}

// A page at `url` in a context of its own (downloads accepted), with its errors collected in
// `problems`.
export async function openPage(browser, url, viewport = { width: 900, height: 600 }) {
  const context = await browser.newContext({ acceptDownloads: true, viewport });
  const page = await context.newPage();
  const problems = [];
  page.on('pageerror', (e) => problems.push(e.message));
  await page.goto(url);
  return { page, problems };
}

// The same, once the client has drawn a delta and has a camera.
export async function openStreamingPage(browser, url, viewport = { width: 900, height: 600 }) {
  const opened = await openPage(browser, url, viewport);
  await opened.page.waitForFunction(() => window.frameless && window.frameless.deltas > 0 && window.frameless.camera,
                                    null, { timeout: 30000 });
  return opened;
}

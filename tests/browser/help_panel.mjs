// The page's help overlay and panel by keys:  node help_panel.mjs URL
// Prints {steps: {name: {help, panel}}, helpText, problems}: whether each is shown after each key.
import { launchChromium, openPage } from './chromium.mjs';

const [url] = process.argv.slice(2);
const browser = await launchChromium();
try {
  const { page, problems } = await openPage(browser, url);
  await page.waitForFunction(() => window.frameless && window.frameless.deltas > 0, null, { timeout: 30000 });
  const shown = () => page.evaluate(() => ({ help: !document.getElementById('help').hidden,
                                             panel: !document.getElementById('panel').hidden }));
  const steps = { start: await shown() };
  await page.locator('#view').click();
  for (const [name, key] of [['question', '?'], ['escape', 'Escape'], ['p', 'p'], ['pAgain', 'p']]) {
    await page.keyboard.press(key);
    steps[name] = await shown();
  }
  await page.locator('#help-button').click();
  steps.helpButton = await shown();
  const helpText = await page.locator('#help').innerText();
  console.log(JSON.stringify({ steps, helpText, problems }));
} finally {
  await browser.close();
}

// Steers the browser client with the mouse and keys and reports its camera after each step:
//   node steer_viewer.mjs URL
// Steps: a small drag down, a huge drag up (towards the floor), H (home), F (fit the scene).
// Prints {hello, steps: {name: camera}, sentAfterStop, problems} as one JSON line.
import { launchChromium, openStreamingPage } from './chromium.mjs';

const [url] = process.argv.slice(2);
const browser = await launchChromium();
try {
  const { page, problems } = await openStreamingPage(browser, url, { width: 900, height: 700 });
  const camera = () => page.evaluate(() => JSON.parse(JSON.stringify(window.frameless.camera)));
  const box = await page.locator('#view').boundingBox();
  const cx = box.x + box.width / 2, cy = box.y + box.height / 2;
  const drag = async (dx, dy) => {
    await page.mouse.move(cx, cy);
    await page.mouse.down();
    await page.mouse.move(cx + dx, cy + dy, { steps: 10 });
    await page.mouse.up();
  };
  // Each step waits until the page's camera changed (it changes within a frame of the input).
  const step = async (action) => {
    const before = JSON.stringify(await camera());
    await action();
    await page.waitForFunction((b) => JSON.stringify(window.frameless.camera) !== b, before, { timeout: 10000 });
    return camera();
  };
  const steps = { start: await camera() };
  steps.dragDown = await step(() => drag(0, 60));
  steps.dragUpFar = await step(() => drag(0, -box.height * 3));
  steps.home = await step(() => page.keyboard.press('h'));
  steps.fit = await step(() => page.keyboard.press('f'));
  // With warping and prediction on (the defaults), once the motion stopped the camera last sent
  // is the one shown, not a prediction past it.
  await page.waitForFunction(() => JSON.stringify(window.frameless.sentCamera) === JSON.stringify(window.frameless.camera),
                             null, { timeout: 10000 });
  const sentAfterStop = await page.evaluate(() => window.frameless.sentCamera);
  const hello = await page.evaluate(() => window.frameless.hello);
  console.log(JSON.stringify({ hello, steps, sentAfterStop, problems }));
} finally {
  await browser.close();
}

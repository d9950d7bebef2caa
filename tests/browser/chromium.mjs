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

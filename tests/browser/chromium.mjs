// Headless Debian Chromium through playwright-core, offline (DEVELOPERS.md): shared by the browser
// test and the page benchmark so that both run the browser the same way.
import { chromium } from 'playwright-core';

export const launchChromium = () => chromium.launch({
  executablePath: '/usr/bin/chromium',
  // WebGPU with Chromium's software adapter (SwiftShader), so that the MPC's WebGPU planner is tested.
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--enable-unsafe-webgpu', '--no-first-run', '--disable-background-networking',
    '--disable-component-update', '--disable-sync', '--disable-quic'],
});

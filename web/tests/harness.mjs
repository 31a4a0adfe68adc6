// What the browser tests share beside the server (server.mjs): Debian's Chromium driven by
// playwright-core with a fake microphone playing a WAV, and helpers to look at the page.
import { existsSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { chromium } from 'playwright-core';
import { serverMissing } from './server.mjs';

export { SHOTS, addKey, makeTake, startServer } from './server.mjs';
export const CHROMIUM = process.env.QPGESTURE_CHROMIUM ?? '/usr/bin/chromium';

/** Why the browser tests cannot run here, or null. */
export function missing() {
  if (!existsSync(CHROMIUM)) return `no ${CHROMIUM}: apt-get install chromium (scripts/test.sh does)`;
  return serverMissing();
}

/** Chromium, headless, a fresh profile, the fake microphone playing `audioFile`. */
export async function launch(audioFile) {
  const profile = mkdtempSync(join(tmpdir(), 'qpgesture-chromium-'));
  const context = await chromium.launchPersistentContext(profile, {
    executablePath: CHROMIUM,
    headless: true,
    viewport: { width: 1440, height: 900 },
    deviceScaleFactor: 1,
    acceptDownloads: true,
    args: [
      '--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync',
      '--use-fake-ui-for-media-stream', '--use-fake-device-for-media-stream',
      `--use-file-for-fake-audio-capture=${audioFile}`,
      // WebGL on the CPU (SwiftShader), as there is no GPU.
      '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
      '--autoplay-policy=no-user-gesture-required',
    ],
  });
  return {
    context,
    async close() {
      await context.close();
      rmSync(profile, { recursive: true, force: true });
    },
  };
}

/** A page with its console errors and uncaught exceptions collected. */
export async function openPage(context, url) {
  const page = context.pages()[0] ?? (await context.newPage());
  const problems = [];
  page.on('console', (m) => {
    if (m.type() === 'error') problems.push(`console: ${m.text()}`);
  });
  page.on('pageerror', (e) => problems.push(`exception: ${e.message}`));
  await page.goto(url);
  await page.waitForFunction(() => window.qpgesture?.state.character, null, { timeout: 30000 });
  return { page, problems };
}

/** How far the hands travelled: samples `window.qpgesture.hands()` every 100 ms for `ms`. */
export async function handTravel(page, ms = 2000) {
  const samples = [];
  for (let t = 0; t < ms; t += 100) {
    samples.push(await page.evaluate(() => window.qpgesture.hands()));
    await page.waitForTimeout(100);
  }
  const travel = {};
  for (const name of Object.keys(samples[0])) {
    const ps = samples.map((s) => s[name]).filter(Boolean);
    let max = 0;
    for (const p of ps) for (const q of ps) max = Math.max(max, Math.hypot(p[0] - q[0], p[1] - q[1], p[2] - q[2]));
    travel[name] = max;
  }
  return travel;
}

/** Drops files onto an element as a person would (a real drop event with a DataTransfer). */
export async function dropFiles(page, selector, files) {
  const payload = files.map(({ name, bytes, type }) => ({ name, type, data: Buffer.from(bytes).toString('base64') }));
  await page.evaluate(({ selector, payload }) => {
    const transfer = new DataTransfer();
    for (const f of payload) {
      const bin = Uint8Array.from(atob(f.data), (c) => c.charCodeAt(0));
      transfer.items.add(new File([bin], f.name, { type: f.type }));
    }
    const target = document.querySelector(selector);
    target.dispatchEvent(new DragEvent('dragover', { dataTransfer: transfer, bubbles: true, cancelable: true }));
    target.dispatchEvent(new DragEvent('drop', { dataTransfer: transfer, bubbles: true, cancelable: true }));
  }, { selector, payload });
}

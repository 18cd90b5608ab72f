// Shared by the browser tests: a `dancecraft serve` child on a free port, headless Chromium
// (Debian's, WebGL2 through SwiftShader), and measurements taken in the page.
import { spawn } from 'node:child_process';
import { existsSync } from 'node:fs';
import { chromium } from 'playwright-core';

export const browserPath = ['/usr/bin/chromium', '/usr/bin/chromium-browser'].find(existsSync);

export class Harness {
  constructor(name) { this.name = name; this.server = null; this.browser = null; }
  fail(why) {
    console.error(`${this.name}: FAIL: ${why}`);
    this.close();
    process.exit(1);
  }
  close() { this.server?.kill('SIGTERM'); this.browser?.close().catch(() => {}); }

  // Starts `binary serve --port 0 ...args` and resolves with the port it printed.
  async serve(binary, args) {
    this.server = spawn(binary, ['serve', '--port', '0', '--seconds', '170', ...args], { stdio: ['ignore', 'inherit', 'pipe'] });
    return new Promise((ok) => {
      let text = '';
      this.server.stderr.on('data', (d) => {
        process.stderr.write(d);
        text += d;
        const m = text.match(/http:\/\/[^:]+:(\d+)\//);
        if (m) ok(Number(m[1]));
      });
      this.server.on('exit', (code) => this.fail(`server exited with ${code}`));
    });
  }

  async page(port, extraArgs = []) {
    if (!browserPath) this.fail('no chromium (scripts/setup.sh installs it)');
    this.browser = await chromium.launch({ executablePath: browserPath,
      args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist',
        '--autoplay-policy=no-user-gesture-required', ...extraArgs] });
    const page = await this.browser.newPage({ viewport: { width: 720, height: 1080 }, acceptDownloads: true });
    this.errors = [];
    page.on('pageerror', (e) => this.errors.push(e.message));
    page.on('console', (m) => { if (m.type() === 'error') this.errors.push(m.text()); });
    await page.goto(`http://127.0.0.1:${port}/`);
    await page.waitForFunction(() => window.dancecraft?.avatar && window.dancecraft.received > 30, null, { timeout: 60_000 })
      .catch(() => this.fail(`no avatar or frames: ${this.errors.join(' | ')}`));
    return page;
  }

  // How far a bone's rotation wanders over `ms` (max quaternion distance from the first sample).
  static async motion(page, bone, ms = 1000) {
    const samples = [];
    for (let t = 0; t < ms; t += 100) {
      samples.push(await page.evaluate((b) => window.dancecraft.bone(b), bone));
      await page.waitForTimeout(100);
    }
    return Math.max(...samples.map((q) => Math.hypot(...q.map((x, k) => x - samples[0][k]))));
  }

  // Distinct colours in a downscaled copy of the canvas: a blank or black frame has few.
  static colours(page) {
    return page.evaluate(() => {
      const g = document.createElement('canvas');
      g.width = 64; g.height = 96;
      const x = g.getContext('2d');
      x.drawImage(document.getElementById('stage'), 0, 0, 64, 96);
      const d = x.getImageData(0, 0, 64, 96).data;
      const seen = new Set();
      for (let i = 0; i < d.length; i += 4) seen.add((d[i] >> 4) << 8 | (d[i + 1] >> 4) << 4 | (d[i + 2] >> 4));
      return seen.size;
    });
  }
}

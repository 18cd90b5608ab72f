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

  // Starts `binary serve --port 0 ...args` (for `seconds` at most) and resolves with the port
  // it printed.
  async serve(binary, args, seconds = 170) {
    this.server = spawn(binary, ['serve', '--port', '0', '--seconds', String(seconds), ...args], { stdio: ['ignore', 'inherit', 'pipe'] });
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

  // `options`: the viewport ({ width, height }, 720x1080 by default) and its deviceScaleFactor.
  async page(port, extraArgs = [], query = '', options = {}) {
    if (!browserPath) this.fail('no chromium (scripts/setup.sh installs it)');
    this.browser = await chromium.launch({ executablePath: browserPath,
      args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist',
        '--autoplay-policy=no-user-gesture-required', ...extraArgs] });
    const page = await this.browser.newPage({ viewport: options.viewport ?? { width: 720, height: 1080 },
      deviceScaleFactor: options.deviceScaleFactor, acceptDownloads: true });
    this.errors = [];
    this.warnings = [];
    page.on('pageerror', (e) => this.errors.push(e.message));
    page.on('console', (m) => {
      if (m.type() === 'error') this.errors.push(m.text());
      if (m.type() === 'warning') this.warnings.push(m.text());
    });
    await page.goto(`http://127.0.0.1:${port}/${query}`);
    await page.waitForFunction(() => window.dancecraft?.avatar && window.dancecraft.received > 30, null, { timeout: 60_000 })
      .catch(() => this.fail(`no avatar or frames: ${this.errors.join(' | ')}`));
    this.loadWarnings = this.warnings.slice();  // the console's warnings while the page loaded
    return page;
  }

  // `binary serve --audio SONG [--library FILE]` and the page, once its dancer dances; with
  // `frames`, also once that many frames are recorded, the newest of them kept in the page as
  // window.benchFrames (the same frames for every avatar a benchmark replays them on).
  async dancing(binary, song, library, frames = 0) {
    const port = await this.serve(binary, ['--audio', song, ...(library ? ['--library', library] : [])], 600);
    const page = await this.page(port);
    await page.waitForFunction(() => document.body.dataset.activity === 'dance', null, { timeout: 40_000 })
      .catch(() => this.fail('the dancer never danced'));
    if (frames > 0) {
      await page.waitForFunction((n) => window.dancecraft.recorder.frames.length >= n, frames, { timeout: 60_000 })
        .catch(() => this.fail(`fewer than ${frames} frames recorded`));
      await page.evaluate((n) => { window.benchFrames = window.dancecraft.recorder.frames.slice(-n); }, frames);
    }
    return { page, port };
  }

  // Chooses `avatar` ({ name, url } from /api/avatars) in the page's list as a visitor would
  // (set in the page, so a hidden list works too); resolves true once the page shows it.
  static async choose(page, avatar) {
    await page.evaluate((url) => { const s = document.getElementById('avatar-list'); s.value = url; s.dispatchEvent(new Event('change')); }, avatar.url);
    return page.waitForFunction((n) => document.body.dataset.avatar === n, avatar.name, { timeout: 60_000 }).then(() => true, () => false);
  }

  // How much the body moves: the mean, over the main limb and spine bones the avatar has, of
  // the rotation path length per second (quaternion distance summed over 100 ms steps).
  // `only`: count only the 100 ms steps that begin and end with the page showing that
  // activity (e.g. 'idle': the idle material itself, not a transition between two idles).
  // `trim`: drop that many of the largest steps first. Live, a seam between a transition and
  // a segment can show as one step of 2-5 rad/s per bone (seen with headless Chromium on two
  // loaded cores); a few such steps would outweigh seconds of idle.
  static async motion(page, ms = 2000, only = null, trim = 0) {
    const bones = ['upperarm_l', 'upperarm_r', 'lowerarm_l', 'lowerarm_r', 'thigh_l', 'thigh_r', 'calf_l', 'calf_r',
      'spine_01', 'spine_02', 'neck_01', 'head'];
    // The page's own clock with each sample: under a loaded machine a 100 ms wait can take
    // 200 ms or more, and dividing by the nominal 100 ms read such steps as twice the motion.
    const take = () => page.evaluate((names) => ({ bones: names.map((n) => window.dancecraft.bone(n)),
      activity: document.body.dataset.activity, t: performance.now() }), bones);
    let prev = await take();
    const rates = [];  // per counted step: mean over the present bones of the angle moved, per second
    for (let t = 0; t < ms; t += 100) {
      await page.waitForTimeout(100);
      const now = await take();
      const dt = (now.t - prev.t) / 1000;
      if (dt > 0 && (!only || (now.activity === only && prev.activity === only))) {
        let sum = 0, n = 0;
        now.bones.forEach((q, i) => {
          if (q && prev.bones[i]) { sum += Math.hypot(...q.map((x, k) => x - prev.bones[i][k])); ++n; }
        });
        rates.push(n > 0 ? sum / n / dt : 0);
      }
      prev = now;
    }
    rates.sort((a, b) => a - b);
    const kept = rates.slice(0, Math.max(0, rates.length - trim));
    if (kept.length < 5) return NaN;  // too few steps showed `only`: nothing was measured, and NaN fails every check
    return kept.reduce((a, b) => a + b, 0) / kept.length;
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

// A gathering's edge dies, then its conductor dies and comes back, seen by one viewer:
// nats-server, a conductor dancing to a looped song (`serve --nats`), two edges (`serve --edge
// --nats`), and the page on the first edge. The avatar must dance. When its edge is killed the
// page must move to the other edge (which it learnt of from /api/edges) with at most 1 s
// without frames and no frame missed. When the conductor is killed it must go to idle within
// 2 s and keep moving (never frozen); when a new conductor starts, it must dance again.
// Usage: node browser-test/gathering.mjs DANCECRAFT_BINARY NATS_SERVER SONG [--library FILE]
import { spawn } from 'node:child_process';
import { Harness } from './harness.mjs';

const [binary, natsServer, song, ...rest] = process.argv.slice(2);
if (!binary || !natsServer || !song) {
  console.error('usage: gathering.mjs DANCECRAFT_BINARY NATS_SERVER SONG [--library FILE]');
  process.exit(2);
}
const h = new Harness('gathering');
const children = [];
const cleanup = () => children.forEach((c) => c.kill('SIGKILL'));
const fail = (why) => { cleanup(); h.fail(why); };
setTimeout(() => fail('timed out after 170 s'), 170_000).unref();

// `dancecraft serve ...args`, resolved with its process and the port it printed.
function serve(args) {
  const proc = spawn(binary, ['serve', '--port', '0', '--seconds', '170', ...args], { stdio: ['ignore', 'ignore', 'pipe'] });
  children.push(proc);
  return new Promise((ok) => {
    let text = '';
    proc.stderr.on('data', (d) => {
      text += d;
      const m = text.match(/http:\/\/[^:]+:(\d+)\//);
      if (m) ok({ proc, port: Number(m[1]) });
    });
    proc.on('exit', (code, signal) => { if (signal !== 'SIGKILL') fail(`a server exited with ${code}: ${text.slice(-400)}`); });
  });
}

const natsPort = 30000 + (process.pid % 20000);
const url = `nats://127.0.0.1:${natsPort}`;
children.push(spawn(natsServer, ['-a', '127.0.0.1', '-p', String(natsPort)], { stdio: 'ignore' }));
await new Promise((r) => setTimeout(r, 500));
const conductorArgs = ['--audio', song, '--nats', url, ...rest];
let conductor = await serve(conductorArgs);
const edge = await serve(['--edge', '--nats', url]);
const spare = await serve(['--edge', '--nats', url]);
const page = await h.page(edge.port);
await page.waitForFunction(() => document.body.dataset.activity === 'dance', null, { timeout: 40_000 })
  .catch(() => fail('the viewer on the edge never saw the dance'));

// The edge dies under the page: it goes on from the spare one.
const spareOrigin = `http://127.0.0.1:${spare.port}`;
await page.waitForFunction((o) => window.dancecraft.edges.edges.includes(o), spareOrigin, { timeout: 10_000 })
  .catch(() => fail('the page never learnt of the second edge from /api/edges'));
await page.evaluate(() => { window.dancecraft.link.longestSilence = 0; window.dancecraft.link.gaps = 0; });
const before = await page.evaluate(() => window.dancecraft.received);
edge.proc.kill('SIGKILL');
const edgeKilledAt = Date.now();
await page.waitForFunction(([o, n]) => window.dancecraft.edges.current === o && window.dancecraft.received > n + 30,
  [spareOrigin, before], { timeout: 5_000 })
  .catch(() => fail('the page did not move to the other edge when its edge died'));
const failover = await page.evaluate(() => ({ silence: window.dancecraft.link.longestSilence, gaps: window.dancecraft.link.gaps,
  switches: window.dancecraft.edges.switches, stalled: window.dancecraft.stall.stalled }));
if (failover.silence > 1.0) fail(`${failover.silence.toFixed(2)} s without frames when the edge died (at most 1 s)`);
if (failover.gaps > 0) fail(`${failover.gaps} frames missed moving to the other edge`);
const failoverWall = (Date.now() - edgeKilledAt) / 1000;

conductor.proc.kill('SIGKILL');
const killedAt = Date.now();
await page.waitForFunction(() => window.dancecraft.stall.stalled && document.body.dataset.activity === 'idle', null, { timeout: 5_000 })
  .catch(() => fail('the avatar did not go to idle when the conductor died'));
const toIdle = (Date.now() - killedAt) / 1000;
if (toIdle > 2.0) fail(`idle only ${toIdle.toFixed(1)} s after the conductor died`);
await page.waitForTimeout(1500); // the ease into the idle is over: what moves now is the idle itself
const idleMotion = await Harness.motion(page, 2000);
if (!(idleMotion > 0.0002)) fail(`the avatar froze without a conductor (motion ${idleMotion})`);
conductor = await serve(conductorArgs);
const restartedAt = Date.now();
await page.waitForFunction(() => !window.dancecraft.stall.stalled && document.body.dataset.activity === 'dance', null, { timeout: 60_000 })
  .catch(() => fail('the dance did not resume when a conductor came back'));
const resumed = (Date.now() - restartedAt) / 1000;
const restarts = await page.evaluate(() => window.dancecraft.frames.restarts);
console.log(`gathering: ok — edge killed: on the other edge with ${(failover.silence * 1000).toFixed(0)} ms without frames, ` +
            `${failover.gaps} frames missed (checked ${failoverWall.toFixed(1)} s after the kill); conductor killed: idle after ${toIdle.toFixed(2)} s, still moving (${idleMotion.toFixed(4)} rad/s per bone); ` +
            `new conductor: dancing again ${resumed.toFixed(1)} s after it started (stream restarts followed: ${restarts}); ${h.errors.length} page errors`);
cleanup();
h.close();
process.exit(0);

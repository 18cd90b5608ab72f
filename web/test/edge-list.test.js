// A viewer whose edge dies goes soon to another live edge (one of the least loaded), not back
// to the dead one; the viewers of one edge spread over the others; when every edge failed
// lately it waits and goes round them all.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { EdgeList, edgeOrigin, socketBase } from '../src/edge-list.js';

const A = 'http://10.0.0.1:8081', B = 'http://10.0.0.2:8081', C = 'http://edge-c.example', D = 'http://10.0.0.4:8081';
const list = (...urls) => ({ edges: urls.map((url, i) => ({ url, viewers: i })) });
const first = () => 0; // always the least loaded, no wait

test('origins: http(s) only, and sockets on the same host', () => {
  assert.equal(edgeOrigin('http://10.0.0.1:8081/'), A);
  assert.equal(edgeOrigin('https://edge-c.example/some/path?x=1'), 'https://edge-c.example');
  assert.equal(edgeOrigin('javascript:alert(1)'), null);
  assert.equal(edgeOrigin('ftp://x/'), null);
  assert.equal(edgeOrigin(42), null);
  assert.equal(socketBase(A), 'ws://10.0.0.1:8081');
  assert.equal(socketBase('https://edge-c.example'), 'wss://edge-c.example');
});

test('a dead edge sends its viewer to the next live one, never back to itself', () => {
  const e = new EdgeList(A, first);
  e.update(list(B, A, C)); // B has the fewest viewers
  e.opened();
  assert.deepEqual(e.next(1000), { origin: B, delay: 0 });
  assert.equal(e.switches, 1);
  // B dies too at once: C is next (A failed a moment ago).
  assert.deepEqual(e.next(1100), { origin: C, delay: 0 });
  // C fails as well: every edge failed lately, so wait a second and go round.
  const r = e.next(1200);
  assert.equal(r.delay, 1000);
  assert.ok([A, B, C].includes(r.origin));
  // Long after, A's failure is forgotten: it is tried again.
  const later = new EdgeList(A, first);
  later.update(list(A, B));
  later.next(0); // A fails: B
  assert.equal(later.current, B);
  later.opened();
  assert.deepEqual(later.next(10_000), { origin: A, delay: 0 });
});

test('the viewers of a dead edge spread over the least loaded few, each after a short wait', () => {
  const seen = new Map();
  let seed = 1;
  const random = () => { seed = (seed * 16807) % 2147483647; return (seed - 1) / 2147483646; };
  for (let v = 0; v < 300; ++v) {
    const e = new EdgeList(A, random);
    e.update(list(A, B, C, D)); // A is the one dying; D the most loaded of the others
    const { origin, delay } = e.next(0);
    assert.ok(delay >= 0 && delay < 200);
    seen.set(origin, (seen.get(origin) ?? 0) + 1);
  }
  assert.equal(seen.get(A), undefined);
  for (const o of [B, C, D]) assert.ok(seen.get(o) > 60, `${o}: ${seen.get(o)}`);
});

test('a lone server (a kiosk) is retried every second', () => {
  const e = new EdgeList(A);
  e.update({ edges: [] }); // no edges announced: a kiosk, or NATS not there
  assert.deepEqual(e.next(0), { origin: A, delay: 1000 });
  assert.deepEqual(e.next(1000), { origin: A, delay: 1000 });
  assert.equal(e.switches, 0);
});

test('a malformed edge list changes nothing, and an https page keeps only https edges', () => {
  const e = new EdgeList(A);
  e.update(list(A, B));
  for (const junk of [null, 'x', { edges: 'x' }, { edges: [{ url: 'javascript:1' }, { nope: 1 }] }]) e.update(junk);
  assert.deepEqual(e.edges, [A, B]);
  const s = new EdgeList('https://party.example');
  s.update(list('http://10.0.0.9:8081', 'https://edge-1.example', 'https://party.example'));
  assert.deepEqual(s.edges, ['https://edge-1.example', 'https://party.example']);
});

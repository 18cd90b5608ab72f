// The gathering's edges, for a viewer whose edge dies (issue 8). The page asks its edge for
// /api/edges at load and now and then (live edges, fewest viewers first). When its frame
// socket closes (or does not open in time) it goes to a live edge that has not failed lately:
// one of the least loaded few at random, after a short random wait, so the viewers of a dead
// edge spread over the others instead of landing on one together. When every edge failed
// lately it waits a second between tries and goes round them all, its own origin included.
const FAILED_LATELY_MS = 5000;
const SPREAD = 3;         // pick among this many of the least loaded
const JITTER_MS = 200;    // at most this long before the move

// The origin of an http(s) URL, or null for anything else.
export function edgeOrigin(url, base) {
  try {
    const u = new URL(url, base);
    return u.protocol === 'http:' || u.protocol === 'https:' ? u.origin : null;
  } catch { return null; }
}

// ws(s)://host:port of an edge's origin.
export function socketBase(origin) { return origin.replace(/^http/, 'ws'); }

export class EdgeList {
  // `random`: a source of [0, 1) numbers (tests pass their own).
  constructor(home, random = Math.random) {
    this.home = home;
    this.current = home;
    this.edges = [home];
    this.failed = new Map(); // origin -> when its socket last closed
    this.switches = 0;
    this.random = random;
  }
  // The answer of GET /api/edges; a malformed one changes nothing. Only edges of the page's
  // own scheme: an https page may not open ws:// sockets or fetch from http:// (mixed content).
  update(json) {
    const scheme = this.home.slice(0, this.home.indexOf(':'));
    const urls = Array.isArray(json?.edges)
      ? json.edges.map((e) => edgeOrigin(e?.url)).filter((u) => u && u.startsWith(`${scheme}:`)) : [];
    if (urls.length) this.edges = [...new Set(urls)];
  }
  // The socket to `current` opened: it is good again.
  opened() { this.failed.delete(this.current); }
  // The socket to `current` closed: where to connect next, and after how long (ms).
  next(now = Date.now()) {
    const failedLately = (u) => now - (this.failed.get(u) ?? -Infinity) < FAILED_LATELY_MS;
    this.failed.set(this.current, now);
    const fresh = this.edges.filter((u) => u !== this.current && !failedLately(u));
    const before = this.current;
    let delay = 1000;
    if (fresh.length) {
      this.current = fresh[Math.floor(this.random() * Math.min(SPREAD, fresh.length))];
      delay = Math.floor(this.random() * JITTER_MS);
    } else {
      const all = [...new Set([...this.edges, this.home])];
      this.current = all[(all.indexOf(this.current) + 1) % all.length];
    }
    if (this.current !== before) ++this.switches;
    return { origin: this.current, delay };
  }
}

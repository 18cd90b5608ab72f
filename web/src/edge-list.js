// The gathering's edges, for a viewer whose edge dies (issue 8). The page asks its edge for
// /api/edges now and then (live edges, fewest viewers first). When its frame socket closes it
// goes at once to the first live edge that has not failed lately, so a dead edge costs a
// viewer a reconnect, not a reload; when every edge failed lately it waits a second between
// tries and goes round them all, the page's own origin included.
const FAILED_LATELY_MS = 5000;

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
  constructor(home) {
    this.home = home;
    this.current = home;
    this.edges = [home];
    this.failed = new Map(); // origin -> when its socket last closed
    this.switches = 0;
  }
  // The answer of GET /api/edges; a malformed one changes nothing.
  update(json) {
    const urls = Array.isArray(json?.edges) ? json.edges.map((e) => edgeOrigin(e?.url)).filter(Boolean) : [];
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
    if (fresh.length) {
      this.current = fresh[0];
    } else {
      const all = [...new Set([...this.edges, this.home])];
      this.current = all[(all.indexOf(this.current) + 1) % all.length];
    }
    if (this.current !== before) ++this.switches;
    return { origin: this.current, delay: fresh.length ? 0 : 1000 };
  }
}

// The QR path's pure parts: which texts count as avatar URLs, and how keystrokes become a
// scanned code (a USB scanner's burst) or not (a person typing).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import QRCode from 'qrcode';
import jsQR from 'jsqr';
import { avatarUrlFromCode, ScannerBuffer } from '../src/qr-input.js';

test('http(s) URLs are avatars; junk, other schemes and huge codes are refused with the text', () => {
  assert.equal(avatarUrlFromCode(' https://example.com/me.vrm ').url, 'https://example.com/me.vrm');
  assert.equal(avatarUrlFromCode('http://10.0.0.5:8080/a.glb').url, 'http://10.0.0.5:8080/a.glb');
  assert.match(avatarUrlFromCode('hello world').error, /not an avatar URL: hello world/);
  assert.match(avatarUrlFromCode('javascript:alert(1)').error, /not an http\(s\)/);
  assert.match(avatarUrlFromCode('file:///etc/passwd').error, /not an http\(s\)/);
  assert.match(avatarUrlFromCode('/avatars/relative.vrm', 'http://localhost/').error, /not an http\(s\)/);
  assert.match(avatarUrlFromCode('').error, /0 characters/);
  assert.match(avatarUrlFromCode(`https://x/${'a'.repeat(3000)}`).error, /3010 characters/);
  assert.ok(avatarUrlFromCode('x'.repeat(100)).error.length < 120, 'long junk is shortened in the message');
});

test('a scanner burst ending in Enter is a code; slow typing and short bursts are not', () => {
  const b = new ScannerBuffer();
  const type = (text, t0, gap) => {
    let out = null;
    [...text, 'Enter'].forEach((k, i) => { out = b.key(k, t0 + i * gap) ?? out; });
    return out;
  };
  assert.equal(type('https://example.com/me.vrm', 0, 8), 'https://example.com/me.vrm');
  assert.equal(type('https://example.com/me.vrm', 10_000, 180), null, 'a person at 180 ms per key');
  assert.equal(type('short', 20_000, 5), null, 'under the minimum length');
  // One stall of 120 ms inside a fast burst (a busy page) is still a scan.
  let stalled = null;
  [...'https://example.com/x.vrm', 'Enter'].forEach((k, i) => { stalled = b.key(k, 25_000 + i * 5 + (i >= 4 ? 120 : 0)) ?? stalled; });
  assert.equal(stalled, 'https://example.com/x.vrm');
  // A pause (over 300 ms) starts the burst over: only what follows it is the code.
  let r = null;
  [...'garbage'].forEach((k, i) => b.key(k, 30_000 + i * 5));
  [...'https://a.b/c.glb', 'Enter'].forEach((k, i) => { r = b.key(k, 31_000 + i * 5) ?? r; });
  assert.equal(r, 'https://a.b/c.glb');
  // Modifier keys (Shift for capitals) do not end or pollute the code.
  const keys = ['h', 't', 't', 'p', 's', ':', '/', '/', 'Shift', 'A', '.', 'b', '/', 'x', 'Enter'];
  let code = null;
  keys.forEach((k, i) => { code = b.key(k, 40_000 + i * 5) ?? code; });
  assert.equal(code, 'https://A.b/x');
});

test('jsQR reads back what the qrcode package wrote (the camera path decodes real codes)', () => {
  const url = 'http://127.0.0.1:8080/avatars/vrm-sample-avatar.vrm';
  const qr = QRCode.create(url, { errorCorrectionLevel: 'M' });
  const n = qr.modules.size, scale = 6, margin = 4 * scale, size = n * scale + 2 * margin;
  const rgba = new Uint8ClampedArray(size * size * 4).fill(255);
  for (let y = 0; y < n; ++y)
    for (let x = 0; x < n; ++x)
      if (qr.modules.get(y, x))
        for (let dy = 0; dy < scale; ++dy)
          for (let dx = 0; dx < scale; ++dx) {
            const i = ((margin + y * scale + dy) * size + margin + x * scale + dx) * 4;
            rgba[i] = rgba[i + 1] = rgba[i + 2] = 0;
          }
  assert.equal(jsQR(rgba, size, size)?.data, url);
  assert.equal(jsQR(new Uint8ClampedArray(size * size * 4).fill(255), size, size), null, 'a blank frame has no code');
});

// Avatar choice by QR code: from the camera (jsQR on video frames) or from a USB scanner,
// which types the code's text like a keyboard, far faster than a person, then Enter.
import jsQR from 'jsqr';

// What a code may hold: an http(s) URL of an avatar. Anything else is junk, refused with a
// message that quotes (a bounded part of) it.
export function avatarUrlFromCode(text, base) {
  const t = String(text ?? '').trim();
  const shown = t.length > 60 ? `${t.slice(0, 57)}…` : t;
  if (!t || t.length > 2048) return { error: `QR code is not an avatar URL (${t.length} characters)` };
  let url;
  try { url = new URL(t, base); } catch { return { error: `QR code is not an avatar URL: ${shown}` }; }
  if (!/^https?:$/.test(url.protocol) || !/^https?:\/\//i.test(t))
    return { error: `QR code is not an http(s) avatar URL: ${shown}` };
  return { url: url.href };
}

// Keystrokes to scanned codes: a scanner types a burst of at least `minLength` characters
// ending in Enter at a few ms a key; a person types at 100 ms a key or slower. A burst is
// judged by its mean pace (under `maxMeanGapMs`), not by its slowest gap, because a busy
// page may deliver a scanner's keys with a stall in the middle; a pause over `resetMs`
// starts a new burst. Pure, so the node tests drive it with made-up timings.
export class ScannerBuffer {
  constructor({ maxMeanGapMs = 35, resetMs = 300, minLength = 8 } = {}) {
    this.maxMeanGapMs = maxMeanGapMs;
    this.resetMs = resetMs;
    this.minLength = minLength;
    this.text = '';
    this.first = 0;
    this.last = -Infinity;
  }

  // One key at time `t` ms; returns the scanned text when this key completes a code.
  key(k, t) {
    if (t - this.last > this.resetMs) { this.text = ''; this.first = t; }
    this.last = t;
    if (k === 'Enter') {
      const code = this.text;
      const pace = (t - this.first) / Math.max(1, code.length);
      this.text = '';
      this.last = -Infinity;
      return code.length >= this.minLength && pace <= this.maxMeanGapMs ? code : null;
    }
    if (k.length === 1) {
      if (!this.text) this.first = t;
      this.text = (this.text + k).slice(-4096);
    }
    return null;
  }
}

// Listens for scanner bursts on the page (not while an input field has the focus: there the
// keys are the person's).
export function listenForScanner(onCode, options) {
  const buffer = new ScannerBuffer(options);
  addEventListener('keydown', (e) => {
    if (e.target instanceof HTMLInputElement || e.target instanceof HTMLTextAreaElement) return;
    const code = buffer.key(e.key, e.timeStamp);
    if (code) onCode(code);
  });
}

// Scans camera frames (5 a second) until stop() or a code is found.
export class CameraScanner {
  constructor(onCode) {
    this.onCode = onCode;
    this.stream = null;
    this.timer = null;
  }

  async start() {
    this.stream = await navigator.mediaDevices.getUserMedia({ video: { width: 640, height: 480 }, audio: false });
    const video = document.createElement('video');
    video.muted = true;
    video.playsInline = true;
    video.srcObject = this.stream;
    await video.play();
    const canvas = document.createElement('canvas');
    const ctx = canvas.getContext('2d', { willReadFrequently: true });
    this.timer = setInterval(() => {
      if (!video.videoWidth) return;
      canvas.width = video.videoWidth;
      canvas.height = video.videoHeight;
      ctx.drawImage(video, 0, 0);
      const img = ctx.getImageData(0, 0, canvas.width, canvas.height);
      const found = jsQR(img.data, img.width, img.height, { inversionAttempts: 'attemptBoth' });
      if (found?.data) {
        this.stop();
        this.onCode(found.data);
      }
    }, 200);
  }

  stop() {
    clearInterval(this.timer);
    this.timer = null;
    this.stream?.getTracks().forEach((t) => t.stop());
    this.stream = null;
  }

  get running() { return this.timer !== null; }
}

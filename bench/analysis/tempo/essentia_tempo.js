#!/usr/bin/env node
// essentia.js tempo peers for bench_tempo: RhythmExtractor2013 (multifeature) and
// PercivalBpmEstimator on 3 s windows and on the whole signal, in one process per track.
//   node essentia_tempo.js SIGNAL.f32 RATE START:END...
// SIGNAL.f32: raw little-endian float32 mono. Each START:END (samples) names one excerpt to
// analyse on its own. Prints one JSON line per request, in order:
// {"start":S,"end":E,"rhythm":bpm,"percival":bpm,"us_rhythm":cpu_us,"us_percival":cpu_us}.
// essentia.js is looked up on NODE_PATH (bench/analysis/tempo/setup_essentia.sh installs it).
'use strict';
const fs = require('fs');
const { Essentia, EssentiaWASM } = require('essentia.js');

const [file, rateArg, ...ranges] = process.argv.slice(2);
const rate = Number(rateArg);
const buf = fs.readFileSync(file);
const signal = new Float32Array(buf.buffer, buf.byteOffset, Math.floor(buf.length / 4));
const essentia = new Essentia(EssentiaWASM);

function cpuUs(f) {
  const t0 = process.cpuUsage();
  const r = f();
  const d = process.cpuUsage(t0);
  return [r, d.user + d.system];
}

const lines = ranges.length === 1 && ranges[0] === '-' ? fs.readFileSync(0, 'utf8').split(/\s+/).filter(Boolean) : ranges;
for (const r of lines) {
  const [start, end] = r.split(':').map(Number);
  const part = signal.subarray(start, end);
  const out = { start, end };
  try {
    const [r, us] = cpuUs(() => {
      const v = essentia.arrayToVector(part);
      const res = essentia.RhythmExtractor2013(v, 208, 'multifeature', 40);
      v.delete();
      return res.bpm;
    });
    out.rhythm = r;
    out.us_rhythm = us;
  } catch (err) {
    out.rhythm = 0;
    out.error_rhythm = String(err);
  }
  try {
    const [p, us] = cpuUs(() => {
      const v = essentia.arrayToVector(part);
      const res = essentia.PercivalBpmEstimator(v, 1024, 2048, 128, 128, 210, 50, rate);
      v.delete();
      return res.bpm;
    });
    out.percival = p;
    out.us_percival = us;
  } catch (err) {
    out.percival = 0;
    out.error_percival = String(err);
  }
  process.stdout.write(JSON.stringify(out) + '\n');
}

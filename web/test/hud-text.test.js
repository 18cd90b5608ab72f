// The HUD names the routine that plays, ahead of the clip it is cut from; fields the server
// does not send (an older server, a bad reply) leave the line short, never "undefined".
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { dancerLine } from '../src/hud-text.js';

test('a routine is named ahead of its clip', () => {
  const s = { activity: 'dance', clip: 'dance-with-melody/DANCE_T_1', style: 'tango', routine: 'tango-intro' };
  assert.equal(dancerLine(s), 'routine · tango-intro');
});

test('without a routine: style and clip, or the clip alone, or the activity', () => {
  assert.equal(dancerLine({ activity: 'dance', clip: 'g1/A', style: 'robot', routine: '' }), 'robot · g1/A');
  assert.equal(dancerLine({ activity: 'dance', clip: 'g1/A' }), 'g1/A');
  assert.equal(dancerLine({ activity: 'idle', clip: '', style: '' }), 'idle');
});

test('missing or odd fields give no "undefined" or "[object Object]"', () => {
  for (const s of [null, 7, {}, { routine: 3, clip: { x: 1 }, activity: ['dance'] }]) {
    const line = dancerLine(s);
    assert.equal(typeof line, 'string');
    assert.ok(!/undefined|object|null/.test(line), line);
  }
});

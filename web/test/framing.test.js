// The framing keeps every sphere of the dancer inside the picture, on portrait, landscape and
// phone screens, and does not pump the zoom on a beat's arm swing.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { Framer, reachInView, lifeSizeDistance, parseScreenSize, FRAMING } from '../src/framing.js';

const FOV = 30;
// A stick dancer `height` tall at (x, z): arms swinging up to `raise` (0 down, 1 straight up)
// of their length, a foot kicked forward by `kick`.
function dancer(height, x, z, raise, kick = 0) {
  const s = height / 1.7;
  const arm = 0.6 * s, shoulder = 1.42 * s;
  const hand = (side) => ({ joint: side > 0 ? 'leftHand' : 'rightHand', x: x + side * 0.2 * s + side * arm * Math.cos(raise * Math.PI / 2) * 0.5,
    y: shoulder + arm * Math.sin((raise - 0.5) * Math.PI / 2) + 0.1 * s, z });
  return [
    { joint: 'hips', x, y: 0.95 * s, z }, { joint: 'chest', x, y: 1.2 * s, z }, { joint: 'head', x, y: 1.55 * s, z },
    hand(1), hand(-1),
    { joint: 'leftFoot', x: x + 0.1 * s, y: 0.08 * s, z: z + kick * s }, { joint: 'rightFoot', x: x - 0.1 * s, y: 0.08 * s, z },
  ];
}

for (const [name, w, h] of [['9:16 kiosk', 1080, 1920], ['16:9', 1920, 1080], ['phone', 390, 844]])
  for (const height of [0.9, 1.7, 3.1])
    test(`${name}, a ${height} m avatar: raised hands, kicks and travel stay in the picture`, () => {
      const aspect = w / h;
      const f = new Framer(height, 0.13 * height);
      const target = { x: 0, z: 0 };
      let worst = 0;
      for (let t = 0; t < 20; t += 1 / 30) {
        const x = 0.6 * Math.sin(t / 3) * height, z = 0.4 * Math.sin(t / 5) * height;
        target.x += (x - target.x) * 0.05, target.z += (z - target.z) * 0.05;
        const pts = dancer(height, x, z, 0.5 + 0.5 * Math.sin(2 * Math.PI * t), t % 4 < 0.3 ? 0.5 : 0);
        f.update(pts, target, 1 / 30);
        const cam = f.camera(target, FOV, aspect);
        worst = Math.max(worst, reachInView(pts, cam.position, FOV, aspect, height, 0.13 * height));
      }
      assert.ok(worst <= 1, `reaches ${worst.toFixed(3)} of the picture`);
      assert.ok(worst > 0.5, `and fills it (${worst.toFixed(3)})`);
    });

test('an arm swing on every beat does not pump the zoom', () => {
  const f = new Framer(1.7, 0.2);
  const target = { x: 0, z: 0 };
  const distances = [];
  // After the first seconds, in which the room made at the start for raised hands settles to
  // what this dance needs.
  for (let t = 0; t < 20; t += 1 / 30) {
    f.update(dancer(1.7, 0, 0, t % 0.5 < 0.25 ? 1 : 0.2), target, 1 / 30);
    if (t > 10) distances.push(f.camera(target, FOV, 9 / 16).position.z);
  }
  const spread = Math.max(...distances) - Math.min(...distances);
  assert.ok(spread < 0.02 * distances[0], `camera distance varies by ${spread.toFixed(3)} m`);
});

test('the envelope shrinks back slowly once the arms come down', () => {
  const f = new Framer(1.7, 0.2);
  const target = { x: 0, z: 0 };
  f.update(dancer(1.7, 0, 0, 1), target, 1 / 30);
  const high = f.top;
  for (let t = 0; t < 1; t += 1 / 30) f.update(dancer(1.7, 0, 0, 0), target, 1 / 30);
  assert.ok(f.top > high - 0.3 * (high - 1.7), 'not at once');
  for (let t = 0; t < 30; t += 1 / 30) f.update(dancer(1.7, 0, 0, 0), target, 1 / 30);
  assert.ok(f.top < high - 0.1, 'but eventually');
});

test('life size on a 65-inch portrait kiosk', () => {
  const d = lifeSizeDistance(65, 9 / 16, FOV);
  // At that distance the picture spans the 1.44 m of the screen's height: 1 m shows as 1 m.
  const screenHeight = 65 * 0.0254 / Math.hypot(1, 9 / 16);
  assert.ok(Math.abs(2 * d * Math.tan(FOV * Math.PI / 360) - screenHeight) < 1e-9);
  assert.ok(Math.abs(screenHeight - 1.439) < 0.01);
  for (const bad of [0, -3, NaN, Infinity]) assert.equal(lifeSizeDistance(bad, 9 / 16, FOV), null);
  assert.equal(parseScreenSize('65in'), 65);
  assert.ok(Math.abs(parseScreenSize('165cm') - 64.96) < 0.01);
  assert.ok(Math.abs(parseScreenSize('1.65m') - 64.96) < 0.01);
  assert.equal(parseScreenSize('65'), 65);
  for (const bad of ['', 'big', '65 feet', '1e9in', '2in', '<script>', null, '9999in']) assert.equal(parseScreenSize(bad), null, bad);
});

test('points without a finite position are ignored, and one behind the camera is out', () => {
  const f = new Framer(1.7, 0.2);
  const before = f.top;
  f.update([{ joint: 'head', x: NaN, y: 1, z: 0 }], { x: 0, z: 0 }, 0.1);
  assert.equal(f.top, before);
  assert.equal(reachInView([{ joint: 'hips', x: 0, y: 1, z: 10 }], { x: 0, y: 1, z: 3 }, FOV, 1, 1.7), Infinity);
  assert.ok(FRAMING.margin > 0);
});

test('from a camera turned round the dancer the picture still holds it all', () => {
  for (const azimuth of [Math.PI / 2, Math.PI, -2.2]) {
    const f = new Framer(1.7, 0.2);
    const target = { x: 0.3, z: -0.4 };
    let worst = 0;
    for (let t = 0; t < 10; t += 1 / 30) {
      const pts = dancer(1.7, 0.3, -0.4, 0.5 + 0.5 * Math.sin(2 * Math.PI * t)).map((p) => {
        // The stick dancer turned to face the camera.
        const dx = p.x - 0.3, dz = p.z + 0.4;
        return { ...p, x: 0.3 + dx * Math.cos(azimuth) + dz * Math.sin(azimuth), z: -0.4 - dx * Math.sin(azimuth) + dz * Math.cos(azimuth) };
      });
      f.update(pts, target, 1 / 30, azimuth);
      const cam = f.camera(target, FOV, 9 / 16, azimuth);
      worst = Math.max(worst, reachInView(pts, cam.position, FOV, 9 / 16, 1.7, 0.2, azimuth));
    }
    assert.ok(worst <= 1 && worst > 0.5, `azimuth ${azimuth}: reaches ${worst}`);
  }
});

// Body shape, measured in the browser: how deep each avatar's arms go into its own torso while
// it dances (mean over frames and the deepest, in cm), before and after the correction of
// web/src/body-shape.js, on the same frames; and how deep its legs go into each other (or a
// thigh into the torso's skirt), before and after, with how far the leg correction moved the
// planted foot (mean over the frames it corrected, and the most). The page records 10 s of a
// dance to a looped song; then every avatar of the server's list replays those same frames
// through its rig and collider, at its measured torso and at wider variants (the torso widened,
// and the legs thickened as much: a heavier body on the same skeleton). Table, or --json;
// --check (the ctest web.body) fails unless the correction takes out most of the depth
// wherever arms or legs went in, without sliding the planted foot far.
// Usage: node bench/body-shape.mjs DANCECRAFT_BINARY SONG [--library FILE] [--frames 300]
//        [--widen 1,1.3,1.6] [--avatars N | --only NAME,NAME] [--pictures DIR] [--check] [--json]
// --pictures: DIR/body-before.png and body-after.png, godette.vrm (or --picture-avatar NAME) at
// its own size on the frame where its arms went deepest, without and with the correction.
import { Harness } from '../browser-test/harness.mjs';

const args = process.argv.slice(2);
const [binary, song] = args;
const opt = (name, dflt) => { const i = args.indexOf(`--${name}`); return i >= 0 ? args[i + 1] : dflt; };
if (!binary || !song) {
  console.error('usage: body-shape.mjs DANCECRAFT_BINARY SONG [--library FILE] [--frames 300] [--widen 1,1.3,1.6] [--avatars N] [--check] [--json]');
  process.exit(2);
}
const count = Number(opt('frames', 300));
const widths = opt('widen', '1,1.3,1.6').split(',').map(Number);
const limit = Number(opt('avatars', 1000));
const only = opt('only', '').split(',').filter(Boolean);
const json = args.includes('--json'), check = args.includes('--check');
const library = opt('library', null);
const pictures = opt('pictures', null), pictureAvatar = opt('picture-avatar', 'godette.vrm');

const h = new Harness('body-shape');
setTimeout(() => h.fail('timed out'), 600_000).unref();
const { page } = await h.dancing(binary, song, library, count);
const avatars = (await page.evaluate(() => fetch('/api/avatars').then((r) => r.json())))
  .filter((a) => !only.length || only.includes(a.name)).slice(0, limit);
const rows = [];
for (const a of avatars) {
  if (!(await Harness.choose(page, a))) { rows.push({ avatar: a.name, error: (await page.textContent('#message')).slice(0, 100) }); continue; }
  const m = await page.evaluate((w) => window.dancecraft.measureBodyShape(w, window.benchFrames), widths);
  if (!m) { rows.push({ avatar: a.name, error: 'no skinned torso to measure' }); continue; }
  if (pictures && a.name === pictureAvatar) {
    const worst = m.runs[0].worst_frame;
    for (const [body, file] of [[false, 'body-before.png'], [true, 'body-after.png']]) {
      await page.evaluate(([i, b]) => window.dancecraft.hold(window.benchFrames[i], b), [worst, body]);
      await page.waitForTimeout(1500);
      await page.screenshot({ path: `${pictures}/${file}` });
    }
    await page.evaluate(() => window.dancecraft.hold(null));
  }
  for (const s of m.runs) {
    rows.push({ avatar: a.name, widen: s.widen, frames: s.frames, inside: s.corrected, ms_per_frame: s.ms_per_frame,
      half_width_cm: 100 * m.shape.halfWidth * s.widen, half_depth_cm: 100 * m.shape.halfDepth * s.widen,
      mean_before_cm: (100 * s.before) / Math.max(1, s.frames), mean_after_cm: (100 * s.after) / Math.max(1, s.frames),
      max_before_cm: 100 * s.maxBefore, max_after_cm: 100 * s.maxAfter,
      ...(m.shape.legGap ? {
        thigh_radius_cm: 50 * s.widen * (m.shape.radius.leftUpperLeg + m.shape.radius.rightUpperLeg),
        shin_radius_cm: 50 * s.widen * (m.shape.radius.leftLowerLeg + m.shape.radius.rightLowerLeg),
        legs_inside: s.legCorrected, legs_skirt: s.legSkirt,
        legs_mean_before_cm: (100 * s.legBefore) / Math.max(1, s.frames), legs_mean_after_cm: (100 * s.legAfter) / Math.max(1, s.frames),
        legs_max_before_cm: 100 * s.legMaxBefore, legs_max_after_cm: 100 * s.legMaxAfter,
        foot_mean_cm: (100 * s.footMoved) / Math.max(1, s.legCorrected), foot_max_cm: 100 * s.footMaxMoved,
        any_foot_max_cm: 100 * s.anyFootMaxMoved, leg_max_turn_deg: (180 / Math.PI) * s.legMaxTurn } : {}) });
  }
}
h.close();
if (json) console.log(JSON.stringify(rows, null, 2));
else {
  const f = (x, d = 2) => x.toFixed(d).padStart(8);
  console.log(`${'avatar'.padEnd(34)} widen frames inside  torso w/d cm   mean cm before / after   max cm before / after   ms/frame`);
  for (const r of rows) {
    if (r.error) { console.log(`${r.avatar.padEnd(34)} ${r.error}`); continue; }
    console.log(`${r.avatar.padEnd(34)} ${r.widen.toFixed(1).padStart(5)} ${String(r.frames).padStart(6)} ${String(r.inside).padStart(6)} ` +
      `${f(r.half_width_cm, 1)} /${r.half_depth_cm.toFixed(1).padStart(5)} ${f(r.mean_before_cm)} / ${f(r.mean_after_cm)}    ${f(r.max_before_cm)} / ${f(r.max_after_cm)}  ${f(r.ms_per_frame, 3)}`);
  }
  console.log(`\nlegs: ${'avatar'.padEnd(28)} widen inside skirt  thigh/shin r cm   mean cm before / after   max cm before / after   planted foot cm mean / max   any foot max  turn max deg`);
  for (const r of rows) {
    if (r.error || r.legs_inside === undefined) continue;
    console.log(`      ${r.avatar.padEnd(28)} ${r.widen.toFixed(1).padStart(5)} ${String(r.legs_inside).padStart(6)} ${String(r.legs_skirt).padStart(5)} ` +
      `${f(r.thigh_radius_cm, 1)} /${r.shin_radius_cm.toFixed(1).padStart(5)} ${f(r.legs_mean_before_cm)} / ${f(r.legs_mean_after_cm)}    ${f(r.legs_max_before_cm)} / ${f(r.legs_max_after_cm)}` +
      `       ${f(r.foot_mean_cm)} / ${f(r.foot_max_cm)}    ${f(r.any_foot_max_cm)}  ${f(r.leg_max_turn_deg, 1)}`);
  }
}
if (check) {
  const measured = rows.filter((r) => !r.error);
  const bad = measured.filter((r) => r.frames < count || r.mean_after_cm > 0.15 * r.mean_before_cm + 0.01 || r.max_after_cm > 2.0);
  const touched = measured.filter((r) => r.inside > 0);
  // Legs, at each avatar's own size: at least 80 % of the mean depth taken out, no point left
  // deeper than 1 cm, and the planted foot moved 3 cm on average over the corrected frames,
  // 12 cm at most (runs dance differently: 1.0-1.8 cm and 4-5.3 cm seen on these avatars). Not on the widened variants: a torso widened 1.3x can hold the hip joints
  // themselves inside its skirt (Godette's dress), and no turn about a hip clears that, as no
  // turn about a shoulder clears an arm whose shoulder lies in the widened torso.
  const legged = measured.filter((r) => r.legs_inside !== undefined && r.widen === 1);
  const badLegs = legged.filter((r) => r.legs_mean_after_cm > 0.2 * r.legs_mean_before_cm + 0.01 || r.legs_max_after_cm > 1.0 ||
    r.foot_mean_cm > 3.0 || r.foot_max_cm > 12.0);
  const crossed = legged.filter((r) => r.legs_inside > 0);
  if (measured.length < 3 || bad.length || !touched.length || badLegs.length || !crossed.length) {
    console.error(`body-shape: FAIL — ${measured.length} measured, ${touched.length} with arms inside, ${crossed.length} with legs inside, ` +
      `bad: ${JSON.stringify([...bad, ...badLegs])}`);
    process.exit(1);
  }
  console.error(`body-shape: ok — ${measured.length} avatar runs of ${count} frames, arms inside the body in ${touched.length}; ` +
    `after the correction the deepest is ${Math.max(...measured.map((r) => r.max_after_cm)).toFixed(2)} cm; legs inside each other in ` +
    `${crossed.length}, after ${Math.max(...crossed.map((r) => r.legs_max_after_cm)).toFixed(2)} cm at most, the planted foot moved ` +
    `${Math.max(...crossed.map((r) => r.foot_mean_cm)).toFixed(2)} cm on average, ${Math.max(...crossed.map((r) => r.foot_max_cm)).toFixed(2)} at most`);
}
process.exit(0);

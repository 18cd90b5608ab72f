// Where the kiosk camera looks on the floor, following the dancer's hips. Slowly while the
// dancer stays near, so the view does not bob on beats (hips sway by 5-10 cm), and faster the
// further the dancer gets: a travelling tango covers a metre in a second or two, and a fixed
// 1.5 s lag let the hips leave the picture (browser-test/routine.mjs). The time constant
// shrinks with the distance, and the lag never exceeds maxLag.
export const FOLLOW = { tau: 1.5, near: 0.25, maxLag: 0.4 };

// Moves `target` (an {x, z} point, changed in place) toward `hips` after `dt` seconds.
export function followDancer(target, hips, dt, { tau = FOLLOW.tau, near = FOLLOW.near, maxLag = FOLLOW.maxLag } = {}) {
  if (!hips || !Number.isFinite(hips.x) || !Number.isFinite(hips.z) || !(dt > 0)) return target;
  const pull = (fraction) => {
    target.x += (hips.x - target.x) * fraction;
    target.z += (hips.z - target.z) * fraction;
  };
  const distance = () => Math.hypot(hips.x - target.x, hips.z - target.z);
  const ratio = near > 0 ? distance() / near : Infinity;  // near <= 0: no slow zone
  pull(1 - Math.exp(-dt / (tau / (1 + ratio ** 2))));
  const lag = distance();
  if (lag > maxLag) pull(1 - maxLag / lag);
  return target;
}

// What the HUD's small line says about the dancer, from /api/status: the authored routine
// while one plays (or is being entered), else the clip and its style, else the activity.
export function dancerLine(status) {
  if (!status || typeof status !== 'object') return '';
  const text = (v) => (typeof v === 'string' ? v : '');
  const routine = text(status.routine);
  if (routine) return `routine · ${routine}`;
  const clip = text(status.clip);
  if (clip) return text(status.style) ? `${text(status.style)} · ${clip}` : clip;
  return text(status.activity);
}

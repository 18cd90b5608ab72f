// The dance so far on this viewer's own avatar, for "Export GLB". Every pose frame that
// arrives is kept as it came (canonical joints, so a page that renders slowly still keeps
// all 30 a second), the last `maxFrames` of them; the export replays them through the
// avatar's rig, reads the local rotation of each bone that skins the avatar (and the
// position of the skeleton's root bones), and writes the avatar's mesh and skin with that
// animation through three.js' GLTFExporter.
import { AnimationClip, NumberKeyframeTrack, QuaternionKeyframeTrack, VectorKeyframeTrack } from 'three';
import { GLTFExporter } from 'three/addons/exporters/GLTFExporter.js';

export class DanceRecorder {
  constructor(maxFrames = 18000) {
    this.maxFrames = maxFrames; // 10 min at 30 fps
    this.frames = [];
    this.bodyShape = true; // the export keeps arms out of the body (body-shape.js), as the page does
  }

  // A parsed pose frame (pose-frame.js); copies what the rig needs.
  record(frame) {
    const last = this.frames[this.frames.length - 1];
    if (last && frame.time <= last.time) return;
    this.frames.push({ time: frame.time, rotations: Float32Array.from(frame.rotations), root: Float32Array.from(frame.root),
      face: frame.face ? Float32Array.from(frame.face) : null });
    if (this.frames.length > this.maxFrames) this.frames.shift();
  }

  // The recorded frames on `avatar` ({object, rig}) as an AnimationClip of its skin's bones,
  // and, given the server's expression names (its hello's `face`), of the morph targets the
  // rig's face() moves: VRM expressions and ARKit blend shapes alike, read off each mesh's
  // morphTargetInfluences after the rig has set them.
  bake(avatar, name = 'dancecraft', faceNames = null) {
    const bones = new Set();
    avatar.object.traverse((o) => { if (o.isSkinnedMesh) o.skeleton.bones.forEach((b) => bones.add(b)); });
    const list = [...bones];
    const roots = list.filter((b) => !b.parent?.isBone);
    const n = this.frames.length;
    const t0 = this.frames[0]?.time ?? 0;
    const times = Float32Array.from(this.frames, (f) => f.time - t0);
    const rot = list.map(() => new Float32Array(4 * n));
    const pos = roots.map(() => new Float32Array(3 * n));
    const faces = [];
    if (faceNames && avatar.rig.face) avatar.object.traverse((o) => { if (o.isMesh && o.morphTargetInfluences?.length) faces.push(o); });
    const morph = faces.map((m) => new Float32Array(m.morphTargetInfluences.length * n));
    this.frames.forEach((f, i) => {
      avatar.rig.apply(f);
      if (faces.length && f.face) avatar.rig.face(f.face, faceNames);
      if (this.bodyShape) avatar.body?.apply(); // arms kept out of the body, as the page shows them
      avatar.rig.update(0); // VRM: normalized bones onto the raw ones that skin the mesh
      list.forEach((b, k) => b.quaternion.toArray(rot[k], 4 * i));
      roots.forEach((b, k) => b.position.toArray(pos[k], 3 * i));
      faces.forEach((m, k) => morph[k].set(m.morphTargetInfluences, m.morphTargetInfluences.length * i));
    });
    // Only meshes whose weights moved (a body mesh with a few corrective shapes stays out).
    const moved = faces.map((m, k) => morph[k].some((v, i) => v !== morph[k][i % m.morphTargetInfluences.length]));
    const tracks = [
      ...list.map((b, k) => new QuaternionKeyframeTrack(`${b.uuid}.quaternion`, times, rot[k])),
      ...roots.map((b, k) => new VectorKeyframeTrack(`${b.uuid}.position`, times, pos[k])),
      ...faces.flatMap((m, k) => (moved[k] ? [new NumberKeyframeTrack(`${m.uuid}.morphTargetInfluences`, times, morph[k])] : [])),
    ];
    return new AnimationClip(name, -1, tracks);
  }

  // The avatar with the recorded dance as a binary glTF (ArrayBuffer).
  async exportGlb(avatar, faceNames = null) {
    if (!avatar || this.frames.length < 2) throw new Error('nothing danced yet to export');
    return new GLTFExporter().parseAsync(avatar.object, { binary: true, animations: [this.bake(avatar, 'dancecraft', faceNames)] });
  }
}

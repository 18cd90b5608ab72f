// The dance so far on this viewer's own avatar, for "Export GLB". Every pose frame that
// arrives is kept as it came (canonical joints, so a page that renders slowly still keeps
// all 30 a second), the last `maxFrames` of them; the export replays them through the
// avatar's rig, reads the local rotation of each bone that skins the avatar (and the
// position of the skeleton's root bones), and writes the avatar's mesh and skin with that
// animation through three.js' GLTFExporter.
import { AnimationClip, QuaternionKeyframeTrack, VectorKeyframeTrack } from 'three';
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
    this.frames.push({ time: frame.time, rotations: Float32Array.from(frame.rotations), root: Float32Array.from(frame.root) });
    if (this.frames.length > this.maxFrames) this.frames.shift();
  }

  // The recorded frames on `avatar` ({object, rig}) as an AnimationClip of its skin's bones.
  bake(avatar, name = 'dancecraft') {
    const bones = new Set();
    avatar.object.traverse((o) => { if (o.isSkinnedMesh) o.skeleton.bones.forEach((b) => bones.add(b)); });
    const list = [...bones];
    const roots = list.filter((b) => !b.parent?.isBone);
    const n = this.frames.length;
    const t0 = this.frames[0]?.time ?? 0;
    const times = Float32Array.from(this.frames, (f) => f.time - t0);
    const rot = list.map(() => new Float32Array(4 * n));
    const pos = roots.map(() => new Float32Array(3 * n));
    this.frames.forEach((f, i) => {
      avatar.rig.apply(f);
      if (this.bodyShape) avatar.body?.apply(); // arms kept out of the body, as the page shows them
      avatar.rig.update(0); // VRM: normalized bones onto the raw ones that skin the mesh
      list.forEach((b, k) => b.quaternion.toArray(rot[k], 4 * i));
      roots.forEach((b, k) => b.position.toArray(pos[k], 3 * i));
    });
    const tracks = [
      ...list.map((b, k) => new QuaternionKeyframeTrack(`${b.uuid}.quaternion`, times, rot[k])),
      ...roots.map((b, k) => new VectorKeyframeTrack(`${b.uuid}.position`, times, pos[k])),
    ];
    return new AnimationClip(name, -1, tracks);
  }

  // The avatar with the recorded dance as a binary glTF (ArrayBuffer).
  async exportGlb(avatar) {
    if (!avatar || this.frames.length < 2) throw new Error('nothing danced yet to export');
    return new GLTFExporter().parseAsync(avatar.object, { binary: true, animations: [this.bake(avatar)] });
  }
}

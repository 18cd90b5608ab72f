// Loads an avatar (VRM 0.x/1.0 or plain glTF binary) from a URL or a dropped file and wraps
// it in the rig that applies canonical poses to it.
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { MeshoptDecoder } from 'three/addons/libs/meshopt_decoder.module.js';
import { VRMLoaderPlugin, VRMUtils } from '@pixiv/three-vrm';
import { VrmRig, GltfRig } from './retarget.js';
import { measureBody, BodyCollider } from './body-shape.js';

const loader = new GLTFLoader();
loader.setMeshoptDecoder(MeshoptDecoder); // VALID avatars need EXT_meshopt_compression
loader.register((parser) => new VRMLoaderPlugin(parser));

// { object, rig, name } or throws an Error naming the avatar.
export async function loadAvatar(url, name = url) {
  let gltf;
  try {
    gltf = await loader.loadAsync(url);
  } catch (e) {
    throw new Error(`${name}: cannot load (${e.message ?? e})`);
  }
  const vrm = gltf.userData.vrm;
  if (vrm) {
    VRMUtils.removeUnnecessaryVertices?.(gltf.scene);
    VRMUtils.rotateVRM0(vrm); // VRM 0.x faces -Z: turn it to face +Z like the canonical dancer
    vrm.scene.traverse((o) => { o.frustumCulled = false; });
    return withBody({ object: vrm.scene, rig: new VrmRig(vrm), name });
  }
  gltf.scene.traverse((o) => { o.frustumCulled = false; });
  return withBody({ object: gltf.scene, rig: new GltfRig(gltf.scene, name, fileNames(gltf)), name });
}

// Each node's name as the file spells it. GLTFLoader strips '.', ':', '/' and brackets from
// object names (three.js' PropertyBinding rules), so "UpperArm.L" would reach the bone-name
// rules as "UpperArmL" and lose its side.
function fileNames(gltf) {
  const nodes = gltf.parser?.json?.nodes ?? [];
  return (o) => {
    const i = gltf.parser?.associations?.get(o)?.nodes;
    const n = i === undefined ? undefined : nodes[i]?.name;
    return typeof n === 'string' ? n : o.name;
  };
}

// The avatar's body measured at rest (before any pose), and the collider that keeps its arms
// out of it and its legs out of each other; none when the mesh has no skinned torso to measure.
function withBody(a) {
  const shape = measureBody(a.object, (n) => a.rig.rawNode(n));
  const follow = a.rig.followers?.length ? () => a.rig.follow() : null; // feet not under the shin (Quaternius)
  a.body = shape ? new BodyCollider(a.object, (n) => a.rig.node(n), shape, { follow }) : null;
  return a;
}

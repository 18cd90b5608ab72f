#include "dancecraft/motion/mirror.hpp"

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/canonical.hpp"

namespace dancecraft::motion {

Motion mirror_canonical(const Motion& in) {
  if (in.num_joints != canonical::kJointCount)
    fail("mirror", "motion is not on the canonical skeleton");
  Motion out = in;
  out.joint_translation.clear();
  // Reflection across x = 0 maps a rotation (w, x, y, z) to (w, x, -y, -z); the canonical
  // rest pose is symmetric with identity rest rotations, so this holds joint by joint.
  for (int f = 0; f < in.num_frames; ++f) {
    for (int j = 0; j < in.num_joints; ++j) {
      const Quat& q = in.rotation(f, j);
      out.rotation(f, canonical::mirror_joint(j)) = Quat(q.w(), q.x(), -q.y(), -q.z());
    }
    const Vec3& t = in.root_translation[f];
    out.root_translation[f] = Vec3(-t.x(), t.y(), t.z());
  }
  return out;
}

}  // namespace dancecraft::motion

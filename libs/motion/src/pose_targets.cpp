#include "dancecraft/motion/pose_targets.hpp"

#include <algorithm>
#include <cmath>
#include <span>
#include <string>

#include "dancecraft/core/error.hpp"
#include "limb_plane.hpp"

namespace dancecraft::motion {

using namespace canonical;

PoseTargets PoseTargets::with_size(int frames, float fps) {
  PoseTargets t;
  t.fps = fps;
  t.num_frames = frames;
  t.positions.assign(static_cast<std::size_t>(frames) * kTargetCount, Vec3::Zero());
  return t;
}

void PoseTargets::validate(std::string_view source) const {
  if (!(fps > 0.0f)) fail(source, "frame rate must be positive");
  if (num_frames <= 0) fail(source, "no frames");
  if (positions.size() != static_cast<std::size_t>(num_frames) * kTargetCount)
    fail(source, "target array does not match the frame count");
  for (int t : {kHips, kNeck, kLeftUpperArm, kLeftLowerArm, kLeftHand, kRightUpperArm,
                kRightLowerArm, kRightHand, kLeftUpperLeg, kLeftLowerLeg, kLeftFoot, kRightUpperLeg,
                kRightLowerLeg, kRightFoot})
    if (!measured[static_cast<std::size_t>(t)])
      fail(source, "the source has no " + std::string(target_name(t)));
  for (std::size_t i = 0; i < positions.size(); ++i)
    if (!positions[i].allFinite())
      fail(source, "non-finite position of " +
                       std::string(target_name(static_cast<int>(i % kTargetCount))) + " at frame " +
                       std::to_string(i / kTargetCount));
  if (!twist.empty() && twist.size() != static_cast<std::size_t>(num_frames) * kTwistCount)
    fail(source, "twist array does not match the frame count");
  for (std::size_t i = 0; i < twist.size(); ++i)
    if (!twist[i].allFinite())
      fail(source, "non-finite twist of " +
                       std::string(target_name(kTwistJoints[i % kTwistCount])) + " at frame " +
                       std::to_string(i / kTwistCount));
}

namespace {

// A straight elbow leaves the hinge, and so a hand's neutral roll, undefined (limb_plane.hpp).
using detail::kBendFull;
using detail::smooth01;

Vec3 across(const Vec3& v, const Vec3& unit_bone) { return v - v.dot(unit_bone) * unit_bone; }

// Where each twist bone points: its tip.
constexpr int kTwistTips[kTwistCount] = {kSiteBase + kHeadTop, kSiteBase + kLeftHandTip,
                                         kSiteBase + kRightHandTip};

}  // namespace

Vec3 twist_reference(const PoseTargets& pt, int f, int b, float& weight) {
  const int j = kTwistJoints[b];
  const Vec3 bone = pt.at(f, kTwistTips[b]) - pt.at(f, j);
  weight = 0.0f;
  if (bone.norm() < 1e-9f) return Vec3::UnitX();
  const Vec3 d = bone.normalized();
  Vec3 ref;
  if (b == kTwistHead) {
    ref = pt.at(f, kLeftShoulder) - pt.at(f, kRightShoulder);
    weight = 1.0f;
  } else {
    const int upper = b == kTwistLeftHand ? kLeftUpperArm : kRightUpperArm;
    const Vec3 a = pt.at(f, upper + 1) - pt.at(f, upper);
    const Vec3 c = pt.at(f, j) - pt.at(f, upper + 1);
    ref = a.cross(c);
    weight = smooth01(ref.norm() / std::max(a.norm() * c.norm(), 1e-12f) / kBendFull);
  }
  const float n = ref.norm();
  if (n < 1e-9f) {
    weight = 0.0f;
    return Vec3::UnitX();
  }
  const Vec3 r = across(ref / n, d);
  weight *= smooth01(r.norm() / kBendFull);  // a reference along the bone says nothing
  return r.norm() > 1e-9f ? Vec3(r.normalized()) : Vec3(d.unitOrthogonal());
}

void calibrate_twist(PoseTargets& pt, int b, const std::vector<Quat>& rot) {
  if (rot.size() != static_cast<std::size_t>(pt.num_frames))
    fail("twist", "one rotation per frame is needed");
  if (pt.twist.empty())
    pt.twist.assign(static_cast<std::size_t>(pt.num_frames) * kTwistCount, Vec3::UnitX());
  const int j = kTwistJoints[b];
  // The bone and the neutral roll in the source joint's own frame, averaged over the clip.
  Vec3 bone_local = Vec3::Zero(), ref_local = Vec3::Zero();
  double weights = 0;
  for (int f = 0; f < pt.num_frames; ++f) {
    const Quat inv = rot[static_cast<std::size_t>(f)].conjugate();
    const Vec3 bone = pt.at(f, kTwistTips[b]) - pt.at(f, j);
    if (bone.norm() > 1e-9f) bone_local += inv * bone.normalized();
    float w = 0;
    const Vec3 ref = twist_reference(pt, f, b, w);
    ref_local += w * (inv * ref);
    weights += w;
  }
  pt.twist_measured[static_cast<std::size_t>(b)] = false;
  if (bone_local.norm() < 1e-6f || weights < 1.0) return;
  const Vec3 u = across(ref_local, bone_local.normalized());
  // References that disagree all over the joint's frame average to nothing: no axis is neutral.
  if (u.norm() < 0.2 * weights) return;
  const Vec3 axis = u.normalized();
  for (int f = 0; f < pt.num_frames; ++f) {
    const Vec3 bone = pt.at(f, kTwistTips[b]) - pt.at(f, j);
    const Vec3 w = rot[static_cast<std::size_t>(f)] * axis;
    const Vec3 a = bone.norm() > 1e-9f ? across(w, bone.normalized()) : w;
    pt.twist_at(f, b) = a.norm() > 1e-6f ? Vec3(a.normalized()) : w;
  }
  pt.twist_measured[static_cast<std::size_t>(b)] = true;
}

namespace {

// The chains along which a missing joint can be placed between two measured ones.
constexpr int kSpineChain[] = {kHips, kSpine, kChest, kUpperChest, kNeck, kHead};
constexpr int kLeftArmChain[] = {kUpperChest, kLeftShoulder, kLeftUpperArm};
constexpr int kRightArmChain[] = {kUpperChest, kRightShoulder, kRightUpperArm};

void fill_chain(PoseTargets& pt, std::span<const int> chain) {
  const Skeleton& sk = skeleton();
  const int n = static_cast<int>(chain.size());
  for (int i = 1; i + 1 < n; ++i) {
    if (pt.measured[chain[i]]) continue;
    int a = i - 1;  // nearest known before (earlier ones are already filled)
    int b = i + 1;
    while (b < n && !pt.measured[chain[b]]) ++b;
    if (b == n) continue;
    // Fraction along the chain by canonical bone lengths.
    float la = 0, lb = 0;
    for (int k = a + 1; k <= b; ++k) {
      const float len = sk.offsets[chain[k]].norm();
      if (k <= i) la += len;
      lb += len;
    }
    const float t = lb > 0 ? la / lb : 0.5f;
    for (int f = 0; f < pt.num_frames; ++f)
      pt.at(f, chain[i]) = (1 - t) * pt.at(f, chain[a]) + t * pt.at(f, chain[b]);
    pt.measured[chain[i]] = true;  // known from here on, for the next joint of the chain
  }
}

}  // namespace

void complete_targets(PoseTargets& pt) {
  const auto measured = pt.measured;
  fill_chain(pt, kSpineChain);
  fill_chain(pt, kLeftArmChain);
  fill_chain(pt, kRightArmChain);
  // A missing head: continue the neck upwards along upperChest -> neck.
  const Skeleton& sk = skeleton();
  auto continue_bone = [&](int joint, int parent, int out, float length) {
    for (int f = 0; f < pt.num_frames; ++f) {
      const Vec3 d = pt.at(f, joint) - pt.at(f, parent);
      const float n = d.norm();
      pt.at(f, out) = pt.at(f, joint) + (n > 1e-9f ? Vec3(d / n * length) : Vec3(0, length, 0));
    }
  };
  if (!pt.measured[kHead]) continue_bone(kNeck, kUpperChest, kHead, sk.offsets[kHead].norm());
  const struct {
    int site, joint, parent;
  } tips[] = {{kHeadTop, kHead, kNeck},
              {kLeftHandTip, kLeftHand, kLeftLowerArm},
              {kRightHandTip, kRightHand, kRightLowerArm},
              {kLeftToesTip, kLeftToes, kLeftFoot},
              {kRightToesTip, kRightToes, kRightFoot}};
  if (!pt.measured[kLeftToes] || !pt.measured[kRightToes]) {
    // Without toes, place the ball of the foot ahead of the ankle along the foot's forward
    // direction, taken as the body's forward projected on the floor.
    for (int side : {0, 1}) {
      const int foot = side == 0 ? kLeftFoot : kRightFoot;
      const int toes = side == 0 ? kLeftToes : kRightToes;
      if (pt.measured[toes]) continue;
      for (int f = 0; f < pt.num_frames; ++f) {
        const Vec3 lateral = pt.at(f, kLeftUpperLeg) - pt.at(f, kRightUpperLeg);
        Vec3 fwd = lateral.cross(Vec3::UnitY());
        fwd.y() = 0;
        fwd = fwd.norm() > 1e-9f ? Vec3(fwd.normalized()) : Vec3::UnitZ();
        pt.at(f, toes) = pt.at(f, foot) + fwd * sk.offsets[toes].norm() - Vec3(0, 0.05f, 0);
      }
    }
  }
  for (const auto& tip : tips) {
    const int t = kSiteBase + tip.site;
    if (pt.measured[t]) continue;
    continue_bone(tip.joint, tip.parent, t, sk.sites[tip.site].offset.norm());
  }
  // Filled-in targets are not measurements: keep `measured` as the source gave it.
  pt.measured = measured;
}

float left_side_agreement(const PoseTargets& pt) {
  if (pt.num_frames == 0) return 0.0f;
  int agree = 0;
  for (int f = 0; f < pt.num_frames; ++f) {
    // Forward from the feet (ankle -> toes), which does not depend on sides being right.
    Vec3 fwd =
        (pt.at(f, kLeftToes) - pt.at(f, kLeftFoot)) + (pt.at(f, kRightToes) - pt.at(f, kRightFoot));
    // The torso's own up, so that a cartwheel or a dip does not read as swapped sides.
    const Vec3 up = pt.at(f, kNeck) - pt.at(f, kHips);
    const Vec3 left = up.cross(fwd);
    if ((pt.at(f, kLeftUpperLeg) - pt.at(f, kRightUpperLeg)).dot(left) > 0) ++agree;
  }
  return static_cast<float>(agree) / static_cast<float>(pt.num_frames);
}

}  // namespace dancecraft::motion

namespace dancecraft::motion {

PoseTargets resample_targets(const PoseTargets& in, float fps) {
  if (!(fps > 0.0f)) fail("resample targets", "frame rate must be positive");
  if (std::abs(in.fps - fps) < 1e-4f) return in;
  const double duration = static_cast<double>(in.num_frames - 1) / in.fps;
  const int frames = static_cast<int>(std::floor(duration * fps + 1e-6)) + 1;
  PoseTargets out = PoseTargets::with_size(frames, fps);
  out.measured = in.measured;
  for (int k = 0; k < frames; ++k) {
    const double u = static_cast<double>(k) / fps * in.fps;
    const int a = std::min(static_cast<int>(std::floor(u)), in.num_frames - 1);
    const int b = std::min(a + 1, in.num_frames - 1);
    const float t = static_cast<float>(u - a);
    for (int i = 0; i < canonical::kTargetCount; ++i)
      out.at(k, i) = (1 - t) * in.at(a, i) + t * in.at(b, i);
  }
  if (!in.twist.empty()) {
    out.twist_measured = in.twist_measured;
    out.twist.resize(static_cast<std::size_t>(frames) * kTwistCount);
    for (int k = 0; k < frames; ++k) {
      const double u = static_cast<double>(k) / fps * in.fps;
      const int a = std::min(static_cast<int>(std::floor(u)), in.num_frames - 1);
      const int b = std::min(a + 1, in.num_frames - 1);
      const float t = static_cast<float>(u - a);
      for (int i = 0; i < kTwistCount; ++i) {
        const Vec3 v = (1 - t) * in.twist_at(a, i) + t * in.twist_at(b, i);
        out.twist_at(k, i) = v.norm() > 1e-9f ? Vec3(v.normalized()) : in.twist_at(a, i);
      }
    }
  }
  return out;
}

}  // namespace dancecraft::motion

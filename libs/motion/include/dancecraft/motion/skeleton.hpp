#pragma once
// A joint hierarchy in its rest pose. Joints are stored parents-first (parents[j] < j), so a
// single forward pass computes world transforms. Leaf tips ("End Site" in BVH) are sites:
// they carry no rotation, only an offset from their parent joint.
#include <string>
#include <string_view>
#include <vector>

#include "dancecraft/core/math.hpp"

namespace dancecraft::motion {

struct Site {
  std::string name;
  int parent = -1;
  Vec3 offset = Vec3::Zero();
};

struct Skeleton {
  std::vector<std::string> names;
  std::vector<int> parents;          // -1 for the root
  std::vector<Vec3> offsets;         // rest translation of each joint in its parent
  std::vector<Quat> rest_rotations;  // rest local rotation (identity for BVH rigs)
  std::vector<Site> sites;

  int size() const { return static_cast<int>(names.size()); }
  // Index of the joint with this exact name, or -1.
  int find(std::string_view name) const;
  // Index of the site with this exact name, or -1.
  int find_site(std::string_view name) const;
  // Appends a joint and returns its index; the parent must already exist.
  int add_joint(std::string name, int parent, const Vec3& offset,
                const Quat& rest_rotation = Quat::Identity());
  // Throws Error naming `source` if arrays disagree, a parent comes after its child,
  // names repeat or values are not finite.
  void validate(std::string_view source) const;
};

}  // namespace dancecraft::motion

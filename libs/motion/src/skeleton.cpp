#include "dancecraft/motion/skeleton.hpp"

#include <unordered_set>

#include "dancecraft/core/error.hpp"

namespace dancecraft::motion {

int Skeleton::find(std::string_view name) const {
  for (int j = 0; j < size(); ++j)
    if (names[static_cast<std::size_t>(j)] == name) return j;
  return -1;
}

int Skeleton::find_site(std::string_view name) const {
  for (std::size_t s = 0; s < sites.size(); ++s)
    if (sites[s].name == name) return static_cast<int>(s);
  return -1;
}

int Skeleton::add_joint(std::string name, int parent, const Vec3& offset,
                        const Quat& rest_rotation) {
  names.push_back(std::move(name));
  parents.push_back(parent);
  offsets.push_back(offset);
  rest_rotations.push_back(rest_rotation);
  return size() - 1;
}

void Skeleton::validate(std::string_view source) const {
  const std::size_t n = names.size();
  if (n == 0) fail(source, "skeleton has no joints");
  if (parents.size() != n || offsets.size() != n || rest_rotations.size() != n)
    fail(source, "skeleton arrays differ in length");
  std::unordered_set<std::string_view> seen;
  for (std::size_t j = 0; j < n; ++j) {
    if (!seen.insert(names[j]).second) fail(source, "joint name repeats: " + names[j]);
    const int p = parents[j];
    if (j == 0 ? p != -1 : (p < 0 || static_cast<std::size_t>(p) >= j))
      fail(source, "joint " + names[j] + " has a parent that does not come before it");
    if (!offsets[j].allFinite() || !rest_rotations[j].coeffs().allFinite())
      fail(source, "joint " + names[j] + " has a non-finite rest pose");
  }
  for (const Site& s : sites) {
    if (s.parent < 0 || static_cast<std::size_t>(s.parent) >= n)
      fail(source, "site " + s.name + " has no parent joint");
    if (!s.offset.allFinite()) fail(source, "site " + s.name + " has a non-finite offset");
  }
}

}  // namespace dancecraft::motion

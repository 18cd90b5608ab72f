#pragma once
// Small motions built in the tests, and a few real clips imported from ../shared.
#include <string>
#include <vector>

#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/library.hpp"
#include "dancecraft/motion/library_build.hpp"

namespace dancecraft::inbetween::test {

// A canonical clip walking along `direction` with hips turned by `yaw_deg` and the arms
// swinging, so every joint moves.
inline motion::Motion walking_clip(int frames, float yaw_deg, const Vec3& start) {
  motion::Motion m = motion::Motion::with_size(frames, motion::canonical::kJointCount, 30.0f);
  const Quat yaw(Eigen::AngleAxisf(deg_to_rad(yaw_deg), Vec3::UnitY()));
  for (int f = 0; f < frames; ++f) {
    const float t = static_cast<float>(f) / 30.0f;
    for (int j = 0; j < m.num_joints; ++j) m.rotation(f, j) = Quat::Identity();
    m.rotation(f, 0) = yaw;
    const float swing = 0.6f * std::sin(2.0f * kPi * t);
    m.rotation(f, motion::canonical::kLeftUpperArm) = Quat(Eigen::AngleAxisf(swing, Vec3::UnitX()));
    m.rotation(f, motion::canonical::kRightUpperLeg) =
        Quat(Eigen::AngleAxisf(-swing, Vec3::UnitX()));
    m.root_translation[static_cast<std::size_t>(f)] =
        start + yaw * Vec3(0.0f, 0.9f + 0.02f * std::sin(4 * kPi * t), 1.2f * t);
  }
  return m;
}

// The first `count` Bandai-2 files of the shared data, imported to the library's form.
inline motion::Library bandai_sample(const std::string& data, std::size_t count,
                                     const std::string& content = "walk_normal") {
  motion::Library library;
  for (motion::SourceFile& file : motion::list_sources(data)) {
    if (file.source != "bandai-2" || file.info.name.find(content) == std::string::npos) continue;
    for (motion::LibraryClip& clip : motion::import_source(file)) library.clips.push_back(clip);
    if (library.clips.size() >= count) break;
  }
  return library;
}

}  // namespace dancecraft::inbetween::test

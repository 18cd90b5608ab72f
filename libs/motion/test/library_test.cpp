#include "dancecraft/motion/library.hpp"

#include <gtest/gtest.h>

#include "dancecraft/core/error.hpp"
#include "dancecraft/motion/canonical.hpp"

namespace dancecraft::motion {
namespace {

Library small_library() {
  Library lib;
  for (int c = 0; c < 3; ++c) {
    LibraryClip clip;
    clip.info.name = "test/clip" + std::to_string(c);
    clip.info.source = "test";
    clip.info.style = c == 0 ? "salsa" : "waltz";
    clip.info.kind = c == 2 ? ClipKind::kIdle : ClipKind::kDance;
    clip.info.music = c == 1 ? "audio/x.ogg" : "";
    clip.info.robot_derived = c == 1;
    clip.info.bone_direction_error_deg = 1.5f + c;
    clip.motion = Motion::with_size(10 + c, canonical::kJointCount, 30);
    for (int f = 0; f < clip.motion.num_frames; ++f) {
      clip.motion.rotation(f, 3) = Quat(Eigen::AngleAxisf(0.1f * f, Vec3::UnitY()));
      clip.motion.root_translation[f] = Vec3(0.01f * f, 0.9f, c);
    }
    lib.clips.push_back(clip);
  }
  return lib;
}

std::string error_of(const std::string& bytes) {
  try {
    parse_library(bytes, "lib.dclib");
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

TEST(Library, RoundTripKeepsEverything) {
  const Library a = small_library();
  const Library b = parse_library(serialize_library(a), "mem");
  ASSERT_EQ(b.clips.size(), a.clips.size());
  for (std::size_t c = 0; c < a.clips.size(); ++c) {
    EXPECT_EQ(b.clips[c].info.name, a.clips[c].info.name);
    EXPECT_EQ(b.clips[c].info.style, a.clips[c].info.style);
    EXPECT_EQ(b.clips[c].info.kind, a.clips[c].info.kind);
    EXPECT_EQ(b.clips[c].info.music, a.clips[c].info.music);
    EXPECT_EQ(b.clips[c].info.robot_derived, a.clips[c].info.robot_derived);
    EXPECT_FLOAT_EQ(b.clips[c].info.bone_direction_error_deg, a.clips[c].info.bone_direction_error_deg);
    ASSERT_EQ(b.clips[c].motion.num_frames, a.clips[c].motion.num_frames);
    for (std::size_t i = 0; i < a.clips[c].motion.rotations.size(); ++i)
      EXPECT_EQ(b.clips[c].motion.rotations[i].coeffs(), a.clips[c].motion.rotations[i].coeffs());
    EXPECT_EQ(b.clips[c].motion.root_translation, a.clips[c].motion.root_translation);
  }
  EXPECT_NE(b.find("test/clip1"), nullptr);
  EXPECT_EQ(b.find("nope"), nullptr);
}

TEST(Library, CorruptionIsCaught) {
  const std::string good = serialize_library(small_library());
  std::string flipped = good;
  flipped[good.size() / 2] ^= 0x40;
  EXPECT_NE(error_of(flipped).find("checksum"), std::string::npos);
  EXPECT_NE(error_of(good.substr(0, good.size() - 100)).find("lib.dclib"), std::string::npos);
  EXPECT_NE(error_of("not a library at all, just text").find("not a DanceCraft library"), std::string::npos);
  std::string other_version = good;
  other_version[8] = 9;
  EXPECT_NE(error_of(other_version).find("version 9"), std::string::npos);
  EXPECT_NE(error_of("").find("lib.dclib"), std::string::npos);
  // Found by the fuzzer: a clip of zero frames.
  Library empty_clip = small_library();
  empty_clip.clips[1].motion = Motion::with_size(0, canonical::kJointCount, 30);
  EXPECT_NE(error_of(serialize_library(empty_clip)).find("has no frames"), std::string::npos);
}

TEST(Library, SaveIsAtomicAndLoadNamesTheFile) {
  const auto path = std::filesystem::temp_directory_path() / "dancecraft_lib_test.dclib";
  save_library(small_library(), path);
  EXPECT_EQ(load_library(path).clips.size(), 3u);
  try {
    load_library(path.string() + ".missing");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(".missing"), std::string::npos);
  }
}

}  // namespace
}  // namespace dancecraft::motion

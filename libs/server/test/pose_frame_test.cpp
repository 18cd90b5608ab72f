#include "dancecraft/server/pose_frame.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "dancecraft/testing/error_of.hpp"

namespace dancecraft::server {
namespace {

using testing_support::error_of;

PoseFrame sample_frame() {
  PoseFrame f;
  f.sequence = 4000000000u;
  f.time_s = 1234.5678901;
  f.activity = synth::Activity::kTransition;
  f.music_type = analysis::MusicType::kSlow;
  f.tempo_bpm = 97.5f;
  f.energy = 0.42f;
  std::mt19937 rng(1);
  std::normal_distribution<float> n;
  for (Quat& q : f.pose.rotations) q = Quat(n(rng), n(rng), n(rng), n(rng)).normalized();
  f.pose.root = Vec3(0.1f, 0.95f, -2.5f);
  for (std::size_t i = 0; i < f.pose.face.size(); ++i)
    f.pose.face[i] = 0.1f * static_cast<float>(i);
  return f;
}

std::vector<std::byte> encoded(const PoseFrame& f) {
  std::vector<std::byte> b(kPoseFrameBytes);
  encode_pose_frame(f, std::span<std::byte, kPoseFrameBytes>(b.data(), kPoseFrameBytes));
  return b;
}

TEST(PoseFrame, RoundTripsEveryField) {
  const PoseFrame f = sample_frame();
  const PoseFrame g = decode_pose_frame(encoded(f));
  EXPECT_EQ(g.sequence, f.sequence);
  EXPECT_EQ(g.time_s, f.time_s);
  EXPECT_EQ(g.activity, f.activity);
  EXPECT_EQ(g.music_type, f.music_type);
  EXPECT_EQ(g.tempo_bpm, f.tempo_bpm);
  EXPECT_EQ(g.energy, f.energy);
  EXPECT_EQ(g.pose.root, f.pose.root);
  for (std::size_t j = 0; j < f.pose.rotations.size(); ++j)
    EXPECT_EQ(g.pose.rotations[j].coeffs(), f.pose.rotations[j].coeffs());
  EXPECT_EQ(g.pose.face, f.pose.face);
}

TEST(PoseFrame, LayoutIsTheDocumentedOne) {
  // A JavaScript client reads these offsets with a DataView: pin them.
  const PoseFrame f = sample_frame();
  const std::vector<std::byte> b = encoded(f);
  EXPECT_EQ(std::memcmp(b.data(), "DCF1", 4), 0);
  EXPECT_EQ(static_cast<int>(b[4]), kPoseFrameVersion);
  EXPECT_EQ(static_cast<int>(b[5]), 22);
  EXPECT_EQ(static_cast<int>(b[6]), 6);
  EXPECT_EQ(static_cast<int>(b[7]), 2 | (1 << 2));
  std::uint32_t seq;
  std::memcpy(&seq, b.data() + 8, 4);
  EXPECT_EQ(seq, f.sequence);
  float root_y, q0w, face5;
  std::memcpy(&root_y, b.data() + 32, 4);
  std::memcpy(&q0w, b.data() + 40 + 12, 4);
  std::memcpy(&face5, b.data() + 392 + 20, 4);
  EXPECT_EQ(root_y, f.pose.root.y());
  EXPECT_EQ(q0w, f.pose.rotations[0].w());
  EXPECT_EQ(face5, f.pose.face[5]);
}

TEST(PoseFrame, BadFramesAreErrorsNamingTheSource) {
  std::vector<std::byte> b = encoded(sample_frame());
  EXPECT_NE(
      error_of([&] { (void)decode_pose_frame(std::span(b).first(100), "edge 3"); }).find("edge 3"),
      std::string::npos);
  auto corrupt = [&](std::size_t at, std::byte v) {
    std::vector<std::byte> c = b;
    c[at] = v;
    return error_of([&] { (void)decode_pose_frame(c, "nats"); });
  };
  EXPECT_NE(corrupt(0, std::byte{'X'}).find("magic"), std::string::npos);
  EXPECT_NE(corrupt(4, std::byte{9}).find("version 9"), std::string::npos);
  EXPECT_NE(corrupt(5, std::byte{21}), "");
  EXPECT_NE(corrupt(7, std::byte{3}), "");     // activity 3 does not exist
  EXPECT_NE(corrupt(7, std::byte{0x40}), "");  // unused flag bits
  std::vector<std::byte> nan = b;
  const float bad = std::nanf("");
  std::memcpy(nan.data() + 100, &bad, 4);
  EXPECT_NE(error_of([&] { (void)decode_pose_frame(nan); }).find("non-finite"), std::string::npos);
  EXPECT_EQ(error_of([&] { (void)decode_pose_frame(b); }), "");
}

}  // namespace
}  // namespace dancecraft::server

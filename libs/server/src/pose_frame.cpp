#include "dancecraft/server/pose_frame.hpp"

#include <bit>
#include <cmath>
#include <cstring>
#include <string>

#include "dancecraft/core/error.hpp"

namespace dancecraft::server {

namespace {

static_assert(std::endian::native == std::endian::little, "the wire format is little endian");
constexpr char kMagic[4] = {'D', 'C', 'F', '1'};
constexpr int kJoints = motion::canonical::kJointCount;
constexpr int kFace = synth::kExpressionCount;
static_assert(40 + kJoints * 16 + kFace * 4 == kPoseFrameBytes);

class Writer {
 public:
  explicit Writer(std::byte* p) : p_(p) {}
  template <class T>
  void put(T v) {
    std::memcpy(p_, &v, sizeof v);
    p_ += sizeof v;
  }

 private:
  std::byte* p_;
};

class Reader {
 public:
  Reader(const std::byte* p, std::string_view source) : p_(p), source_(source) {}
  template <class T>
  T get() {
    T v;
    std::memcpy(&v, p_, sizeof v);
    p_ += sizeof v;
    return v;
  }
  float finite() {
    const float v = get<float>();
    if (!std::isfinite(v)) fail(source_, "non-finite number in the frame");
    return v;
  }

 private:
  const std::byte* p_;
  std::string_view source_;
};

}  // namespace

void encode_pose_frame(const PoseFrame& f, std::span<std::byte, kPoseFrameBytes> out) {
  Writer w(out.data());
  for (char c : kMagic) w.put(c);
  w.put(kPoseFrameVersion);
  w.put(static_cast<std::uint8_t>(kJoints));
  w.put(static_cast<std::uint8_t>(kFace));
  w.put(static_cast<std::uint8_t>(static_cast<unsigned>(f.activity) |
                                  (static_cast<unsigned>(f.music_type) << 2)));
  w.put(f.sequence);
  w.put(f.time_s);
  w.put(f.tempo_bpm);
  w.put(f.energy);
  for (int k = 0; k < 3; ++k) w.put(f.pose.root[k]);
  for (const Quat& q : f.pose.rotations) {
    w.put(q.x());
    w.put(q.y());
    w.put(q.z());
    w.put(q.w());
  }
  for (float v : f.pose.face) w.put(v);
}

PoseFrame decode_pose_frame(std::span<const std::byte> bytes, std::string_view source) {
  if (bytes.size() != kPoseFrameBytes)
    fail(source, "a pose frame is " + std::to_string(kPoseFrameBytes) + " bytes, got " +
                     std::to_string(bytes.size()));
  Reader r(bytes.data(), source);
  for (char c : kMagic)
    if (r.get<char>() != c) fail(source, "not a pose frame (bad magic)");
  const auto version = r.get<std::uint8_t>();
  if (version != kPoseFrameVersion)
    fail(source, "pose frame version " + std::to_string(version) + ", this build reads " +
                     std::to_string(kPoseFrameVersion));
  if (r.get<std::uint8_t>() != kJoints) fail(source, "pose frame with a joint count other than 22");
  if (r.get<std::uint8_t>() != kFace)
    fail(source, "pose frame with a face weight count other than 6");
  const auto flags = r.get<std::uint8_t>();
  if ((flags & 3) > 2 || ((flags >> 2) & 3) > 2 || (flags >> 4) != 0)
    fail(source, "pose frame with bad activity/type flags");
  PoseFrame f;
  f.activity = static_cast<synth::Activity>(flags & 3);
  f.music_type = static_cast<analysis::MusicType>((flags >> 2) & 3);
  f.sequence = r.get<std::uint32_t>();
  f.time_s = r.get<double>();
  if (!std::isfinite(f.time_s)) fail(source, "non-finite time in the frame");
  f.tempo_bpm = r.finite();
  f.energy = r.finite();
  for (int k = 0; k < 3; ++k) f.pose.root[k] = r.finite();
  for (Quat& q : f.pose.rotations) {
    const float x = r.finite(), y = r.finite(), z = r.finite(), w = r.finite();
    q = Quat(w, x, y, z);
  }
  for (float& v : f.pose.face) v = r.finite();
  return f;
}

}  // namespace dancecraft::server

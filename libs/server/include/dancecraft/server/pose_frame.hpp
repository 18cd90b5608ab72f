#pragma once
// The pose frame on the wire: what the server sends every 1/30 s to each viewer (and, in a
// gathering past one machine, what a conductor publishes to its edges). Fixed size, little
// endian, float32, versioned, with a sequence number and the stream time, so a client can
// drop late frames and interpolate between the two it holds.
//
// Layout (kPoseFrameBytes = 416):
//   0  char[4]  magic "DCF1"
//   4  u8       version (kPoseFrameVersion)
//   5  u8       joints (22, the canonical skeleton in canonical::Joint order)
//   6  u8       face weights (6, synth::Expression order)
//   7  u8       activity (bits 0-1: synth::Activity) | music type << 2 (analysis::MusicType)
//   8  u32      sequence number (wraps)
//  12  f64      stream time, seconds
//  20  f32      music tempo, BPM (0: unknown)
//  24  f32      music energy, about 0..1
//  28  f32[3]   root translation, metres (canonical: Y up, facing +Z)
//  40  f32[22][4] local joint rotations as quaternions x, y, z, w (three.js order)
// 392  f32[6]   face expression weights 0..1
#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string_view>

#include "dancecraft/analysis/descriptor.hpp"
#include "dancecraft/synth/synthesizer.hpp"

namespace dancecraft::server {

inline constexpr std::uint8_t kPoseFrameVersion = 1;
inline constexpr std::size_t kPoseFrameBytes = 416;

struct PoseFrame {
  std::uint32_t sequence = 0;
  double time_s = 0;
  synth::Activity activity = synth::Activity::kIdle;
  analysis::MusicType music_type = analysis::MusicType::kNone;
  float tempo_bpm = 0;
  float energy = 0;
  synth::Pose pose;
};

// Writes exactly kPoseFrameBytes into `out` (which must hold that many).
void encode_pose_frame(const PoseFrame& frame, std::span<std::byte, kPoseFrameBytes> out);
// Reads a frame; throws Error naming `source` for a wrong size, magic, version, joint or face
// count, an out-of-range enum, or a non-finite number.
PoseFrame decode_pose_frame(std::span<const std::byte> bytes,
                            std::string_view source = "pose frame");

}  // namespace dancecraft::server

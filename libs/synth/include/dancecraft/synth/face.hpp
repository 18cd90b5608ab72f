#pragma once
// The face channel: expression weights per frame, from the music (type, energy, mood) and
// what the dancer is doing, with natural blinking. Weights are VRM 1.0 expression presets
// (happy, angry, sad, relaxed, surprised, blink), 0..1; to_arkit() maps them onto ARKit blend
// shapes for avatars that have those instead.
#include <array>
#include <cstdint>
#include <random>
#include <string_view>

#include "dancecraft/analysis/descriptor.hpp"

namespace dancecraft::synth {

enum Expression : int { kHappy, kAngry, kSad, kRelaxed, kSurprised, kBlink, kExpressionCount };
inline constexpr std::array<std::string_view, kExpressionCount> kExpressionNames = {
    "happy", "angry", "sad", "relaxed", "surprised", "blink"};

using FaceWeights = std::array<float, kExpressionCount>;

// ARKit blend shapes driven by the VRM presets.
inline constexpr std::array<std::string_view, 13> kArkitNames = {
    "mouthSmileLeft", "mouthSmileRight", "cheekSquintLeft", "cheekSquintRight", "browDownLeft",
    "browDownRight",  "mouthFrownLeft",  "mouthFrownRight", "browInnerUp",      "eyeWideLeft",
    "eyeWideRight",   "eyeBlinkLeft",    "eyeBlinkRight"};
std::array<float, kArkitNames.size()> to_arkit(const FaceWeights& w);

struct FaceOptions {
  std::uint64_t seed = 1;
  double blink_mean_interval_s = 4.0;  // people blink 10-20 times a minute
  double blink_min_interval_s = 1.2;
  double double_blink_probability = 0.12;
  double expression_time_constant_s = 0.8;  // how fast the face follows the music
};

class FaceAnimator {
 public:
  explicit FaceAnimator(FaceOptions options = {});
  // At each hop: what the music asks of the face. `dancing` is false for idle.
  void update(const analysis::Descriptor& d, bool dancing);
  // At 30 fps.
  FaceWeights next_frame();

 private:
  double next_blink_interval();

  FaceOptions options_;
  std::mt19937_64 rng_;
  FaceWeights target_{};
  FaceWeights current_{};
  double t_ = 0;
  double next_blink_ = 0;
  double blink_start_ = -1;
  bool double_pending_ = false;
};

}  // namespace dancecraft::synth

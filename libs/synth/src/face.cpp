#include "dancecraft/synth/face.hpp"

#include <algorithm>
#include <cmath>

namespace dancecraft::synth {

std::array<float, kArkitNames.size()> to_arkit(const FaceWeights& w) {
  const float smile = w[kHappy];
  const float frown = std::max(w[kSad], 0.5f * w[kAngry]);
  return {smile,         smile,         0.6f * smile,
          0.6f * smile,  w[kAngry],     w[kAngry],
          frown,         frown,         std::max(w[kSad], w[kSurprised]),
          w[kSurprised], w[kSurprised], w[kBlink],
          w[kBlink]};
}

FaceAnimator::FaceAnimator(FaceOptions options) : options_(options), rng_(options.seed) {
  target_[kRelaxed] = 0.3f;
  current_ = target_;
  next_blink_ = next_blink_interval();
}

double FaceAnimator::next_blink_interval() {
  std::exponential_distribution<double> gap(
      1.0 / std::max(0.1, options_.blink_mean_interval_s - options_.blink_min_interval_s));
  return options_.blink_min_interval_s + gap(rng_);
}

void FaceAnimator::update(const analysis::Descriptor& d, bool dancing) {
  FaceWeights t{};
  if (d.type == analysis::MusicType::kNone || !dancing) {
    t[kRelaxed] = 0.3f;  // a calm face at rest
  } else {
    // Moods (YAMNet's smoothed sigmoids) by their share; energy lifts the whole face.
    const auto& m = d.mood;  // happy, sad, tender, exciting, angry, scary
    const float total = m[0] + m[1] + m[2] + m[3] + m[4] + m[5];
    const float e = std::clamp(d.energy, 0.0f, 1.0f);
    const float fast = d.type == analysis::MusicType::kFast ? 1.0f : 0.0f;
    if (total > 0.05f) {
      const auto share = [&](float v) { return v / total; };
      t[kHappy] = share(m[0] + 0.6f * m[3]);
      t[kSad] = share(m[1]);
      t[kRelaxed] = share(m[2]);
      t[kAngry] = share(m[4]);
      t[kSurprised] = share(m[5] + 0.4f * m[3]);
    } else {
      // No mood heard: dancing is a pleasure, more so to fast music.
      t[kHappy] = 0.5f + 0.3f * fast;
      t[kRelaxed] = 0.3f * (1.0f - fast);
    }
    const float intensity = 0.5f + 0.5f * e;
    for (int i = 0; i < kBlink; ++i)
      t[static_cast<std::size_t>(i)] =
          std::clamp(t[static_cast<std::size_t>(i)] * intensity, 0.0f, 1.0f);
  }
  target_ = t;
}

FaceWeights FaceAnimator::next_frame() {
  const double dt = 1.0 / 30.0;
  t_ += dt;
  const float a = static_cast<float>(1.0 - std::exp(-dt / options_.expression_time_constant_s));
  for (int i = 0; i < kBlink; ++i)
    current_[static_cast<std::size_t>(i)] +=
        a * (target_[static_cast<std::size_t>(i)] - current_[static_cast<std::size_t>(i)]);
  // A blink: the lid closes in 60 ms, stays 30 ms, opens in 120 ms.
  if (blink_start_ < 0 && t_ >= next_blink_) blink_start_ = t_;
  float blink = 0;
  if (blink_start_ >= 0) {
    const double u = t_ - blink_start_;
    if (u < 0.06)
      blink = static_cast<float>(u / 0.06);
    else if (u < 0.09)
      blink = 1.0f;
    else if (u < 0.21)
      blink = static_cast<float>(1.0 - (u - 0.09) / 0.12);
    else {
      blink_start_ = -1;
      std::uniform_real_distribution<double> coin(0.0, 1.0);
      if (!double_pending_ && coin(rng_) < options_.double_blink_probability) {
        double_pending_ = true;
        next_blink_ = t_ + 0.1;
      } else {
        double_pending_ = false;
        next_blink_ = t_ + next_blink_interval();
      }
    }
  }
  current_[kBlink] = std::clamp(blink, 0.0f, 1.0f);
  return current_;
}

}  // namespace dancecraft::synth

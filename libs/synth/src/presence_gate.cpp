#include "dancecraft/synth/presence_gate.hpp"

#include <algorithm>
#include <bit>

namespace dancecraft::synth {

analysis::Descriptor PresenceGate::apply(const analysis::Descriptor& d) {
  if (!options_.enabled) return d;
  const bool heard = d.type != analysis::MusicType::kNone;
  const bool silent = !heard && d.reason == analysis::NoneReason::kSilence;
  recent_ = (recent_ << 1) | (heard ? 1u : 0u);
  none_run_ = heard ? 0 : none_run_ + 1;
  silence_run_ = silent ? silence_run_ + 1 : 0;
  if (heard) {
    last_music_type_ = d.type;
    last_music_probability_ = d.type_probability;
  }
  ++hops_in_state_;

  const bool may_change = hops_in_state_ >= options_.dwell_hops || changes_ == 0;
  const int window = std::clamp(options_.start_window, 1, 32);
  const std::uint32_t mask = window >= 32 ? ~0u : (1u << window) - 1u;
  if (!music_ && may_change) {
    const bool sure = heard && 1.0f - d.type_probability[0] >= options_.sure_music;
    if (sure || (heard && std::popcount(recent_ & mask) >= options_.start_hops)) {
      music_ = true;
      hops_in_state_ = 0;
      ++changes_;
    }
  } else if (music_ && may_change) {
    if (none_run_ >= options_.stop_hops || silence_run_ >= options_.silence_hops) {
      music_ = false;
      hops_in_state_ = 0;
      ++changes_;
    }
  }

  analysis::Descriptor out = d;
  if (music_ && !heard) {
    out.type = last_music_type_;
    out.type_probability = last_music_probability_;
    out.reason = analysis::NoneReason::kMusic;
  } else if (!music_ && heard) {
    out.type = analysis::MusicType::kNone;
    out.type_probability = {1, 0, 0};
    out.reason = analysis::NoneReason::kNoise;
  }
  return out;
}

}  // namespace dancecraft::synth

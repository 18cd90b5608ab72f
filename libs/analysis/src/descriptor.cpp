#include "dancecraft/analysis/descriptor.hpp"

namespace dancecraft::analysis {

std::string_view to_string(MusicType t) {
  switch (t) {
    case MusicType::kNone:
      return "none";
    case MusicType::kSlow:
      return "slow";
    case MusicType::kFast:
      return "fast";
  }
  return "none";
}

std::string_view to_string(NoneReason r) {
  switch (r) {
    case NoneReason::kMusic:
      return "music";
    case NoneReason::kSilence:
      return "silence";
    case NoneReason::kSpeech:
      return "speech";
    case NoneReason::kNoise:
      return "noise";
    case NoneReason::kNoInput:
      return "no-input";
    case NoneReason::kBadInput:
      return "bad-input";
    case NoneReason::kNoModel:
      return "no-model";
  }
  return "no-input";
}

}  // namespace dancecraft::analysis

#include "dancecraft/analysis/music_type.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"

namespace dancecraft::analysis {
namespace {

std::array<float, 3> softmax(std::array<double, 3> z) {
  const double m = std::max({z[0], z[1], z[2]});
  double s = 0;
  for (double& v : z) s += v = std::exp(v - m);
  return {static_cast<float>(z[0] / s), static_cast<float>(z[1] / s), static_cast<float>(z[2] / s)};
}

}  // namespace

float rule_fast_probability(float tempo_bpm) {
  // A steep logistic in log tempo around the boundary; an unknown tempo counts as slow.
  return tempo_bpm > 0 ? 1.f / (1.f + std::exp(-25.f * std::log2(tempo_bpm / kFastTempoBpm))) : 0.f;
}

void head_features(const MusicTypeInput& in, std::span<float> out) {
  if (out.size() != static_cast<std::size_t>(kHeadFeatures) || in.embedding.size() != 1024)
    fail("music-type head", "feature sizes do not match");
  std::copy(in.embedding.begin(), in.embedding.end(), out.begin());
  // Tempo enters as log2(bpm / 100) so that the slow/fast boundary sits at 0; an unknown
  // tempo reads as the boundary with zero confidence.
  out[1024] = in.tempo_bpm > 0 ? std::log2(in.tempo_bpm / kFastTempoBpm) : 0.f;
  out[1025] = in.tempo_confidence;
  out[1026] = in.energy;
  out[1027] = std::max(in.loudness_lufs, -70.f) / 70.f;
  out[1028] = in.beat_strength;
  out[1029] = in.music_score;
  out[1030] = in.speech_score;
  out[1031] = rule_fast_probability(in.tempo_bpm);
}

std::array<float, 3> MusicTypeHead::predict(std::span<const float> x) const {
  std::array<double, 3> z{bias[0], bias[1], bias[2]};
  const std::size_t n = mean.size();
  for (std::size_t c = 0; c < 3; ++c) {
    const float* w = weight.data() + c * n;
    double s = 0;
    for (std::size_t i = 0; i < n; ++i) s += w[i] * (x[i] - mean[i]) * inv_std[i];
    z[c] += s;
  }
  return softmax(z);
}

MusicTypeHead load_music_type_head(const std::filesystem::path& file) {
  const std::string text = core::read_file(file);
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) fail(file.string(), "not a JSON object");
  MusicTypeHead h;
  try {
    h.mean = j.at("mean").get<std::vector<float>>();
    h.inv_std = j.at("inv_std").get<std::vector<float>>();
    h.weight = j.at("weight").get<std::vector<float>>();
    const auto b = j.at("bias").get<std::vector<float>>();
    if (b.size() != 3) fail(file.string(), "bias must have 3 values");
    std::copy(b.begin(), b.end(), h.bias.begin());
    h.trained_on = j.value("trained_on", "");
  } catch (const nlohmann::json::exception& e) {
    fail(file.string(), std::string("malformed music-type head: ") + e.what());
  }
  const auto n = static_cast<std::size_t>(kHeadFeatures);
  if (h.mean.size() != n || h.inv_std.size() != n || h.weight.size() != 3 * n)
    fail(file.string(),
         "music-type head sizes do not match " + std::to_string(kHeadFeatures) + " features");
  for (const auto* values : {&h.mean, &h.inv_std, &h.weight})
    for (float v : *values)
      if (!std::isfinite(v)) fail(file.string(), "music-type head has non-finite values");
  for (float v : h.bias)
    if (!std::isfinite(v)) fail(file.string(), "music-type head has non-finite values");
  return h;
}

void save_music_type_head(const MusicTypeHead& head, const std::filesystem::path& file) {
  nlohmann::json j;
  j["format"] = "dancecraft music-type head v1: p = softmax(W (x - mean) * inv_std + b)";
  j["features"] =
      "YAMNet embedding (1024), log2(tempo/100), tempo confidence, energy, loudness/70, beat "
      "strength, "
      "YAMNet music, YAMNet speech, rule p(fast)";
  j["classes"] = {"none", "slow", "fast"};
  j["trained_on"] = head.trained_on;
  j["mean"] = head.mean;
  j["inv_std"] = head.inv_std;
  j["weight"] = head.weight;
  j["bias"] = std::vector<float>(head.bias.begin(), head.bias.end());
  const std::string text = j.dump();
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path());
  core::write_file_atomic(file, std::as_bytes(std::span<const char>(text.data(), text.size())));
}

MusicTypeDecision decide_music_type(const std::array<float, 521>& s, const MusicTypeInput& input,
                                    const MusicTypeHead* head, MusicTypeMethod method,
                                    const MusicTypeRule& rule) {
  MusicTypeDecision d;
  if (input.loudness_lufs < rule.silence_lufs) {
    d.reason = NoneReason::kSilence;
    return d;
  }
  const float p_fast = rule_fast_probability(input.pace_bpm > 0 ? input.pace_bpm : input.tempo_bpm);
  if (head != nullptr && method != MusicTypeMethod::kRule) {
    std::array<float, kHeadFeatures> f;
    head_features(input, f);
    d.probability = head->predict(f);
    if (method == MusicTypeMethod::kHybrid) {
      const float p_music = 1.f - d.probability[0];
      d.probability = {d.probability[0], p_music * (1 - p_fast), p_music * p_fast};
    }
  } else {
    // Music evidence from YAMNet's "Music" score, mapped so the threshold is p = 0.5.
    const float m = s[kYamnetMusic];
    const float p_music = 1.f / (1.f + std::exp(-12.f * (m - rule.music_threshold)));
    d.probability = {1 - p_music, p_music * (1 - p_fast), p_music * p_fast};
  }
  const auto best = static_cast<std::size_t>(
      std::max_element(d.probability.begin(), d.probability.end()) - d.probability.begin());
  d.type = static_cast<MusicType>(best);
  if (d.type != MusicType::kNone) {
    d.reason = NoneReason::kMusic;
  } else if (s[kYamnetSilence] > 0.5f) {
    d.reason = NoneReason::kSilence;
  } else if (s[kYamnetSpeech] > 0.3f && s[kYamnetSpeech] > s[kYamnetMusic]) {
    d.reason = NoneReason::kSpeech;
  } else {
    d.reason = NoneReason::kNoise;
  }
  return d;
}

}  // namespace dancecraft::analysis

#include "dancecraft/analysis/tempo_octave.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>

#include "dancecraft/analysis/tempo_tracker.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"

namespace dancecraft::analysis {
namespace {

// The largest likelihood and the posterior mass over the bins within ±4 % of bpm.
struct Near {
  float likelihood = 0, mass = 0;
  bool inside = false;
};

Near near(const TempoTracker& t, float bpm) {
  Near r;
  const auto obs = t.observation();
  const auto post = t.posterior();
  const std::size_t n = t.bins();
  if (n == 0 || bpm <= 0) return r;
  r.inside = bpm >= t.bin_bpm(0) * 0.97f && bpm <= t.bin_bpm(n - 1) * 1.03f;
  for (std::size_t i = 0; i < n; ++i) {
    const float b = t.bin_bpm(i);
    if (b < bpm * 0.96f || b > bpm * 1.04f) continue;
    if (i < obs.size()) r.likelihood = std::max(r.likelihood, obs[i]);
    if (i < post.size()) r.mass += post[i];
  }
  return r;
}

}  // namespace

void tempo_octave_features(const TempoTracker& tracker, const TempoOctaveInput& in,
                           std::span<float> out) {
  if (out.size() != static_cast<std::size_t>(kOctaveFeatures) ||
      (!in.embedding.empty() && in.embedding.size() != 1024))
    fail("tempo-octave corrector", "feature sizes do not match");
  std::fill(out.begin(), out.end(), 0.f);
  out[0] = in.bpm > 0 ? std::log2(in.bpm / 100.f) : 0.f;
  out[1] = in.confidence;
  out[2] = in.beat_strength;
  out[3] = in.energy;
  const Near at = near(tracker, in.bpm);
  std::size_t k = 4;
  for (std::size_t c = 0; c < kOctaveMultipliers.size(); ++c) {
    if (static_cast<int>(c) == kOctaveIdentity) continue;
    const Near o = near(tracker, in.bpm * kOctaveMultipliers[c]);
    out[k++] = o.inside ? std::log((o.likelihood + 1e-4f) / (at.likelihood + 1e-4f)) : -10.f;
    out[k++] = o.mass;
    out[k++] = o.inside ? 1.f : 0.f;
  }
  if (!in.embedding.empty())
    std::copy(in.embedding.begin(), in.embedding.end(), out.begin() + kOctaveExtraFeatures);
}

int octave_label(float bpm, double truth, double tolerance) {
  if (bpm <= 0 || truth <= 0) return -1;
  if (std::abs(bpm - truth) <= tolerance * truth) return kOctaveIdentity;
  for (std::size_t c = 0; c < kOctaveMultipliers.size(); ++c)
    if (std::abs(bpm * kOctaveMultipliers[c] - truth) <= tolerance * truth)
      return static_cast<int>(c);
  return -1;
}

float TempoOctaveSmoother::update(std::span<const float> p, float alpha) {
  if (p.size() != p_.size()) return 1.f;
  if (!have_) {
    std::copy(p.begin(), p.end(), p_.begin());
    have_ = true;
  } else {
    for (std::size_t c = 0; c < p_.size(); ++c) p_[c] += alpha * (p[c] - p_[c]);
  }
  const auto best = static_cast<std::size_t>(std::max_element(p_.begin(), p_.end()) - p_.begin());
  return kOctaveMultipliers[best];
}

TempoOctaveCorrector load_tempo_octave(const std::filesystem::path& file) {
  const std::string text = core::read_file(file);
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) fail(file.string(), "not a JSON object");
  TempoOctaveCorrector c;
  try {
    c.model.mean = j.at("mean").get<std::vector<float>>();
    c.model.inv_std = j.at("inv_std").get<std::vector<float>>();
    c.model.weight = j.at("weight").get<std::vector<float>>();
    c.model.bias = j.at("bias").get<std::vector<float>>();
    c.smoothing = j.value("smoothing", 0.3f);
    c.trained_on = j.value("trained_on", "");
  } catch (const nlohmann::json::exception& e) {
    fail(file.string(), std::string("malformed tempo-octave corrector: ") + e.what());
  }
  const auto n = static_cast<std::size_t>(kOctaveFeatures);
  const auto k = static_cast<std::size_t>(kOctaveClasses);
  if (c.model.mean.size() != n || c.model.inv_std.size() != n || c.model.weight.size() != k * n ||
      c.model.bias.size() != k)
    fail(file.string(), "tempo-octave corrector sizes do not match " + std::to_string(n) +
                            " features, " + std::to_string(k) + " classes");
  for (const auto* v : {&c.model.mean, &c.model.inv_std, &c.model.weight, &c.model.bias})
    for (float x : *v)
      if (!std::isfinite(x)) fail(file.string(), "tempo-octave corrector has non-finite values");
  if (!(c.smoothing > 0 && c.smoothing <= 1)) fail(file.string(), "smoothing must be in (0, 1]");
  return c;
}

void save_tempo_octave(const TempoOctaveCorrector& c, const std::filesystem::path& file) {
  nlohmann::json j;
  j["format"] =
      "dancecraft tempo-octave corrector v1: p = softmax(W (x - mean) * inv_std + b), EMA over "
      "hops";
  j["features"] =
      "log2(T/100), confidence, beat strength, energy, for m in 1/3, 1/2, 2, 3: log likelihood(T "
      "m)/"
      "likelihood(T), posterior mass near T m, T m in range; YAMNet embedding (1024)";
  j["classes"] = {"x1/3", "x1/2", "x1", "x2", "x3"};
  j["trained_on"] = c.trained_on;
  j["smoothing"] = c.smoothing;
  j["mean"] = c.model.mean;
  j["inv_std"] = c.model.inv_std;
  j["weight"] = c.model.weight;
  j["bias"] = c.model.bias;
  const std::string text = j.dump();
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path());
  core::write_file_atomic(file, std::as_bytes(std::span<const char>(text.data(), text.size())));
}

}  // namespace dancecraft::analysis

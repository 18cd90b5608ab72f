#include "dancecraft/analysis/envelope_tempo.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "dancecraft/analysis/tempo_tracker.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"

namespace dancecraft::analysis {

std::vector<float> read_onset_csv(const std::filesystem::path& file) {
  std::istringstream in(core::read_file(file));
  std::string line;
  std::vector<float> out;
  std::size_t n = 0;
  while (std::getline(in, line)) {
    ++n;
    if (n == 1 || line.empty()) continue;  // header
    const auto comma = line.find(',');
    try {
      if (comma == std::string::npos) throw std::invalid_argument("no comma");
      out.push_back(std::stof(line.substr(comma + 1)));
    } catch (const std::exception&) {
      fail(file.string(), n, "expected 'frame,onset'");
    }
  }
  return out;
}

EnvelopeTempo envelope_tempo(std::span<const float> envelope, double fps) {
  if (!(fps > 0 && fps <= 1000)) fail("envelope_tempo", "frame rate out of range");
  EnvelopeTempo out;
  if (envelope.size() < 2) return out;
  std::vector<float> env(envelope.begin(), envelope.end());
  for (float& v : env) v = std::isfinite(v) ? std::max(v, 0.f) : 0.f;
  std::vector<float> sorted = env;
  const std::size_t k = static_cast<std::size_t>(0.99 * static_cast<double>(sorted.size() - 1));
  std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(k), sorted.end());
  const float scale = sorted[k] > 0 ? 1.f / sorted[k] : 0.f;

  const TempoTrackerOptions options;
  const double out_fps = options.fps;
  const auto frames =
      static_cast<std::size_t>(static_cast<double>(env.size() - 1) / fps * out_fps) + 1;
  std::vector<float> act(frames);
  for (std::size_t i = 0; i < frames; ++i) {
    const double x = static_cast<double>(i) / out_fps * fps;
    const auto j = static_cast<std::size_t>(x);
    const double f = x - static_cast<double>(j);
    const float a = env[std::min(j, env.size() - 1)], b = env[std::min(j + 1, env.size() - 1)];
    act[i] = std::min(1.f, static_cast<float>((1 - f) * a + f * b) * scale);
  }
  // No downbeat column is known: give the tracker none, so only the beat comb votes.
  TempoTracker tracker(options);
  const std::vector<float> no_downbeats(15, 0.f);
  std::vector<float> votes;
  for (std::size_t i = 0; i + 15 <= act.size(); i += 15) {
    tracker.push(std::span<const float>(act).subspan(i, 15), no_downbeats);
    const double t = static_cast<double>(i + 15) / out_fps;
    const TempoEstimate e = tracker.update(t);
    if (t >= 5.0 && e.bpm > 0) votes.push_back(e.bpm);
  }
  out.hops = votes.size();
  if (votes.empty()) return out;
  std::vector<float> v = votes;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  out.bpm = v[v.size() / 2];
  std::size_t near = 0;
  std::vector<float> far;
  for (float b : votes) {
    if (std::abs(b / out.bpm - 1) <= 0.04f)
      ++near;
    else
      far.push_back(b);
  }
  out.stability = static_cast<float>(near) / static_cast<float>(votes.size());
  // The second reading: the far vote with the most far votes within 4 % of it.
  std::size_t best = 0;
  for (float c : far) {
    std::size_t n = 0;
    for (float b : far) n += std::abs(b / c - 1) <= 0.04f;
    if (n > best) {
      best = n;
      out.second_bpm = c;
    }
  }
  return out;
}

}  // namespace dancecraft::analysis

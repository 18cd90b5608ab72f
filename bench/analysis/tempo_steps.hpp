#pragma once
// How a tempo estimate follows a sudden tempo step, one definition for bench_tempo_tune and
// bench_tempo: the steps are consecutive tempo-map entries more than 8 % apart, and a step is
// followed once the estimate is within 8 % of the new tempo (or its x2, x1/2) for three hops
// in a row, counted at the first of them.
#include <cmath>
#include <utility>
#include <vector>

namespace dancecraft::bench {

// Within 8 % of the truth, or of its double or half: the test for "has followed a change".
inline bool near_octave(double est, double truth) {
  for (double f : {1.0, 2.0, 0.5})
    if (est > 0 && std::abs(est - truth * f) <= 0.08 * truth * f) return true;
  return false;
}

// (time s, new bpm) of every entry of a (time s, bpm) tempo map more than 8 % from the one
// before it.
inline std::vector<std::pair<double, double>> sudden_steps(
    const std::vector<std::pair<double, double>>& tempo_map) {
  std::vector<std::pair<double, double>> out;
  for (std::size_t i = 1; i < tempo_map.size(); ++i)
    if (std::abs(tempo_map[i].second / tempo_map[i - 1].second - 1.0) > 0.08)
      out.push_back(tempo_map[i]);
  return out;
}

// Seconds from t0 until the estimates (hop time, bpm; in time order, hop_s apart) are
// near_octave(truth) for three hops in a row, counted at the first of them; -1 if that does
// not happen before t1.
template <class Estimates>
double followed_after(const Estimates& est, double t0, double t1, double truth, double hop_s) {
  int run = 0;
  for (const auto& [t, bpm] : est) {
    if (t < t0 || t >= t1) continue;
    run = near_octave(bpm, truth) ? run + 1 : 0;
    if (run == 3) return t - 2 * hop_s - t0;
  }
  return -1;
}

}  // namespace dancecraft::bench

// BeatNet benchmark: µs per 20 ms frame for the feature front end (streaming push) and the CRNN
// (step, frame by frame as the live analyzer runs it, and run, batched over a 0.3 s hop), and µs
// per 3 s window (150 frames) for the bar-pointer downbeat DBN and the beat-only DBN, as the
// analyzer decodes them every 0.3 s hop. Median and p95 over repeated runs on one core, in
// thread CPU time (CLOCK_THREAD_CPUTIME_ID), so a busy machine inflates them less than wall time
// would; cache sharing with other processes still does.
// Usage: bench_beatnet [--models DIR] [--json]
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "common/harness.hpp"
#include "dancecraft/analysis/beat_dbn.hpp"
#include "dancecraft/analysis/beatnet.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"

using namespace dancecraft;
using namespace dancecraft::analysis;

namespace {

double thread_cpu_us() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e6 + static_cast<double>(t.tv_nsec) * 1e-3;
}

struct Stat {
  std::string name;
  std::string unit;
  double median = 0, p95 = 0;
};

// Runs `fn` `reps` times after `warmup` runs; each run's time is divided by `per` (frames).
Stat measure(const std::string& name, const std::string& unit, int warmup, int reps, double per,
             const std::function<void()>& fn) {
  for (int i = 0; i < warmup; ++i) fn();
  std::vector<double> us;
  us.reserve(static_cast<std::size_t>(reps));
  for (int i = 0; i < reps; ++i) {
    const double t0 = thread_cpu_us();
    fn();
    us.push_back((thread_cpu_us() - t0) / per);
  }
  std::sort(us.begin(), us.end());
  Stat s{
      name, unit, us[us.size() / 2],
      us[std::min(us.size() - 1, static_cast<std::size_t>(0.95 * static_cast<double>(us.size())))]};
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  bench::Cli cli("bench_beatnet", "BeatNet features, CRNN and the two DBN decoders");
  std::optional<std::string> models_flag;
  cli.app.add_option("--models", models_flag, "models directory");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  const bool json = cli.json;
  cli.start(1);
  try {
    const auto models = core::resolve_models_dir(models_flag);
    const BeatNetModel model(BeatNetModel::file_in(models, 1));
    std::vector<Stat> stats;

    // Music-like test signal: 10 s of noise bursts on a 120 BPM grid over a quiet noise floor.
    std::mt19937 rng(1);
    std::normal_distribution<float> nd(0.0f, 1.0f);
    std::vector<float> wave(static_cast<std::size_t>(10 * BeatNetFeatures::kSampleRate));
    for (std::size_t i = 0; i < wave.size(); ++i) {
      const double t = static_cast<double>(i) / BeatNetFeatures::kSampleRate;
      const double env = 0.02 + 0.5 * std::exp(-std::fmod(t, 0.5) / 0.03);
      wave[i] = static_cast<float>(env) * nd(rng);
    }
    const double wave_frames = std::ceil(static_cast<double>(wave.size()) / BeatNetFeatures::kHop);

    BeatNetFeatures fe;
    std::vector<float> feats;
    feats.reserve(static_cast<std::size_t>(wave_frames + 4) * BeatNetFeatures::kFeatures);
    // Streaming in 0.3 s blocks, as the analyzer pushes.
    stats.push_back(
        measure("features (push, 6615-sample blocks)", "us/frame", 2, 20, wave_frames, [&] {
          feats.clear();
          for (std::size_t pos = 0; pos < wave.size(); pos += 6615)
            fe.push(std::span<const float>(wave).subspan(
                        pos, std::min<std::size_t>(6615, wave.size() - pos)),
                    feats);
          fe.flush(feats);
        }));
    const std::size_t t_count = feats.size() / BeatNetFeatures::kFeatures;

    BeatNetState st;
    BeatNetOutput out;
    stats.push_back(
        measure("CRNN step (frame by frame)", "us/frame", 2, 20, static_cast<double>(t_count), [&] {
          for (std::size_t t = 0; t < t_count; ++t)
            model.step(std::span<const float, 272>(feats.data() + t * 272, 272), st, out);
        }));
    BeatNetRunScratch scratch;
    std::vector<float> soft;
    const std::size_t hop_frames = 15;
    stats.push_back(
        measure("CRNN run (15-frame hops)", "us/frame", 2, 20, static_cast<double>(t_count), [&] {
          for (std::size_t t = 0; t + hop_frames <= t_count; t += hop_frames)
            model.run(std::span<const float>(feats).subspan(t * 272, hop_frames * 272), st, soft,
                      nullptr, scratch);
        }));
    st.reset();
    std::vector<float> all_soft;
    model.run(feats, st, all_soft);

    // DBN on 3 s windows of the CRNN output, hopping by 0.3 s.
    std::vector<std::vector<float>> windows;
    for (std::size_t t = 0; t + 150 <= t_count; t += 15) {
      std::vector<float> w(300);
      for (std::size_t f = 0; f < 150; ++f) {
        w[2 * f] = all_soft[3 * (t + f)];
        w[2 * f + 1] = all_soft[3 * (t + f) + 1];
      }
      windows.push_back(std::move(w));
    }
    DbnWorkspace ws;
    const DbnOptions opt;
    std::size_t wi = 0, beats = 0;
    stats.push_back(measure("bar DBN (meters 2,3,4; 150 frames)", "us/window", 5, 200, 1.0, [&] {
      beats += decode_downbeats(windows[wi++ % windows.size()], opt, ws).beats.size();
    }));
    stats.push_back(measure("beat DBN (150 frames)", "us/window", 5, 200, 1.0, [&] {
      beats += decode_beats(windows[wi++ % windows.size()], opt, ws).beats.size();
    }));
    if (beats == 0) std::fprintf(stderr, "warning: the DBNs found no beats in the test signal\n");

    if (json) {
      nlohmann::json j = nlohmann::json::array();
      for (const Stat& s : stats)
        j.push_back({{"name", s.name}, {"unit", s.unit}, {"median", s.median}, {"p95", s.p95}});
      cli.write_json(std::move(j));
    } else {
      bench::Table table;
      table.text("what", 40).text("unit", 10).number("median", 2, 10).number("p95", 2, 10);
      for (const Stat& s : stats) table.row({s.name, s.unit, s.median, s.p95});
      table.print();
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_beatnet: %s\n", e.what());
    return 1;
  }
  return 0;
}

// The song locator behind authored routines: how fast and how exactly it places a known song,
// and how often it claims an unknown one.
//  - Two folds over data/audio-examples: the songs with even index are the references and the
//    odd ones unknown, then the other way round, so every song is tested known and unknown.
//  - Known: excerpts of `--seconds` (12) from 5 offsets across each reference song, at half
//    level with white noise `--snr` dB (10) below the music, streamed in 0.3 s hops through
//    SongLocator against the fold's references. Delay: from the excerpt's start to the first
//    hop that names the right song within 0.5 s; error: |position - truth| at every hop after
//    that; wrong: hops that name another song or a position off by more than 0.5 s.
//  - Unknown: the same excerpts of the fold's other songs, and of data/noise; every hop that
//    names a song is a false positive.
//  - Cost: microseconds per full match (one chromaprint pass over the window plus the
//    alignment against every reference), over all matches run.
//  - Wrong first answers: known excerpts whose first answer named the wrong song or place (a
//    cold start on a repeated passage); the continuity rule then keeps such a lock.
// Usage: bench_routines [--data DIR] [--seconds 12] [--snr 10] [--max-ber B] [--window S]
// [--min-window S] [--first-window S] [--first-max-ber B] [--margin B] [--separation S]
// [--phases P] [--keep-lock S] [--json] (LocatorOptions of the same names)
// (--max-ber 0.5 accepts every best alignment: the error rates of right and wrong matches.)
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "common/harness.hpp"
#include "dancecraft/analysis/fingerprint.hpp"
#include "dancecraft/audio/audio_buffer.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/audio/resample.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"

using namespace dancecraft;
namespace fs = std::filesystem;

namespace {

constexpr double kRate = 22050;  // what the live analyzer's input is resampled to anyway
constexpr double kHop = 0.3;

struct Song {
  std::string name;
  std::vector<float> mono;  // at kRate
  double seconds() const { return static_cast<double>(mono.size()) / kRate; }
};

std::vector<Song> load_folder(const fs::path& dir) {
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string ext = e.path().extension().string();
    if (ext == ".ogg" || ext == ".mp3" || ext == ".flac" || ext == ".wav")
      files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  std::vector<Song> out;
  for (const fs::path& f : files) {
    const audio::AudioBuffer b = audio::decode_file(f);
    out.push_back({f.stem().string(), audio::resample(audio::to_mono(b), b.sample_rate, kRate)});
  }
  return out;
}

std::vector<float> excerpt(const Song& s, double from_s, double seconds, float snr_db,
                           std::uint64_t seed) {
  const auto a = std::min(s.mono.size(), static_cast<std::size_t>(from_s * kRate));
  const auto n = std::min(s.mono.size() - a, static_cast<std::size_t>(seconds * kRate));
  std::vector<float> out(s.mono.begin() + static_cast<std::ptrdiff_t>(a),
                         s.mono.begin() + static_cast<std::ptrdiff_t>(a + n));
  double e = 0;
  for (float x : out) e += static_cast<double>(x) * x;
  const double rms = n ? std::sqrt(e / static_cast<double>(n)) : 0.0;
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> noise(0.0f,
                                        static_cast<float>(rms * std::pow(10.0, -snr_db / 20.0)));
  for (float& x : out) x = 0.5f * (x + noise(rng));
  return out;
}

// Offsets across the song that leave a whole excerpt.
std::vector<double> offsets(double song_s, double seconds) {
  std::vector<double> out;
  const double room = song_s - seconds - 0.5;
  if (room <= 0) return {0.0};
  for (double f : {0.1, 0.3, 0.5, 0.7, 0.9}) out.push_back(0.37 + f * (room - 0.37));
  return out;
}

struct Stats {
  int excerpts = 0, located = 0, hops = 0, wrong = 0, false_positive_hops = 0,
      false_positive_excerpts = 0, wrong_first = 0;
  std::vector<double> delays, errors, ber_true, ber_false;
  int matches = 0;
  double match_seconds = 0;
};

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}
double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");  // null in the JSON
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

// Streams one excerpt; `truth` is the reference track and its position at the excerpt's
// start, or track -1 for audio that no reference holds.
void stream(const std::vector<analysis::ReferenceTrack>& refs,
            const analysis::LocatorOptions& options, const std::vector<float>& pcm, int truth_track,
            double truth_from, Stats& st) {
  analysis::SongLocator l(refs, options);
  const auto block = static_cast<std::size_t>(kHop * kRate);
  bool located = false, claimed = false, answered = false;
  for (std::size_t i = 0; i + block <= pcm.size(); i += block) {
    l.push(std::span(pcm).subspan(i, block), kRate);
    const int before = l.matches();
    const auto t0 = std::chrono::steady_clock::now();
    const std::optional<analysis::SongMatch> m = l.locate();
    const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (l.matches() > before) ++st.matches, st.match_seconds += dt;
    ++st.hops;
    if (!m) continue;
    if (truth_track < 0) {
      ++st.false_positive_hops;
      st.ber_false.push_back(m->bit_error_rate);
      claimed = true;
      continue;
    }
    const double err = std::abs(m->position_s - (truth_from + m->time_s));
    const bool right = m->track == truth_track && err <= 0.5;
    if (!answered) st.wrong_first += !right, answered = true;
    if (!right) {
      ++st.wrong;
      st.ber_false.push_back(m->bit_error_rate);
      continue;
    }
    st.ber_true.push_back(m->bit_error_rate);
    if (!located) st.delays.push_back(l.time_s()), located = true;
    st.errors.push_back(err);
  }
  ++st.excerpts;
  st.located += located;
  st.false_positive_excerpts += claimed;
}

}  // namespace

int main(int argc, char** argv) {
  bench::Cli cli("bench_routines", "The song locator: locate accuracy, delay, false matches, cost");
  std::optional<std::string> data;
  double seconds = 12;
  float snr = 10;
  analysis::LocatorOptions options;
  auto& app = cli.app;
  app.add_option("--data", data, "data directory (default: the shared data)");
  app.add_option("--seconds", seconds, "seconds of each song heard");
  app.add_option("--snr", snr, "signal-to-noise ratio of the room noise, dB");
  // LocatorOptions of the same names.
  app.add_option("--max-ber", options.max_bit_error_rate, "max_bit_error_rate");
  app.add_option("--min-window", options.min_window_s, "min_window_s");
  app.add_option("--window", options.window_s, "window_s");
  app.add_option("--first-window", options.first_window_s, "first_window_s");
  app.add_option("--first-max-ber", options.first_max_bit_error_rate, "first_max_bit_error_rate");
  app.add_option("--margin", options.ambiguity_margin, "ambiguity_margin");
  app.add_option("--separation", options.ambiguity_separation_s, "ambiguity_separation_s");
  app.add_option("--phases", options.ambiguity_phases, "ambiguity_phases");
  app.add_option("--keep-lock", options.keep_lock_s, "keep_lock_s");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  const bool json = cli.json;
  cli.start(1);
  try {
    const fs::path dir = core::resolve_data_dir(data);
    const std::vector<Song> songs = load_folder(dir / "audio-examples");
    const std::vector<Song> noise = load_folder(dir / "noise");
    std::vector<analysis::ReferenceTrack> all;
    for (const Song& s : songs) all.push_back(analysis::reference_track(s.name, s.mono, kRate));

    Stats known, unknown;
    nlohmann::json per_song = nlohmann::json::array();
    for (int fold = 0; fold < 2; ++fold) {
      std::vector<analysis::ReferenceTrack> refs;
      std::vector<int> ref_of(songs.size(), -1);
      for (std::size_t i = 0; i < songs.size(); ++i)
        if (static_cast<int>(i % 2) == fold)
          ref_of[i] = static_cast<int>(refs.size()), refs.push_back(all[i]);
      for (std::size_t i = 0; i < songs.size(); ++i) {
        Stats& st = ref_of[i] >= 0 ? known : unknown;
        Stats one;
        for (double from : offsets(songs[i].seconds(), seconds)) {
          const std::vector<float> pcm = excerpt(songs[i], from, seconds, snr, 11 + i);
          stream(refs, options, pcm, ref_of[i], from, st);
          stream(refs, options, pcm, ref_of[i], from, one);
        }
        if (ref_of[i] >= 0)
          per_song.push_back({{"song", songs[i].name},
                              {"excerpts", one.excerpts},
                              {"located", one.located},
                              {"delay_s", mean(one.delays)},
                              {"error_mean_s", mean(one.errors)},
                              {"error_max_s", quantile(one.errors, 1.0)},
                              {"wrong_hops", one.wrong},
                              {"hops", one.hops}});
      }
      for (std::size_t i = 0; i < noise.size(); ++i)
        for (double from : offsets(noise[i].seconds(), std::min(seconds, noise[i].seconds() - 1)))
          stream(refs, options, excerpt(noise[i], from, seconds, 60, 5), -1, 0, unknown);
    }
    // Cost against all 17 references, and of the chromaprint pass alone (8 s window).
    Stats full;
    for (std::size_t i = 0; i < songs.size(); i += 4)
      for (double from : offsets(songs[i].seconds(), seconds))
        stream(all, options, excerpt(songs[i], from, seconds, snr, 3), static_cast<int>(i), from,
               full);
    double fingerprint_us = 0, reference_minutes = 0;
    for (const Song& x : songs) reference_minutes += x.seconds() / 60;
    {
      const std::vector<float> window =
          audio::resample(std::span(songs[0].mono).first(static_cast<std::size_t>(8 * kRate)),
                          kRate, analysis::kFingerprintRate);
      analysis::Fingerprinter f;
      std::vector<std::uint32_t> items;
      const auto t0 = std::chrono::steady_clock::now();
      for (int k = 0; k < 100; ++k) f.compute(window, items);
      fingerprint_us =
          1e4 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }
    const Stats& cost = known;
    nlohmann::json j = {
        {"seconds", seconds},
        {"snr_db", snr},
        {"songs", songs.size()},
        {"noise_clips", noise.size()},
        {"known",
         {{"excerpts", known.excerpts},
          {"located", known.located},
          {"delay_mean_s", mean(known.delays)},
          {"delay_p50_s", quantile(known.delays, 0.5)},
          {"delay_max_s", quantile(known.delays, 1.0)},
          {"wrong_first_answers", known.wrong_first},
          {"error_mean_s", mean(known.errors)},
          {"error_p95_s", quantile(known.errors, 0.95)},
          {"error_max_s", quantile(known.errors, 1.0)},
          {"hops", known.hops},
          {"wrong_hops", known.wrong},
          {"right_hops", known.errors.size()},
          {"ber_true",
           {{"p50", quantile(known.ber_true, 0.5)},
            {"p95", quantile(known.ber_true, 0.95)},
            {"p99", quantile(known.ber_true, 0.99)},
            {"max", quantile(known.ber_true, 1.0)}}}}},
        {"unknown",
         {{"excerpts", unknown.excerpts},
          {"false_positive_excerpts", unknown.false_positive_excerpts},
          {"hops", unknown.hops},
          {"false_positive_hops", unknown.false_positive_hops},
          {"ber_false",
           {{"min", quantile(unknown.ber_false, 0.0)},
            {"p01", quantile(unknown.ber_false, 0.01)},
            {"p05", quantile(unknown.ber_false, 0.05)},
            {"p50", quantile(unknown.ber_false, 0.5)}}}}},
        {"max_bit_error_rate", options.max_bit_error_rate},
        {"window_s", options.window_s},
        {"cost",
         {{"references", songs.size() / 2},
          {"us_per_match", 1e6 * cost.match_seconds / std::max(1, cost.matches)},
          {"matches", cost.matches},
          {"all_references", songs.size()},
          {"all_reference_minutes", reference_minutes},
          {"us_per_match_all", 1e6 * full.match_seconds / std::max(1, full.matches)},
          {"us_fingerprint_8s", fingerprint_us}}},
        {"per_song", per_song}};
    if (json) {
      cli.write_json(std::move(j), 1);
      return 0;
    }
    std::printf(
        "song locator: %zu songs, %zu noise clips; %.0f s excerpts at half level, white noise %.0f "
        "dB below\n",
        songs.size(), noise.size(), seconds, snr);
    std::printf("%-48s %9s %8s %9s %9s %6s\n", "known song (as reference)", "located", "delay s",
                "err mean", "err max", "wrong");
    for (const auto& s : per_song)
      std::printf("%-48s %5d/%-3d %8.2f %9.3f %9.3f %3d/%d\n", s["song"].get<std::string>().c_str(),
                  s["located"].get<int>(), s["excerpts"].get<int>(), s["delay_s"].get<double>(),
                  s["error_mean_s"].get<double>(), s["error_max_s"].get<double>(),
                  s["wrong_hops"].get<int>(), s["hops"].get<int>());
    std::printf(
        "known:   %d/%d excerpts located, delay mean %.2f s (median %.2f, max %.2f), error mean "
        "%.3f s, p95 %.3f s, right hops %zu/%d, wrong hops %d, wrong first answers %d\n",
        known.located, known.excerpts, mean(known.delays), quantile(known.delays, 0.5),
        quantile(known.delays, 1.0), mean(known.errors), quantile(known.errors, 0.95),
        known.errors.size(), known.hops, known.wrong, known.wrong_first);
    std::printf("unknown: %d/%d excerpts ever matched, %d/%d hops\n",
                unknown.false_positive_excerpts, unknown.excerpts, unknown.false_positive_hops,
                unknown.hops);
    std::printf(
        "cost:    %.0f us per match against %zu references (%d matches), %.0f us against all %zu "
        "(%.1f min); the chromaprint pass over 8 s alone %.0f us\n",
        1e6 * cost.match_seconds / std::max(1, cost.matches), songs.size() / 2, cost.matches,
        1e6 * full.match_seconds / std::max(1, full.matches), songs.size(), reference_minutes,
        fingerprint_us);
  } catch (const Error& e) {
    std::cerr << "bench_routines: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

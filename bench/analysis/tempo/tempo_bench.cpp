// bench_tempo: the analyzer's tempo against its peers on the audio corpus
// (scripts/make_audio_corpus.sh, docs/audio-corpus.md), per 3 s window at every 0.3 s hop and
// per track. Peers: aubio (libaubio, in process), QM-DSP TempoTrackV2 (in process), the Vamp SDK
// example fixedtempo (in process, through the host SDK), bpm-tools and soundstretch (one process
// per window), essentia.js RhythmExtractor2013 / PercivalBpmEstimator (one node process per track).
//
//   bench_tempo [--corpus DIR] [--split heldout|train|all] [--json] [--limit N] [--no-ours]
//               [--peers LIST] [--cli-stride N] [--essentia-stride N] [--jobs N] [--models DIR]
//
// Truth for the window [t-3, t] is the labelled tempo at t; a window is skipped unless it lies
// inside the music (onset..offset) and the tempo everywhere in it is within 4 % of the truth
// (so windows that straddle a tempo change are skipped). Per track: only items with one tempo.
#include <aubio/aubio.h>
#include <qm-dsp/dsp/onsets/DetectionFunction.h>
#include <qm-dsp/dsp/tempotracking/TempoTrackV2.h>
#include <time.h>
#include <unistd.h>
#include <vamp-hostsdk/PluginLoader.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "analysis/tempo_steps.hpp"
#include "common/harness.hpp"
#include "dancecraft/audio/audio_buffer.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/audio/resample.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"
#ifndef DANCECRAFT_BENCH_NO_OURS
#include "dancecraft/analysis/analyzer.hpp"
#include "dancecraft/analysis_train/corpus.hpp"
#endif

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

constexpr double kRate = 44100.0;  // every peer gets the track at 44.1 kHz mono
constexpr double kWin = 3.0;
constexpr double kHop = 0.3;
constexpr double kTol = 0.04;

double thread_cpu_us() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e6 + ts.tv_nsec / 1e3;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double bpm_from_beats(const std::vector<double>& beats_s) {
  std::vector<double> ibi;
  for (std::size_t i = 1; i < beats_s.size(); ++i)
    if (beats_s[i] > beats_s[i - 1]) ibi.push_back(beats_s[i] - beats_s[i - 1]);
  const double m = median(ibi);
  return m > 0 ? 60.0 / m : 0.0;
}

using dancecraft::analysis::tempo_acc1;
using dancecraft::analysis::tempo_acc2;

// ------------------------------------------------------------------ corpus
struct Track {
  std::string id, path, group, split, kind;
  std::vector<std::pair<double, double>> tempo_map;  // (time_s, bpm)
  double onset = 0, offset = 0;
};

double tempo_at(const Track& t, double s) {
  double b = t.tempo_map.front().second;
  for (auto& [ts, bpm] : t.tempo_map)
    if (ts <= s + 1e-9) b = bpm;
  return b;
}

// The window [end-3, end] is evaluated iff it lies in the music and every tempo in force in it
// is within the tolerance of the truth at its end.
std::optional<double> window_truth(const Track& t, double end) {
  if (end - kWin < t.onset - 1e-6 || end > t.offset + 1e-6) return std::nullopt;
  const double truth = tempo_at(t, end);
  if (std::abs(tempo_at(t, end - kWin) - truth) > kTol * truth) return std::nullopt;
  for (auto& [ts, bpm] : t.tempo_map)
    if (ts > end - kWin && ts < end && std::abs(bpm - truth) > kTol * truth) return std::nullopt;
  return truth;
}

// Seconds from each sudden step until `est(hop time)` follows it (tempo_steps.hpp); a step never
// followed gives the time to the next step or the music's end, and counts in `never`. Every hop
// after the step is read, not only the scored windows (those that straddle the step are
// skipped there).
template <class Est>
void step_reactions(const Track& t, Est&& est, std::vector<double>& delays, long& never) {
  const auto steps = dancecraft::bench::sudden_steps(t.tempo_map);
  for (std::size_t s = 0; s < steps.size(); ++s) {
    const double t0 = steps[s].first;
    const double t1 = s + 1 < steps.size() ? steps[s + 1].first : t.offset;
    std::vector<std::pair<double, double>> series;
    for (int k = static_cast<int>(std::ceil(t0 / kHop - 1e-9)); k * kHop < t1 - 1e-9; ++k)
      series.push_back({k * kHop, est(k * kHop)});
    // From the first hop read (it may sit a rounding error before t0), timed from t0.
    double found = -1;
    if (!series.empty()) {
      const double start = series.front().first;
      found = dancecraft::bench::followed_after(series, start, t1, steps[s].second, kHop);
      if (found >= 0) found += start - t0;
    }
    if (found < 0) {
      ++never;
      found = t1 - t0;
    }
    delays.push_back(found);
  }
}

std::string group_of(const json& e) {
  const std::string src = e.value("source", "");
  if (e.value("kind", "") == "mix") return "mix/" + e.value("mix", "");
  if (src == "mma")
    return e.contains("tempo_change") && e["tempo_change"] != "none" ? "mma-change" : "mma";
  if (src == "openmsx") return "openmsx";
  if (src.rfind("shared", 0) == 0) return "shared";
  return src;
}

std::vector<Track> load_corpus(const fs::path& dir, const std::string& split) {
  std::ifstream in(dir / "manifest.json");
  if (!in)
    throw dancecraft::Error((dir / "manifest.json").string() +
                            ": cannot open (run scripts/make_audio_corpus.sh)");
  json m = json::parse(in);
  std::vector<Track> out;
  for (auto& e : m.at("items")) {
    const std::string kind = e.value("kind", "");
    if (kind != "music" && kind != "mix") continue;
    if (!e.contains("tempo_bpm") || e["tempo_bpm"].is_null()) continue;
    if (split != "all" && e.value("split", "") != split) continue;
    Track t;
    t.id = e.at("id");
    t.kind = kind;
    fs::path p = e.at("path").get<std::string>();
    t.path = (p.is_absolute() ? p : dir / p).string();
    t.split = e.value("split", "");
    t.group = group_of(e);
    if (e["tempo_bpm"].is_number()) {
      t.tempo_map.push_back({0.0, e["tempo_bpm"].get<double>()});
    } else {
      for (auto& seg : e["tempo_bpm"])
        t.tempo_map.push_back({seg[0].get<double>(), seg[1].get<double>()});
    }
    t.onset = e.value("onset_s", 0.0);
    t.offset = e.contains("offset_s") && e["offset_s"].is_number() ? e["offset_s"].get<double>()
                                                                   : e.value("duration_s", 0.0);
    out.push_back(std::move(t));
  }
  return out;
}

// ------------------------------------------------------------------ in-process peers
double aubio_window(const float* x, std::size_t n) {
  const uint_t hop = 512, win = 1024;
  aubio_tempo_t* o = new_aubio_tempo("default", win, hop, static_cast<uint_t>(kRate));
  fvec_t* in = new_fvec(hop);
  fvec_t* out = new_fvec(2);
  for (std::size_t i = 0; i + hop <= n; i += hop) {
    std::copy(x + i, x + i + hop, in->data);
    aubio_tempo_do(o, in, out);
  }
  const double bpm = aubio_tempo_get_bpm(o);
  del_fvec(in);
  del_fvec(out);
  del_aubio_tempo(o);
  return bpm;
}

// Whole track: median inter-beat interval of the beats aubio reports (as `aubio tempo` does).
double aubio_track(const float* x, std::size_t n) {
  const uint_t hop = 512, win = 1024;
  aubio_tempo_t* o = new_aubio_tempo("default", win, hop, static_cast<uint_t>(kRate));
  fvec_t* in = new_fvec(hop);
  fvec_t* out = new_fvec(2);
  std::vector<double> beats;
  for (std::size_t i = 0; i + hop <= n; i += hop) {
    std::copy(x + i, x + i + hop, in->data);
    aubio_tempo_do(o, in, out);
    if (out->data[0] != 0) beats.push_back(aubio_tempo_get_last_s(o));
  }
  double bpm = bpm_from_beats(beats);
  if (bpm <= 0) bpm = aubio_tempo_get_bpm(o);
  del_fvec(in);
  del_fvec(out);
  del_aubio_tempo(o);
  return bpm;
}

// aubio as a live beat tracker: one aubio_tempo over the whole signal, hop by hop; at each
// time in `at_s` (ascending) the next beat it would predict (its last beat advanced by its
// period past that time), or NaN before it has a beat.
std::vector<double> aubio_next_beats(const float* x, std::size_t n,
                                     const std::vector<double>& at_s) {
  const uint_t hop = 512, win = 1024;
  aubio_tempo_t* o = new_aubio_tempo("default", win, hop, static_cast<uint_t>(kRate));
  fvec_t* in = new_fvec(hop);
  fvec_t* out = new_fvec(2);
  std::vector<double> next;
  std::size_t i = 0;
  double last = -1;
  for (double t : at_s) {
    for (; i + hop <= n && static_cast<double>(i + hop) / kRate <= t + 1e-9; i += hop) {
      std::copy(x + i, x + i + hop, in->data);
      aubio_tempo_do(o, in, out);
      if (out->data[0] != 0) last = aubio_tempo_get_last_s(o);
    }
    const double bpm = aubio_tempo_get_bpm(o);
    if (last < 0 || !(bpm > 0)) {
      next.push_back(std::nan(""));
      continue;
    }
    const double period = 60.0 / bpm;
    next.push_back(last + period * std::max(1.0, std::ceil((t - last) / period)));
  }
  del_fvec(in);
  del_fvec(out);
  del_aubio_tempo(o);
  return next;
}

// QM-DSP as in the QM Vamp bar-beat tracker: complex-domain DF (step 512, frame 1024 at
// 44.1 kHz), the first 2 DF values dropped, TempoTrackV2 beat period and beats, tempo =
// 60 / median inter-beat interval. TempoTrackV2 needs at least a 512-value DF (6 s): a 3 s
// window's DF is zero-padded to 1024 values and only beats inside the real part count.
double qm_tempo(const float* x, std::size_t n) {
  const int step = 512, frame = 1024;
  DFConfig cfg{};
  cfg.stepSize = step;
  cfg.frameLength = frame;
  cfg.DFType = DF_COMPLEXSD;
  cfg.dbRise = 3;
  cfg.adaptiveWhitening = false;
  cfg.whiteningRelaxCoeff = -1;
  cfg.whiteningFloor = -1;
  DetectionFunction dfn(cfg);
  std::vector<double> buf(frame);
  std::vector<double> df;
  for (std::size_t i = 0; i + frame <= n; i += step) {
    for (int j = 0; j < frame; ++j) buf[j] = x[i + j];
    df.push_back(dfn.processTimeDomain(buf.data()));
  }
  if (df.size() < 8) return 0;
  df.erase(df.begin(), df.begin() + 2);
  const std::size_t real = df.size();
  if (df.size() < 1024) df.resize(1024, 0.0);
  TempoTrackV2 tt(static_cast<float>(kRate), step);
  std::vector<double> period(df.size()), tempi, beats;  // the tracker writes into a sized vector
  tt.calculateBeatPeriod(df, period, tempi, 120.0, false);
  if (period.empty()) return 0;
  tt.calculateBeats(df, period, beats);
  std::vector<double> bs;
  for (double b : beats)
    if (b < static_cast<double>(real)) bs.push_back(b * step / kRate);
  double bpm = bs.size() >= 3 ? bpm_from_beats(bs) : 0.0;
  if (bpm <= 0 && !tempi.empty()) bpm = tempi.front();
  return bpm;
}

struct VampTempo {
  std::unique_ptr<Vamp::Plugin> plugin;
  std::size_t block = 0, step = 0;
  VampTempo() {
    if (!std::getenv("VAMP_PATH"))
      setenv("VAMP_PATH", "/usr/lib/x86_64-linux-gnu/vamp:/usr/lib/vamp:/usr/local/lib/vamp", 0);
    auto* loader = Vamp::HostExt::PluginLoader::getInstance();
    auto key = loader->composePluginKey("vamp-example-plugins", "fixedtempo");
    plugin.reset(loader->loadPlugin(key, static_cast<float>(kRate),
                                    Vamp::HostExt::PluginLoader::ADAPT_ALL_SAFE));
    if (!plugin) return;
    block = plugin->getPreferredBlockSize();
    step = plugin->getPreferredStepSize();
    if (block == 0) block = 1024;
    if (step == 0) step = block;
    if (!plugin->initialise(1, step, block)) plugin.reset();
  }
  double run(const float* x, std::size_t n) {
    if (!plugin) return 0;
    plugin->reset();
    std::vector<float> buf(block);
    Vamp::Plugin::FeatureSet fs;
    auto collect = [&](const Vamp::Plugin::FeatureSet& f) {
      for (auto& [k, v] : f) fs[k].insert(fs[k].end(), v.begin(), v.end());
    };
    for (std::size_t i = 0; i < n; i += step) {
      std::fill(buf.begin(), buf.end(), 0.f);
      std::copy(x + i, x + std::min(n, i + block), buf.begin());
      const float* ch[1] = {buf.data()};
      collect(plugin->process(
          ch, Vamp::RealTime::frame2RealTime(static_cast<long>(i), static_cast<unsigned>(kRate))));
    }
    collect(plugin->getRemainingFeatures());
    auto it = fs.find(0);
    if (it == fs.end() || it->second.empty() || it->second.front().values.empty()) return 0;
    return it->second.front().values.front();
  }
};

// ------------------------------------------------------------------ process peers
struct Proc {
  std::string out;
  double wall_ms = 0;
  int rc = 0;
};

Proc run_cmd(const std::string& cmd) {
  Proc p;
  const auto t0 = std::chrono::steady_clock::now();
  FILE* f = popen((cmd + " 2>&1").c_str(), "r");
  if (!f) {
    p.rc = -1;
    return p;
  }
  std::array<char, 4096> b{};
  std::size_t k;
  while ((k = fread(b.data(), 1, b.size(), f)) > 0) p.out.append(b.data(), k);
  p.rc = pclose(f);
  p.wall_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  return p;
}

std::string sh_quote(const std::string& s) {
  std::string r = "'";
  for (char c : s) r += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return r + "'";
}

void write_wav16(const fs::path& p, const float* x, std::size_t n) {
  std::ofstream o(p, std::ios::binary);
  auto u32 = [&](uint32_t v) { o.write(reinterpret_cast<const char*>(&v), 4); };
  auto u16 = [&](uint16_t v) { o.write(reinterpret_cast<const char*>(&v), 2); };
  const uint32_t rate = static_cast<uint32_t>(kRate);
  o.write("RIFF", 4);
  u32(static_cast<uint32_t>(36 + n * 2));
  o.write("WAVEfmt ", 8);
  u32(16);
  u16(1);
  u16(1);
  u32(rate);
  u32(rate * 2);
  u16(2);
  u16(16);
  o.write("data", 4);
  u32(static_cast<uint32_t>(n * 2));
  std::vector<int16_t> s(n);
  for (std::size_t i = 0; i < n; ++i)
    s[i] = static_cast<int16_t>(std::lround(std::clamp(x[i], -1.f, 1.f) * 32767.f));
  o.write(reinterpret_cast<const char*>(s.data()), static_cast<std::streamsize>(n * 2));
}

// The same samples as raw float32 beside the WAV (name.f32), for bpm-tools.
void write_f32(const fs::path& wav, const float* x, std::size_t n) {
  fs::path raw = wav;
  raw.replace_extension(".f32");
  std::ofstream(raw, std::ios::binary)
      .write(reinterpret_cast<const char*>(x), static_cast<std::streamsize>(n * sizeof(float)));
}

double parse_number_after(const std::string& s, const std::string& key) {
  auto pos = s.find(key);
  if (pos == std::string::npos) return 0;
  return std::atof(s.c_str() + pos + key.size());
}

// bpm reads raw 44.1 kHz float32 on stdin (what `sox in.wav -t raw -r 44100 -e float -c 1 -`
// gives).
double bpm_tools(const fs::path& wav, double* ms) {
  fs::path raw = wav;
  raw.replace_extension(".f32");
  auto p = run_cmd("bpm -m 60 -x 200 < " + sh_quote(raw.string()));
  *ms = p.wall_ms;
  return std::atof(p.out.c_str());
}

double soundstretch(const fs::path& wav, double* ms) {
  auto p = run_cmd("soundstretch " + sh_quote(wav.string()) + " -bpm");
  *ms = p.wall_ms;
  return parse_number_after(p.out, "Detected BPM rate");
}

// ------------------------------------------------------------------ methods and results
struct Score {
  long n = 0, a1 = 0, a2 = 0;
  void add(double est, double truth) {
    ++n;
    a1 += tempo_acc1(est, truth);
    a2 += tempo_acc2(est, truth);
  }
  json to_json() const {
    return {{"n", n}, {"acc1", n ? double(a1) / n : 0.0}, {"acc2", n ? double(a2) / n : 0.0}};
  }
};

struct MethodResult {
  std::string name;
  bool process = false;  // cost is wall ms per window of a process, not CPU us per hop
  int stride = 1;
  Score win, track;
  std::map<std::string, Score> win_by_group;
  double cost_sum = 0;
  long cost_n = 0;
  long no_estimate = 0;
  // The analyzer's predicted next beat (ours only) on mma grooves of one tempo, whose beats are
  // the MIDI grid from the music's onset: hops scored, hits within kBeatTol of a beat, hits
  // on the off-beat (half a period away), and the signed errors of the hits.
  long beat_n = 0, beat_hit = 0, beat_off = 0;
  std::vector<double> step_delays;  // sudden tempo steps: seconds until followed (step_reactions)
  long steps_never = 0;
  std::vector<double> beat_err;
};

// The usual beat-tracking tolerance (MIREX F-measure window).
constexpr double kBeatTol = 0.07;

// A predicted next beat against a one-tempo groove's beat grid from its onset: the signed
// distance to the nearest grid beat, NaN when there is no prediction (next_s < 0 or NaN).
double grid_error(const Track& t, double next_s) {
  if (!(next_s >= 0)) return std::nan("");
  const double period = 60.0 / t.tempo_map.front().second;
  return next_s - (t.onset + std::round((next_s - t.onset) / period) * period);
}

struct Options {
  fs::path corpus;
  std::string split = "heldout";
  bool json_out = false;
  long limit = -1;
  bool ours = true;
  std::vector<std::string> peers = {"aubio",        "qm",       "vamp-fixedtempo", "bpm-tools",
                                    "soundstretch", "essentia", "ours-1model",     "ours-beatnet"};
  int cli_stride = 5;  // process peers: every 5th hop (1.5 s)
  int essentia_stride =
      20;  // essentia.js: every 20th hop (6 s); RhythmExtractor2013 costs ~0.5 s per window
  int jobs = 2;
  std::optional<std::string> models;
  std::optional<bool> tempo_octave;  // override AnalyzerOptions::tempo_octave
};

bool has(const std::vector<std::string>& v, const std::string& s) {
  return std::find(v.begin(), v.end(), s) != v.end();
}

struct Bench {
  Options opt;
  std::vector<std::string> names;
  std::map<std::string, MethodResult> res;
  std::mutex mu;
  fs::path essentia_script, node_modules;
  bool essentia_ok = false;
#ifndef DANCECRAFT_BENCH_NO_OURS
  std::shared_ptr<const dancecraft::analysis::AnalyzerModels> models;
#endif

  void add_method(const std::string& n, bool process, int stride) {
    names.push_back(n);
    auto& r = res[n];
    r.name = n;
    r.process = process;
    r.stride = stride;
  }

  // Per-track evaluation; results merged under the mutex at the end.
  struct Local {
    std::map<std::string, std::vector<std::pair<double, double>>> win;  // method -> (est, truth)
    std::map<std::string, std::vector<double>> cost;
    std::map<std::string, double> track_est;
    std::map<std::string, std::vector<double>>
        next_beat_err;  // method -> signed error per scored hop (nan: none)
    std::map<std::string, std::pair<std::vector<double>, long>>
        steps;  // method -> step delays, never followed
  };

  void merge(const Track& t, const Local& l) {
    std::lock_guard lk(mu);
    const bool single = t.tempo_map.size() == 1;
    for (auto& [m, v] : l.win) {
      auto& r = res[m];
      for (auto& [est, truth] : v) {
        r.win.add(est, truth);
        r.win_by_group[t.group].add(est, truth);
        r.no_estimate += est <= 0;
      }
    }
    for (auto& [m, v] : l.cost) {
      for (double c : v) res[m].cost_sum += c;
      res[m].cost_n += static_cast<long>(v.size());
    }
    if (single)
      for (auto& [m, est] : l.track_est) res[m].track.add(est, t.tempo_map.front().second);
    for (auto& [m, v] : l.steps) {
      res[m].step_delays.insert(res[m].step_delays.end(), v.first.begin(), v.first.end());
      res[m].steps_never += v.second;
    }
    for (auto& [m, v] : l.next_beat_err) {
      auto& r = res[m];
      const double period = 60.0 / t.tempo_map.front().second;
      for (double e : v) {
        ++r.beat_n;
        if (std::isnan(e)) continue;
        if (std::abs(e) <= kBeatTol) {
          ++r.beat_hit;
          r.beat_err.push_back(e);
        } else if (std::abs(std::abs(e) - period / 2) <= kBeatTol) {
          ++r.beat_off;
        }
      }
    }
  }

  void run_track(const Track& t, const fs::path& tmp) {
    Local l;
    const auto buf = dancecraft::audio::decode_file(t.path);
    const auto mono = dancecraft::audio::to_mono(buf);
    const std::vector<float> x = dancecraft::audio::resample(mono, buf.sample_rate, kRate);
    const double dur = static_cast<double>(x.size()) / kRate;
    std::vector<std::pair<int, double>> wins;  // (hop index, truth)
    for (int k = static_cast<int>(std::ceil(kWin / kHop - 1e-9)); k * kHop <= dur + 1e-9; ++k)
      if (auto tr = window_truth(t, k * kHop)) wins.push_back({k, *tr});
    auto range = [&](double a, double b) {
      std::size_t s = static_cast<std::size_t>(std::max(0.0, std::round(a * kRate)));
      std::size_t e = std::min(x.size(), static_cast<std::size_t>(std::round(b * kRate)));
      return std::pair{s, std::max(s, e)};
    };
    const auto [seg0, seg1] = range(t.onset, t.offset);
    const bool single = t.tempo_map.size() == 1;

#ifndef DANCECRAFT_BENCH_NO_OURS
    // "ours", and as peers the same analyzer on BeatNet model 1 alone with the kick and bass
    // onsets (ours-1model) and without them (ours-beatnet, the default before 2026-12-18
    // evening), to show what the ensemble and the onsets add.
    for (const char* name : {"ours", "ours-1model", "ours-beatnet"}) {
      const std::string n = name;
      if (!opt.ours || (n != "ours" && !has(opt.peers, n))) continue;
      dancecraft::analysis::AnalyzerOptions aopt;
      if (opt.tempo_octave) aopt.tempo_octave = *opt.tempo_octave;
      if (n != "ours") aopt.beatnet_ensemble = false;
      if (n == "ours-beatnet") aopt.bass_onsets.kick_weight = aopt.bass_onsets.bass_weight = 0.f;
      auto ds = dancecraft::analysis::analyze_file(t.path, models, aopt);
      std::vector<double> hop_tempi;
      for (auto& [k, truth] : wins) {
        const double te = k * kHop;
        const dancecraft::analysis::Descriptor* best = nullptr;
        for (auto& d : ds)
          if (std::abs(d.time_s - te) < 0.151 &&
              (!best || std::abs(d.time_s - te) < std::abs(best->time_s - te)))
            best = &d;
        l.win[name].push_back({best ? best->tempo_bpm : 0.0, truth});
      }
      for (auto& d : ds) {
        l.cost[name].push_back(d.cost_us);
        if (d.time_s >= t.onset + kWin - 1e-6 && d.time_s <= t.offset + 1e-6 && d.tempo_bpm > 0)
          hop_tempi.push_back(d.tempo_bpm);
      }
      l.track_est[name] = median(hop_tempi);
      if (!dancecraft::bench::sudden_steps(t.tempo_map).empty()) {
        auto& [delays, never] = l.steps[name];
        step_reactions(
            t,
            [&](double te) {
              for (auto& d : ds)
                if (std::abs(d.time_s - te) < 0.151) return static_cast<double>(d.tempo_bpm);
              return 0.0;
            },
            delays, never);
      }
      // Beats: mma grooves of one tempo start on a beat at their onset.
      if (t.group == "mma" && single) {
        const double period = 60.0 / t.tempo_map.front().second;
        auto& errs = l.next_beat_err[name];
        for (auto& d : ds)
          if (d.time_s >= t.onset + kWin - 1e-6 && d.time_s <= t.offset - period)
            errs.push_back(grid_error(t, d.next_beat_s));
      }
    }
#endif
    VampTempo vamp;
    if (has(opt.peers, "vamp-fixedtempo") && !vamp.plugin) {
      std::lock_guard lk(mu);
      std::cerr << "bench_tempo: vamp-example-plugins:fixedtempo not found (VAMP_PATH)\n";
    }
    // in-process peers: every window from scratch, thread CPU time per call
    auto inproc = [&](const std::string& name, auto fn, auto whole) {
      if (!has(opt.peers, name)) return;
      for (auto& [k, truth] : wins) {
        auto [s, e] = range(k * kHop - kWin, k * kHop);
        const double c0 = thread_cpu_us();
        const double est = fn(x.data() + s, e - s);
        l.cost[name].push_back(thread_cpu_us() - c0);
        l.win[name].push_back({est, truth});
      }
      if (single) l.track_est[name] = whole(x.data() + seg0, seg1 - seg0);
      if (!dancecraft::bench::sudden_steps(t.tempo_map)
               .empty()) {  // each hop's window from scratch, as above
        auto& [delays, never] = l.steps[name];
        step_reactions(
            t,
            [&](double te) {
              auto [s, e] = range(te - kWin, te);
              return fn(x.data() + s, e - s);
            },
            delays, never);
      }
    };
    inproc("aubio", aubio_window, aubio_track);
    // aubio's beats, as a live tracker (the tempo rows above restart it on every window).
    if (has(opt.peers, "aubio") && t.group == "mma" && single) {
      const double period = 60.0 / t.tempo_map.front().second;
      std::vector<double> at;
      for (int k = 1; k * kHop <= dur + 1e-9; ++k)
        if (k * kHop >= t.onset + kWin - 1e-6 && k * kHop <= t.offset - period)
          at.push_back(k * kHop);
      auto& errs = l.next_beat_err["aubio"];
      for (double nb : aubio_next_beats(x.data(), x.size(), at)) errs.push_back(grid_error(t, nb));
    }
    inproc("qm", qm_tempo, qm_tempo);
    if (vamp.plugin) {
      auto f = [&](const float* p, std::size_t n) { return vamp.run(p, n); };
      inproc("vamp-fixedtempo", f, f);
    }
    // process peers: a temporary WAV per window, every cli_stride-th window
    auto cli = [&](const std::string& name, double (*fn)(const fs::path&, double*)) {
      if (!has(opt.peers, name)) return;
      const fs::path w = tmp / "window.wav";
      for (std::size_t i = 0; i < wins.size(); ++i) {
        if (wins[i].first % opt.cli_stride != 0) continue;
        auto [s, e] = range(wins[i].first * kHop - kWin, wins[i].first * kHop);
        write_wav16(w, x.data() + s, e - s);
        write_f32(w, x.data() + s, e - s);
        double ms = 0;
        const double est = fn(w, &ms);
        l.cost[name].push_back(ms);
        l.win[name].push_back({est, wins[i].second});
      }
      if (single) {
        write_wav16(w, x.data() + seg0, seg1 - seg0);
        write_f32(w, x.data() + seg0, seg1 - seg0);
        double ms = 0;
        l.track_est[name] = fn(w, &ms);
      }
    };
    cli("bpm-tools", bpm_tools);
    cli("soundstretch", soundstretch);
    if (has(opt.peers, "essentia") && essentia_ok) {
      const fs::path sig = tmp / "signal.f32";
      {
        std::ofstream o(sig, std::ios::binary);
        o.write(reinterpret_cast<const char*>(x.data()),
                static_cast<std::streamsize>(x.size() * sizeof(float)));
      }
      std::ostringstream req;
      std::vector<double> truths;
      for (auto& [k, truth] : wins) {
        if (k % opt.essentia_stride != 0) continue;
        auto [s, e] = range(k * kHop - kWin, k * kHop);
        req << s << ':' << e << '\n';
        truths.push_back(truth);
      }
      if (single) req << seg0 << ':' << seg1 << '\n';
      const fs::path rq = tmp / "requests.txt";
      std::ofstream(rq) << req.str();
      auto p = run_cmd("NODE_PATH=" + sh_quote(node_modules.string()) + " node " +
                       sh_quote(essentia_script.string()) + " " + sh_quote(sig.string()) +
                       " 44100 - < " + sh_quote(rq.string()));
      std::istringstream lines(p.out);
      std::string line;
      std::size_t i = 0;
      while (std::getline(lines, line)) {
        if (line.empty() || line[0] != '{') continue;
        json j = json::parse(line, nullptr, false);
        if (j.is_discarded()) continue;
        const double r = j.value("rhythm", 0.0), pc = j.value("percival", 0.0);
        if (i < truths.size()) {
          l.win["essentia-rhythm2013"].push_back({r, truths[i]});
          l.win["essentia-percival"].push_back({pc, truths[i]});
          l.cost["essentia-rhythm2013"].push_back(j.value("us_rhythm", 0.0));
          l.cost["essentia-percival"].push_back(j.value("us_percival", 0.0));
        } else if (single) {
          l.track_est["essentia-rhythm2013"] = r;
          l.track_est["essentia-percival"] = pc;
        }
        ++i;
      }
      if (i == 0) {
        std::lock_guard lk(mu);
        std::cerr << "bench_tempo: essentia.js gave no output for " << t.id << ": "
                  << p.out.substr(0, 300) << "\n";
      }
    }
    merge(t, l);
  }
};

}  // namespace

int main(int argc, char** argv) {
  Bench b;
  Options& o = b.opt;
  o.corpus = DANCECRAFT_BENCH_CORPUS;
  dancecraft::bench::Cli cli("bench_tempo", "The analyzer's tempo against its peers on the corpus");
  std::string corpus = o.corpus.string(), peers;
  bool no_ours = false;
  auto& app = cli.app;
  app.add_option("--corpus", corpus, "audio corpus directory");
  app.add_option("--split", o.split, "heldout, train or all");
  app.add_option("--limit", o.limit, "the first N items only");
  app.add_flag("--no-ours", no_ours, "the peers alone");
  app.add_option("--peers", peers,
                 "aubio,qm,vamp-fixedtempo,bpm-tools,soundstretch,essentia,ours-1model,"
                 "ours-beatnet, or none");
  app.add_option("--cli-stride", o.cli_stride, "process peers: every Nth hop");
  app.add_option("--essentia-stride", o.essentia_stride, "essentia.js: every Nth hop");
  app.add_option("--jobs", o.jobs, "worker threads");
  app.add_option("--models", o.models, "models directory");
  app.add_flag_callback(
      "--tempo-octave", [&] { o.tempo_octave = true; }, "the tempo-octave corrector on");
  app.add_flag_callback(
      "--no-tempo-octave", [&] { o.tempo_octave = false; }, "the tempo-octave corrector off");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  o.corpus = corpus;
  o.json_out = cli.json;
  if (no_ours) o.ours = false;
  o.cli_stride = std::max(1, o.cli_stride);
  o.essentia_stride = std::max(1, o.essentia_stride);
  o.jobs = std::max(1, o.jobs);
  if (app.count("--peers")) {
    o.peers.clear();
    std::stringstream ss(peers);
    std::string p;
    while (std::getline(ss, p, ','))
      if (p != "none") o.peers.push_back(p);
  }
  cli.start(static_cast<unsigned>(o.jobs));
  try {
    if (o.split != "heldout" && o.split != "train" && o.split != "all")
      throw dancecraft::Error("--split must be heldout, train or all");
#ifdef DANCECRAFT_BENCH_NO_OURS
    o.ours = false;
#endif
    auto tracks = load_corpus(o.corpus, o.split);
    if (o.limit >= 0 && static_cast<long>(tracks.size()) > o.limit)
      tracks.resize(static_cast<std::size_t>(o.limit));
    if (tracks.empty())
      throw dancecraft::Error("no tempo-labelled items in " + o.corpus.string() + " for split " +
                              o.split);

    if (o.ours) {
#ifndef DANCECRAFT_BENCH_NO_OURS
      b.models = dancecraft::analysis::load_analyzer_models(
          dancecraft::core::resolve_models_dir(o.models));
#endif
      b.add_method("ours", false, 1);
      if (has(o.peers, "ours-1model")) b.add_method("ours-1model", false, 1);
      if (has(o.peers, "ours-beatnet")) b.add_method("ours-beatnet", false, 1);
    }
    if (has(o.peers, "aubio")) b.add_method("aubio", false, 1);
    if (has(o.peers, "qm")) b.add_method("qm", false, 1);
    if (has(o.peers, "vamp-fixedtempo")) b.add_method("vamp-fixedtempo", false, 1);
    if (has(o.peers, "bpm-tools")) b.add_method("bpm-tools", true, o.cli_stride);
    if (has(o.peers, "soundstretch")) b.add_method("soundstretch", true, o.cli_stride);
    if (has(o.peers, "essentia")) {
      b.essentia_script = DANCECRAFT_BENCH_ESSENTIA_SCRIPT;
      b.node_modules = DANCECRAFT_BENCH_NODE_MODULES;
      b.essentia_ok =
          fs::exists(b.node_modules / "essentia.js") && run_cmd("node --version").rc == 0;
      if (!b.essentia_ok)
        std::cerr << "bench_tempo: essentia.js not installed in " << b.node_modules.string()
                  << " (run bench/analysis/tempo/setup_essentia.sh): skipped\n";
      else {
        b.add_method("essentia-rhythm2013", true, o.essentia_stride);
        b.add_method("essentia-percival", true, o.essentia_stride);
      }
    }

    double audio_s = 0;
    std::atomic<std::size_t> next{0}, done{0};
    std::mutex err_mu;
    std::vector<std::string> failed;
    const auto t0 = std::chrono::steady_clock::now();
    std::cerr << "bench_tempo: " << tracks.size() << " tempo-labelled items (" << o.split << ") in "
              << o.corpus.string() << ", " << o.jobs << " jobs\n";
    auto worker = [&](int id) {
      const fs::path tmp =
          fs::temp_directory_path() /
          ("dancecraft_bench_tempo_" + std::to_string(getpid()) + "_" + std::to_string(id));
      fs::create_directories(tmp);
      for (std::size_t i; (i = next++) < tracks.size();) {
        try {
          b.run_track(tracks[i], tmp);
        } catch (const std::exception& e) {
          std::lock_guard lk(err_mu);
          failed.push_back(tracks[i].id + ": " + e.what());
        }
        const std::size_t d = ++done;
        const double el =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
        std::lock_guard lk(err_mu);
        std::cerr << "[" << d << "/" << tracks.size() << "] " << tracks[i].id << "  ("
                  << static_cast<int>(el) << " s)\n";
      }
      fs::remove_all(tmp);
    };
    std::vector<std::thread> th;
    for (int j = 0; j < o.jobs; ++j) th.emplace_back(worker, j);
    for (auto& t : th) t.join();
    for (auto& t : tracks) audio_s += t.offset - t.onset;
    for (auto& f : failed) std::cerr << "bench_tempo: FAILED " << f << "\n";

    const double wall =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::set<std::string> groups;
    for (auto& t : tracks) groups.insert(t.group);
    if (o.json_out) {
      json j;
      j["corpus"] = o.corpus.string();
      j["split"] = o.split;
      j["tracks"] = tracks.size();
      j["music_minutes"] = audio_s / 60;
      j["tolerance"] = kTol;
      j["window_s"] = kWin;
      j["hop_s"] = kHop;
      j["wall_s"] = wall;
      j["failed"] = failed;
      for (auto& n : b.names) {
        auto& r = b.res[n];
        json m = {{"name", n},
                  {"process", r.process},
                  {"window_stride", r.stride},
                  {"window", r.win.to_json()},
                  {"track", r.track.to_json()},
                  {"no_estimate_windows", r.no_estimate}};
        if (r.beat_n > 0) {
          std::vector<double> e = r.beat_err;
          m["next_beat"] = {{"hops", r.beat_n},
                            {"on_beat", static_cast<double>(r.beat_hit) / r.beat_n},
                            {"off_beat", static_cast<double>(r.beat_off) / r.beat_n},
                            {"median_error_s", median(e)}};
        }
        const double c = r.cost_n ? r.cost_sum / r.cost_n : 0.0;
        if (r.process && n.rfind("essentia", 0) != 0)
          m["wall_ms_per_window"] = c;
        else
          m["cpu_us_per_hop"] = c;
        for (auto& [g, s] : r.win_by_group) m["window_by_group"][g] = s.to_json();
        if (!r.step_delays.empty()) {
          std::vector<double> d = r.step_delays;
          double sum = 0;
          for (double x : d) sum += x;
          m["tempo_steps"] = {{"steps", d.size()},
                              {"median_s", median(d)},
                              {"mean_s", sum / static_cast<double>(d.size())},
                              {"max_s", *std::max_element(d.begin(), d.end())},
                              {"never_followed", r.steps_never}};
        }
        j["methods"].push_back(m);
      }
      cli.write_json(std::move(j), 1);
    }
    // the table: stdout, or stderr beside --json
    {
      std::FILE* tout = o.json_out ? stderr : stdout;
      std::fprintf(tout,
                   "tempo on %zu items (%s split, %.1f min of music), windows of %.0f s every %.1f "
                   "s, tolerance %.0f %%\n",
                   tracks.size(), o.split.c_str(), audio_s / 60, kWin, kHop, kTol * 100);
      std::fprintf(tout, "%-20s %7s %6s %6s | %6s %6s %6s | %s\n", "method", "windows", "ACC1",
                   "ACC2", "tracks", "ACC1", "ACC2", "cost");
      for (auto& n : b.names) {
        auto& r = b.res[n];
        const double c = r.cost_n ? r.cost_sum / r.cost_n : 0.0;
        char cost[96];
        if (n.rfind("essentia", 0) == 0)
          std::snprintf(cost, sizeof cost, "%.0f us CPU/hop (node process, every %d. window)", c,
                        r.stride);
        else if (r.process)
          std::snprintf(cost, sizeof cost, "%.1f ms wall/window (process, every %d. window)", c,
                        r.stride);
        else
          std::snprintf(cost, sizeof cost, "%.0f us CPU/hop", c);
        std::fprintf(tout, "%-20s %7ld %5.1f%% %5.1f%% | %6ld %5.1f%% %5.1f%% | %s\n", n.c_str(),
                     r.win.n, r.win.n ? 100.0 * r.win.a1 / r.win.n : 0.0,
                     r.win.n ? 100.0 * r.win.a2 / r.win.n : 0.0, r.track.n,
                     r.track.n ? 100.0 * r.track.a1 / r.track.n : 0.0,
                     r.track.n ? 100.0 * r.track.a2 / r.track.n : 0.0, cost);
      }
      std::fprintf(tout, "\nwindow ACC1 / ACC2 by group (windows)\n%-20s", "method");
      for (auto& g : groups) std::fprintf(tout, " %20s", g.c_str());
      std::fprintf(tout, "\n");
      for (auto& n : b.names) {
        std::fprintf(tout, "%-20s", n.c_str());
        for (auto& g : groups) {
          auto it = b.res[n].win_by_group.find(g);
          if (it == b.res[n].win_by_group.end() || it->second.n == 0) {
            std::fprintf(tout, " %20s", "-");
            continue;
          }
          char cell[48];
          std::snprintf(cell, sizeof cell, "%.0f/%.0f%% (%ld)",
                        100.0 * it->second.a1 / it->second.n, 100.0 * it->second.a2 / it->second.n,
                        it->second.n);
          std::fprintf(tout, " %20s", cell);
        }
        std::fprintf(tout, "\n");
      }
      std::fprintf(tout,
                   "\npredicted next beat on mma grooves of one tempo (hops after 3 s; within %.0f "
                   "ms of a beat)\n",
                   kBeatTol * 1000);
      std::fprintf(tout, "%-20s %7s %7s %9s %12s %12s\n", "method", "hops", "on beat", "off-beat",
                   "median err", "median |err|");
      for (auto& n : b.names) {
        auto& r = b.res[n];
        if (r.beat_n == 0) continue;
        std::vector<double> e = r.beat_err, a;
        for (double x : e) a.push_back(std::abs(x));
        std::fprintf(tout, "%-20s %7ld %6.1f%% %8.1f%% %9.1f ms %9.1f ms\n", n.c_str(), r.beat_n,
                     100.0 * r.beat_hit / r.beat_n, 100.0 * r.beat_off / r.beat_n, 1000 * median(e),
                     1000 * median(a));
      }
      bool any_steps = false;
      for (auto& n : b.names) any_steps = any_steps || !b.res[n].step_delays.empty();
      if (any_steps) {
        std::fprintf(tout,
                     "\nsudden tempo steps (> 8 %%): seconds until within 8 %% of the new tempo "
                     "(x1, x2, x1/2) for 3 hops in a row\n");
        std::fprintf(tout, "%-20s %6s %8s %8s %8s %6s\n", "method", "steps", "median", "mean",
                     "max", "never");
        for (auto& n : b.names) {
          auto& r = b.res[n];
          if (r.step_delays.empty()) continue;
          double sum = 0;
          for (double x : r.step_delays) sum += x;
          std::fprintf(
              tout, "%-20s %6zu %7.2fs %7.2fs %7.2fs %6ld\n", n.c_str(), r.step_delays.size(),
              median(r.step_delays), sum / static_cast<double>(r.step_delays.size()),
              *std::max_element(r.step_delays.begin(), r.step_delays.end()), r.steps_never);
        }
      }
      std::fprintf(tout,
                   "\nper track: ours = median of its hop tempos after the first 3 s; peers run "
                   "once on the whole music\n"
                   "(tempo-change items excluded). Wall time %.0f s.\n",
                   wall);
      if (!failed.empty()) std::fprintf(tout, "%zu items failed (see stderr)\n", failed.size());
    }
    return failed.empty() ? 0 : 1;
  } catch (const std::exception& e) {
    std::cerr << "bench_tempo: " << e.what() << "\n";
    return 1;
  }
}

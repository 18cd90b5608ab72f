#include "dancecraft/analysis/analyzer.hpp"

#include <gtest/gtest.h>

#include <iostream>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <utility>

#include "dancecraft/audio/decode.hpp"
#include "dancecraft/audio/resample.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"

namespace dancecraft::analysis {
namespace {

const std::filesystem::path kData = DANCECRAFT_TEST_DATA;

std::shared_ptr<const AnalyzerModels> models() {
  static std::shared_ptr<const AnalyzerModels> m = [] {
    const auto dir = core::resolve_models_dir(std::nullopt);
    return std::filesystem::exists(dir / "yamnet") ? load_analyzer_models(dir) : nullptr;
  }();
  return m;
}

struct Mono {
  std::vector<float> samples;
  int rate = 0;
};

Mono load(const std::filesystem::path& p, double max_s = 1e9) {
  const audio::AudioBuffer b = audio::decode_file(p);
  Mono m{audio::to_mono(b), b.sample_rate};
  m.samples.resize(std::min(m.samples.size(), static_cast<std::size_t>(max_s * m.rate)));
  return m;
}

std::vector<Descriptor> run(const std::vector<float>& x, double rate, std::size_t block,
                            const AnalyzerOptions& options = {}) {
  Analyzer a(models(), rate, options);
  std::vector<Descriptor> out;
  for (std::size_t i = 0; i < x.size(); i += block)
    a.push(std::span<const float>(x).subspan(i, std::min(block, x.size() - i)), out);
  return out;
}

// The share of hops after the first 3 s whose tempo is within 4 % of `bpm`.
double share_at(const std::vector<Descriptor>& hops, double bpm) {
  int hits = 0, n = 0;
  for (const auto& d : hops) {
    if (d.time_s < 3) continue;
    ++n;
    hits += std::abs(d.tempo_bpm / bpm - 1) <= 0.04;
  }
  return n ? static_cast<double>(hits) / n : 0.0;
}

#define NEED_MODELS_AND(file)                                          \
  if (!models() || !std::filesystem::exists(file)) {                   \
    GTEST_SKIP() << "shared models or " << (file) << " not available"; \
  }

TEST(Analyzer, DancesToAKnownTempoAndCallsItFastMusic) {
  const auto file =
      kData / "audio-examples" / "electronic_nekodex_welcome_to_osu.ogg";  // 120 BPM chart
  NEED_MODELS_AND(file);
  const Mono m = load(file, 20);
  const auto hops = run(m.samples, m.rate, 441);
  ASSERT_EQ(hops.size(), static_cast<std::size_t>(20 / 0.3));
  int on_tempo = 0, fast = 0, counted = 0;
  for (const auto& d : hops) {
    if (d.time_s < 3) continue;
    ++counted;
    on_tempo += std::abs(d.tempo_bpm / 120 - 1) <= 0.04;
    fast += d.type == MusicType::kFast;
    EXPECT_NEAR(d.type_probability[0] + d.type_probability[1] + d.type_probability[2], 1, 1e-4);
    EXPECT_GT(d.loudness_lufs, -30);
    if (d.next_beat_s >= 0) {
      EXPECT_GT(d.next_beat_s, d.time_s - 1e-9);
      EXPECT_LE(d.next_beat_s, d.time_s + 60.0 / d.tempo_bpm + 1e-6);
    }
  }
  // The track has a half-time break near 8 s, where the tracker may hear 60 BPM for a second.
  EXPECT_GE(on_tempo, counted * 85 / 100);
  EXPECT_GE(fast, counted * 85 / 100);
  // The electronic genre classes light up, more than classical.
  const auto& last = hops.back();
  EXPECT_GT(last.genre[11], last.genre[10]);
}

TEST(Analyzer, SpeechIsNotMusic) {
  const auto file = kData / "speech" / "en_librispeech_3436-172162-0000.ogg";
  NEED_MODELS_AND(file);
  const Mono m = load(file);
  const auto hops = run(m.samples, m.rate, 1000);
  int none = 0, speech = 0;
  for (const auto& d : hops) {
    none += d.type == MusicType::kNone;
    speech += d.reason == NoneReason::kSpeech;
  }
  EXPECT_GE(none, static_cast<int>(hops.size()) * 9 / 10);
  EXPECT_GE(speech, static_cast<int>(hops.size()) * 6 / 10);
}

TEST(Analyzer, ReportsMusicStartAndStopQuickly) {
  const auto file = kData / "audio-examples" / "latin_tango_macleod_tango_de_manzana_first120s.ogg";
  NEED_MODELS_AND(file);
  const Mono music = load(file, 30);
  // 6 s of room tone, 15 s of music (from 10 s into the track), 6 s of room tone.
  const auto r = static_cast<std::size_t>(music.rate);
  std::vector<float> x(6 * r, 0.f);
  for (std::size_t i = 0; i < x.size(); ++i)
    x[i] = 1e-4f * static_cast<float>((i * 2654435761u) % 1000) / 1000.f;
  const std::vector<float> room = x;
  x.insert(x.end(), music.samples.begin() + 10 * r, music.samples.begin() + 25 * r);
  x.insert(x.end(), room.begin(), room.end());
  const auto hops = run(x, music.rate, 777);
  double start = -1, stop = -1;
  for (const auto& d : hops) {
    if (start < 0 && d.type != MusicType::kNone) start = d.time_s;
    if (start >= 0 && stop < 0 && d.time_s > 21 && d.type == MusicType::kNone) stop = d.time_s;
    if (d.time_s < 6) {
      EXPECT_EQ(d.type, MusicType::kNone) << d.time_s;
    }
  }
  ASSERT_GE(start, 0);
  EXPECT_LE(start - 6.0, 0.6);
  ASSERT_GE(stop, 0);
  EXPECT_LE(stop - 21.0, 1.0);
  EXPECT_EQ(hops.back().reason, NoneReason::kSilence);
}

const std::filesystem::path kTango =
    kData / "audio-examples" / "latin_tango_macleod_tango_de_manzana_first120s.ogg";
const std::filesystem::path kCircles = kData / "audio-examples" / "electronic_nekodex_circles.ogg";

// `first` from `first_from_s` for `seconds`, `pause_s` of digital silence, then `second` from
// `second_from_s` for `seconds`, analysed in blocks of 1024; empty if the two files differ in
// rate or are too short.
std::vector<Descriptor> joined(const std::filesystem::path& first, double first_from_s,
                               double pause_s, const std::filesystem::path& second,
                               double second_from_s, double seconds) {
  const Mono a = load(first, first_from_s + seconds), b = load(second, second_from_s + seconds);
  const auto at = [&](const Mono& m, double t) {
    return m.samples.begin() + static_cast<std::ptrdiff_t>(t * m.rate);
  };
  if (a.rate != b.rate ||
      a.samples.size() < static_cast<std::size_t>((first_from_s + seconds) * a.rate) ||
      b.samples.size() < static_cast<std::size_t>((second_from_s + seconds) * b.rate))
    return {};
  std::vector<float> x(at(a, first_from_s), at(a, first_from_s + seconds));
  x.resize(x.size() + static_cast<std::size_t>(pause_s * a.rate), 0.f);
  x.insert(x.end(), at(b, second_from_s), at(b, second_from_s + seconds));
  return run(x, a.rate, 1024);
}

// 12 s of the 127 BPM tango (from its 10 s), `pause_s` of silence, 12 s of the 184 BPM circles.
std::vector<Descriptor> tango_then_circles(double pause_s) {
  return joined(kTango, 10, pause_s, kCircles, 20, 12);
}

TEST(Analyzer, NoveltyRisesAtASongCutAndTheTempoFollowsTheNewSong) {
  // The tango cut straight into circles.
  NEED_MODELS_AND(kTango);
  NEED_MODELS_AND(kCircles);
  const auto hops = tango_then_circles(0);
  ASSERT_FALSE(hops.empty());
  float before = 0, at_cut = 0;
  double followed = -1;
  int run = 0;
  for (const auto& d : hops) {
    if (d.time_s > 6 && d.time_s < 11.5) before = std::max(before, d.novelty);
    if (d.time_s > 12 && d.time_s < 14) at_cut = std::max(at_cut, d.novelty);
    // 184 BPM or its half, as ACC2 would count it.
    const bool near =
        std::abs(d.tempo_bpm / 184.0 - 1) <= 0.04 || std::abs(d.tempo_bpm / 92.0 - 1) <= 0.04;
    // Three hops in a row, the first of them counted, as bench_tempo_tune counts a reaction.
    run = near && d.time_s > 12 ? run + 1 : 0;
    if (followed < 0 && run == 3) followed = d.time_s - 0.6 - 12;
  }
  EXPECT_GT(at_cut, 0.35f) << "the cut is a boundary";
  EXPECT_GT(at_cut, before + 0.1f) << "the cut stands out from the tango itself";
  ASSERT_GE(followed, 0) << "never read the new 184 BPM";
  EXPECT_LE(followed, 6.0);
  std::cout << "novelty before the cut " << before << ", at it " << at_cut << "; 184 BPM after "
            << followed << " s\n";
}

TEST(Analyzer, ReportsASongCutWithinASecond) {
  NEED_MODELS_AND(kTango);
  NEED_MODELS_AND(kCircles);
  const auto hops = tango_then_circles(0);
  ASSERT_FALSE(hops.empty());
  double first_cut = -1;
  int cuts_before = 0;
  float score_before = 0;
  for (const auto& d : hops) {
    if (d.time_s < 11.5) {
      cuts_before += d.cut;
      score_before = std::max(score_before, d.cut_score);
    }
    if (first_cut < 0 && d.cut && d.time_s >= 12) first_cut = d.time_s - 12;
  }
  // The tango's timbre changes sharply once in this excerpt, 5.4 s in (its 15.4 s, the end of
  // an 8-bar phrase; cut_score 1.43): the evidence may read a change of section too.
  EXPECT_LE(cuts_before, 1) << "highest score in the tango " << score_before;
  ASSERT_GE(first_cut, 0) << "the cut into circles was not reported";
  EXPECT_LE(first_cut, 1.0);
  // Reported once: the refractory keeps the score's next hops above 1 from reporting again.
  int cuts_after = 0;
  for (const auto& d : hops) cuts_after += d.cut && d.time_s >= 12 && d.time_s < 15;
  EXPECT_EQ(cuts_after, 1);
  std::cout << "cut reported " << first_cut << " s after it; highest score in the tango "
            << score_before << "\n";
}

// Every Descriptor::cut in the file's [from_s, from_s + seconds), analysed from from_s.
std::vector<double> cuts_in(const std::filesystem::path& file, double from_s, double seconds) {
  const Mono m = load(file, from_s + seconds);
  const auto at = [&](double t) {
    return m.samples.begin() + static_cast<std::ptrdiff_t>(std::min<double>(
                                   t * m.rate, static_cast<double>(m.samples.size())));
  };
  const std::vector<float> x(at(from_s), at(from_s + seconds));
  std::vector<double> cuts;
  for (const auto& d : run(x, m.rate, 1024))
    if (d.cut) cuts.push_back(d.time_s);
  return cuts;
}

TEST(Analyzer, ASteadySongGivesNoCut) {
  // Issue 26: a steady song must not be answered with "cut" jumps. Downtown Boogie (one
  // tempo, one band, one level) read 8 cuts in its first 120 s with the two-view score alone
  // (cut_score rising through 1); with the evidence held for two hops, none after its first
  // 6 s (where the references are still short).
  const auto boogie = kData / "audio-examples" / "rock_boogie_teoh_downtown_boogie.mp3";
  NEED_MODELS_AND(boogie);
  std::string at;
  int late = 0;
  for (double t : cuts_in(boogie, 0, 120)) {
    at += " " + std::to_string(t);
    late += t >= 6;
  }
  EXPECT_EQ(late, 0) << "cuts at" << at;
}

TEST(Analyzer, ASongCutBetweenTwoSteadySongsIsReportedWithinASecond) {
  // Circles (184 BPM) cut into Vibe Ace (130 BPM jazz), 20 s each from their 10 s: reported
  // once, within 1 s, and nothing else after the first 6 s (where the references are short, as
  // bench_song_cut counts).
  const auto vibe = kData / "audio-examples" / "jazz_macleod_vibe_ace.ogg";
  NEED_MODELS_AND(vibe);
  NEED_MODELS_AND(kCircles);
  const auto hops = joined(kCircles, 10, 0, vibe, 10, 20);
  if (hops.empty()) GTEST_SKIP() << "the two files differ in rate";
  std::vector<double> cuts;
  std::string at;
  for (const auto& d : hops) {
    if (d.cut) at += " " + std::to_string(d.time_s);
    if (d.cut && d.time_s >= 6) cuts.push_back(d.time_s);
  }
  ASSERT_EQ(cuts.size(), 1u) << "cuts at" << at;
  EXPECT_GE(cuts[0], 20.0);
  EXPECT_LE(cuts[0], 21.0);
}

TEST(Analyzer, ASongAfterAShortPauseDoesNotInheritTheLastOnesBeats) {
  // 12 s of the 127 BPM tango, 2 s of digital silence (a player between tracks), then the
  // 184 BPM track. The comb looks back 5 s: the silence must clear it, not only the filter.
  NEED_MODELS_AND(kTango);
  NEED_MODELS_AND(kCircles);
  const auto hops = tango_then_circles(2);
  ASSERT_FALSE(hops.empty());
  int tango_after = 0, tempo_hops = 0;
  for (const auto& d : hops) {
    if (d.time_s > 12.5 && d.time_s < 13.9) {
      EXPECT_EQ(d.tempo_bpm, 0.f) << "silence at " << d.time_s << " s";
    }
    if (d.time_s < 14 || d.time_s > 19 || d.tempo_bpm <= 0) continue;
    ++tempo_hops;
    for (double k : {0.5, 1.0, 2.0}) tango_after += std::abs(d.tempo_bpm / (127.0 * k) - 1) <= 0.04;
  }
  EXPECT_GT(tempo_hops, 8);
  EXPECT_EQ(tango_after, 0) << "hops of the new song read at the tango's tempo";
}

TEST(Analyzer, AOneSecondPauseStartsBeatNetAfresh) {
  // Welcome to osu (120 BPM), 1 s of silence, then circles (184 BPM): with BeatNet's state
  // carried over the pause, circles read 184 in 15 % of its first 10 s (bench_reaction).
  const auto welcome = kData / "audio-examples" / "electronic_nekodex_welcome_to_osu.ogg";
  NEED_MODELS_AND(welcome);
  NEED_MODELS_AND(kCircles);
  const auto hops = joined(welcome, 20, 1, kCircles, 20, 20);
  ASSERT_FALSE(hops.empty());
  int hits = 0, scored = 0;
  for (const auto& d : hops) {
    if (d.time_s < 21 || d.time_s >= 31) continue;
    ++scored;
    hits += std::abs(d.tempo_bpm / 184.0 - 1) <= 0.04;
  }
  ASSERT_GT(scored, 30);
  EXPECT_GT(hits, scored / 2) << hits << " of " << scored << " hops at 184 BPM";
}

TEST(Analyzer, KickAndBassOnsetsSettleTheTempoOctave) {
  // Circles (184 BPM): BeatNet's beat activation alone reads half of it for much of the
  // song; with the kick and bass onsets added (bass_onsets.hpp) the comb reads 184 more often.
  NEED_MODELS_AND(kCircles);
  const Mono m = load(kCircles, 60);
  AnalyzerOptions beatnet_only;
  beatnet_only.bass_onsets.kick_weight = beatnet_only.bass_onsets.bass_weight = 0;
  const auto with = run(m.samples, m.rate, 1024),
             without = run(m.samples, m.rate, 1024, beatnet_only);
  const double acc1_with = share_at(with, 184), acc1_without = share_at(without, 184);
  const double half_with = share_at(with, 92), half_without = share_at(without, 92);
  std::cout << "circles, first 60 s: at 184 BPM " << acc1_with << " with the onsets, "
            << acc1_without << " without; at 92 " << half_with << " / " << half_without << "\n";
  EXPECT_GT(acc1_with, acc1_without + 0.1);
  EXPECT_LT(half_with, half_without);
}

TEST(Analyzer, TheBeatNetEnsembleFollowsASyncopatedTrack) {
  // The comeback (116 BPM) is syncopated: BeatNet model 1 alone reads it off its beat for much
  // of it; the mean of the three models (AnalyzerOptions::beatnet_ensemble) holds 116.
  const auto file = kData / "audio-examples" / "electronic_godot_the_comeback.ogg";
  NEED_MODELS_AND(file);
  const Mono m = load(file, 60);
  AnalyzerOptions one_model;
  one_model.beatnet_ensemble = false;
  const double ensemble = share_at(run(m.samples, m.rate, 1024), 116);
  const double single = share_at(run(m.samples, m.rate, 1024, one_model), 116);
  std::cout << "the comeback, first 60 s, at 116 BPM: " << ensemble << " with the ensemble, "
            << single << " with model 1 alone\n";
  EXPECT_GT(ensemble, single + 0.15);
  EXPECT_GT(ensemble, 0.6);
}

TEST(Analyzer, AnyInputRateAndBlockSizeGivesTheSameAnswer) {
  const auto file = kData / "audio-examples" / "latin_samba_brid_M4-01-SA.flac";  // 80 BPM
  NEED_MODELS_AND(file);
  const Mono m = load(file);
  const auto a = run(m.samples, m.rate, 512);
  const auto b = run(m.samples, m.rate, 4099);
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_NEAR(a[i].tempo_bpm, b[i].tempo_bpm, 0.05);
    EXPECT_NEAR(a[i].type_probability[2], b[i].type_probability[2], 1e-3);
  }
  // 192 kHz keeps the tempo; 8 kHz (telephone band, no cymbals) may hear the double tempo.
  const auto hi = run(audio::resample(m.samples, m.rate, 192000), 192000, 1024);
  ASSERT_FALSE(hi.empty());
  EXPECT_NEAR(hi.back().tempo_bpm, 80, 80 * 0.04);
  const auto lo = run(audio::resample(m.samples, m.rate, 8000), 8000, 1024);
  ASSERT_FALSE(lo.empty());
  const float t = lo.back().tempo_bpm;
  EXPECT_TRUE(std::abs(t / 80 - 1) <= 0.04 || std::abs(t / 160 - 1) <= 0.04) << t;
}

TEST(Analyzer, BadSamplesAndSilenceGiveADefinedDescriptor) {
  if (!models()) GTEST_SKIP();
  std::vector<float> x(48000 * 2, std::nanf(""));
  auto hops = run(x, 48000, 4800);
  ASSERT_FALSE(hops.empty());
  for (const auto& d : hops) {
    EXPECT_EQ(d.type, MusicType::kNone);
    EXPECT_EQ(d.reason, NoneReason::kBadInput);
    EXPECT_GT(d.bad_samples, 0u);
    EXPECT_TRUE(std::isfinite(d.energy));
  }
  std::vector<float> loud(48000 * 2);
  for (std::size_t i = 0; i < loud.size(); ++i)
    loud[i] = (i / 20) % 2 ? 3.f : -std::numeric_limits<float>::infinity();
  hops = run(loud, 48000, 4800);
  EXPECT_GT(hops.back().clipped_fraction, 0.4f);
  hops = run(std::vector<float>(48000 * 4, 0.25f), 48000, 4800);  // pure DC offset
  EXPECT_EQ(hops.back().type, MusicType::kNone);
  EXPECT_THROW(Analyzer(models(), 4000), Error);
  EXPECT_THROW(Analyzer(nullptr, 48000), Error);
}

TEST(Analyzer, MissingOrCorruptWeightsNameTheFile) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("dc_models_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir / "yamnet");
  try {
    load_analyzer_models(dir);
    FAIL() << "loaded models from an empty folder";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("yamnet.safetensors"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace dancecraft::analysis

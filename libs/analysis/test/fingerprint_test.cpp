#include "dancecraft/analysis/fingerprint.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <vector>

#include "dancecraft/audio/audio_buffer.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/testing/error_of.hpp"

namespace dancecraft::analysis {
namespace {

namespace fs = std::filesystem;
using testing_support::error_of;

const fs::path kSongs = fs::path(DANCECRAFT_TEST_DATA) / "audio-examples";

struct Song {
  std::vector<float> mono;
  int rate = 0;
};

// Decoded once per test binary: each song is used by several tests.
const Song& song(const std::string& file) {
  static std::map<std::string, Song> cache;
  auto it = cache.find(file);
  if (it == cache.end()) {
    const audio::AudioBuffer b = audio::decode_file(kSongs / file);
    it = cache.emplace(file, Song{audio::to_mono(b), b.sample_rate}).first;
  }
  return it->second;
}

const char* kTango = "latin_tango_macleod_tango_de_manzana_first120s.ogg";
const char* kWaltz = "waltz_setuniman_sweet_waltz.ogg";
const char* kJazz = "jazz_macleod_vibe_ace.ogg";

// `seconds` of a song from `from_s`, times `gain`, with white noise `snr_db` below it.
std::vector<float> excerpt(const Song& s, double from_s, double seconds, float gain, float snr_db,
                           std::uint64_t seed = 7) {
  const auto a = static_cast<std::size_t>(from_s * s.rate);
  const auto n = static_cast<std::size_t>(seconds * s.rate);
  std::vector<float> out(s.mono.begin() + static_cast<std::ptrdiff_t>(a),
                         s.mono.begin() + static_cast<std::ptrdiff_t>(a + n));
  double energy = 0;
  for (float x : out) energy += static_cast<double>(x) * x;
  const double rms = std::sqrt(energy / static_cast<double>(n));
  std::mt19937_64 rng(seed);
  std::normal_distribution<float> noise(0.0f,
                                        static_cast<float>(rms * std::pow(10.0, -snr_db / 20.0)));
  for (float& x : out) x = gain * (x + noise(rng));
  return out;
}

// Pushes in 0.3 s blocks, as the live input arrives, and asks at the end.
std::optional<SongMatch> locate(SongLocator& l, std::span<const float> pcm, int rate) {
  const auto block = static_cast<std::size_t>(0.3 * rate);
  std::optional<SongMatch> m;
  for (std::size_t i = 0; i < pcm.size(); i += block) {
    l.push(pcm.subspan(i, std::min(block, pcm.size() - i)), rate);
    m = l.locate();
  }
  return m;
}

ReferenceTrack track(const char* file) {
  const Song& s = song(file);
  return reference_track(file, s.mono, s.rate);
}

TEST(Fingerprint, BitErrorRateAndAlignmentOnBuiltWords) {
  std::mt19937 rng(3);
  std::vector<std::uint32_t> ref(400);
  for (auto& w : ref) w = static_cast<std::uint32_t>(rng());
  // A query cut at item 150 with 4 bits of 32 flipped per word: 12.5 % errors.
  std::vector<std::uint32_t> q(ref.begin() + 150, ref.begin() + 200);
  for (auto& w : q) w ^= 0x01010101u;
  EXPECT_FLOAT_EQ(bit_error_rate(q, ref, 150, 10), 0.125f);
  EXPECT_NEAR(bit_error_rate(q, ref, 10, 10), 0.5f, 0.05f);
  const Alignment a = align(q, ref, 20);
  EXPECT_EQ(a.offset, 150);
  EXPECT_FLOAT_EQ(a.bit_error_rate, 0.125f);
  // Hanging over the reference's start: only the overlap counts, and too little is none.
  std::vector<std::uint32_t> early(30, 0xdeadbeefu);
  early.insert(early.end(), ref.begin(), ref.begin() + 40);
  EXPECT_EQ(align(early, ref, 20).offset, -30);
  EXPECT_EQ(bit_error_rate(early, ref, -60, 20), 1.0f);
  EXPECT_EQ(bit_error_rate({}, ref, 0, 1), 1.0f);
}

TEST(Fingerprint, ItemsFollowTheAudioAtAFixedRate) {
  const Song& s = song(kTango);
  const std::vector<std::uint32_t> items =
      fingerprint(std::span(s.mono).first(30 * static_cast<std::size_t>(s.rate)), s.rate);
  // 30 s at 0.124 s an item, less the last frames' classifier context.
  EXPECT_NEAR(Fingerprinter::item_seconds(), 0.1238, 0.0001);
  EXPECT_NEAR(Fingerprinter::delay_seconds(), 2.6, 0.01);
  EXPECT_GT(items.size(), 200u);
  EXPECT_LT(items.size(), 245u);
}

TEST(Fingerprint, LocatesANoisyQuieterExcerptWithinAThirdOfASecond) {
  SongLocator l({track(kWaltz), track(kTango), track(kJazz)});
  const Song& s = song(kTango);
  // 6 s from 37.37 s (between items), at half the level with noise 10 dB below the music.
  const std::vector<float> q = excerpt(s, 37.37, 6.0, 0.5f, 10.0f);
  const std::optional<SongMatch> m = locate(l, q, s.rate);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->track, 1);
  // At stream time t the tango is at 37.37 + t.
  EXPECT_NEAR(m->position_s - m->time_s, 37.37, 0.3);
  EXPECT_LT(m->bit_error_rate, 0.3f);
  EXPECT_NEAR(m->time_s, 6.0, 0.05);
}

TEST(Fingerprint, FollowsASongFromItsStartAndCarriesThePositionBetweenMatches) {
  LocatorOptions o;
  o.match_every_s = 1.0;
  SongLocator l({track(kTango)}, o);
  const Song& s = song(kTango);
  const auto block = static_cast<std::size_t>(0.3 * s.rate);
  int located = 0;
  for (std::size_t i = 0; i + block <= 40 * static_cast<std::size_t>(s.rate); i += block) {
    l.push(std::span(s.mono).subspan(i, block), s.rate);
    const std::optional<SongMatch> m = l.locate();
    if (!m) continue;
    ++located;
    EXPECT_NEAR(m->position_s, m->time_s, 0.15) << "at " << l.time_s();
    EXPECT_DOUBLE_EQ(m->time_s, l.time_s());
  }
  // Located from the first full window on (5 s of input), every hop after.
  EXPECT_GT(located, (40 - 7) * 10 / 3);
  EXPECT_LT(l.matches(), 40);  // about one a second, not one a hop
}

TEST(Fingerprint, AnotherSongSilenceAndNoiseAreNotMatched) {
  SongLocator l({track(kTango), track(kWaltz)});
  EXPECT_FALSE(
      locate(l, excerpt(song(kJazz), 20.0, 8.0, 1.0f, 60.0f), song(kJazz).rate).has_value());
  SongLocator quiet({track(kTango), track(kWaltz)});
  EXPECT_FALSE(locate(quiet, std::vector<float>(44100 * 8, 0.0f), 44100).has_value());
  // Loud white noise: no song, and no crash on an odd rate.
  SongLocator noisy({track(kTango), track(kWaltz)});
  std::mt19937 rng(5);
  std::normal_distribution<float> n(0.0f, 0.2f);
  std::vector<float> hiss(32000 * 8);
  for (float& x : hiss) x = n(rng);
  EXPECT_FALSE(locate(noisy, hiss, 32000).has_value());
  // Too little input yet.
  SongLocator early({track(kTango)});
  EXPECT_FALSE(
      locate(early, excerpt(song(kTango), 10.0, 3.0, 1.0f, 60.0f), song(kTango).rate).has_value());
}

// Every answer while `pcm` streams in 0.3 s blocks.
std::vector<SongMatch> answers(SongLocator& l, std::span<const float> pcm, int rate) {
  const auto block = static_cast<std::size_t>(0.3 * rate);
  std::vector<SongMatch> out;
  for (std::size_t i = 0; i + block <= pcm.size(); i += block) {
    l.push(pcm.subspan(i, block), rate);
    if (const std::optional<SongMatch> m = l.locate()) out.push_back(*m);
  }
  return out;
}

TEST(Fingerprint, AnswersFromFourSecondsOfInputAgainstAStricterThreshold) {
  const Song& s = song(kTango);
  const std::vector<float> q = excerpt(s, 52.0, 4.6, 0.5f, 10.0f);
  SongLocator l({track(kWaltz), track(kTango)});
  const std::optional<SongMatch> m = locate(l, q, s.rate);
  ASSERT_TRUE(m.has_value());
  EXPECT_EQ(m->track, 1);
  EXPECT_NEAR(m->position_s - m->time_s, 52.0, 0.3);
  // The early window is what answered: without it 4.6 s is too little.
  LocatorOptions off;
  off.first_window_s = off.min_window_s;
  SongLocator late({track(kWaltz), track(kTango)}, off);
  EXPECT_FALSE(locate(late, q, s.rate).has_value());
  // Another song is never named on any hop, the early ones included.
  SongLocator other({track(kTango), track(kWaltz)});
  EXPECT_TRUE(
      answers(other, excerpt(song(kJazz), 30.0, 10.0, 0.5f, 10.0f), song(kJazz).rate).empty());
}

// A reference that plays the same 12 s twice after an intro: I A B A C, cut from the tango.
// (The intro keeps the first A off the reference's start, where a window that hangs over the
// start is compared on its overlap alone.)
struct Repeated {
  std::vector<float> mono;
  int rate = 0;
  double b_s = 0, second_a_s = 0, c_s = 0;  // where B, the second A and C begin
  ReferenceTrack ref;                       // its fingerprint
  // `seconds` of it from `from_s`, at half level with noise `snr_db` below.
  std::vector<float> input(double from_s, double seconds, float snr_db) const {
    return excerpt(Song{mono, rate}, from_s, seconds, 0.5f, snr_db);
  }
};
Repeated repeated_song(bool intro = true) {
  const Song& s = song(kTango);
  const auto cut = [&](double from, double seconds) {
    return std::span(s.mono).subspan(static_cast<std::size_t>(from * s.rate),
                                     static_cast<std::size_t>(seconds * s.rate));
  };
  Repeated r;
  for (const auto& [from, seconds] : {std::pair{80.0, intro ? 8.0 : 0.0},
                                      {20.0, 12.0},
                                      {40.0, 10.0},
                                      {20.0, 12.0},
                                      {60.0, 15.0}}) {
    const std::span<const float> part = cut(from, seconds);
    r.mono.insert(r.mono.end(), part.begin(), part.end());
  }
  r.rate = s.rate;
  r.b_s = (intro ? 8.0 : 0.0) + 12.0;
  r.second_a_s = r.b_s + 10.0;
  r.c_s = r.second_a_s + 12.0;
  r.ref = reference_track("repeated", r.mono, r.rate);
  return r;
}

TEST(Fingerprint, AColdStartInARepeatedPassageWaitsForAudioThatTellsTheRepeatsApart) {
  const Repeated r = repeated_song();
  // Input from 2 s into the second A until 6 s into C, with noise 10 dB below.
  const double from = r.second_a_s + 2.0;
  const std::vector<float> q = r.input(from, r.c_s + 6.0 - from, 10.0f);
  SongLocator l({r.ref});
  const std::vector<SongMatch> got = answers(l, q, r.rate);
  ASSERT_FALSE(got.empty());
  for (const SongMatch& m : got)  // never placed in the first A
    EXPECT_NEAR(m.position_s - m.time_s, from, 0.3) << "at " << m.time_s;
  // It answered once the window reached C, not while it held A alone.
  EXPECT_GT(got.front().time_s, r.c_s - from);
  // Without the ambiguity rule the same input is answered inside A already.
  LocatorOptions o;
  o.ambiguity_margin = 0;
  SongLocator eager({r.ref}, o);
  const std::vector<SongMatch> early = answers(eager, q, r.rate);
  ASSERT_FALSE(early.empty());
  EXPECT_LT(early.front().time_s, r.c_s - from);
}

TEST(Fingerprint, KeepsItsLockThroughANoiseBurstInsideARepeatedPassage) {
  const Repeated r = repeated_song();
  const int rate = r.rate;
  // Locked in B, then into the second A, where a loud 0.6 s burst spoils the windows
  // that hold it; they are all inside A, which alone cannot be placed.
  const double from = r.b_s + 1.0;
  std::vector<float> q = r.input(from, r.c_s - 1.0 - from, 30.0f);
  const auto burst = static_cast<std::size_t>((r.second_a_s + 1.0 - from) * rate);
  std::mt19937 rng(9);
  std::normal_distribution<float> n(0.0f, 0.5f);
  for (std::size_t i = burst; i < burst + static_cast<std::size_t>(0.6 * rate); ++i) q[i] = n(rng);
  const double burst_end = static_cast<double>(burst) / rate + 0.6;
  const auto after_burst = [&](const std::vector<SongMatch>& got) {
    int n_after = 0;
    for (const SongMatch& m : got) {
      EXPECT_NEAR(m.position_s - m.time_s, from, 0.3) << "at " << m.time_s;
      n_after += m.time_s > burst_end + 8.5;  // the burst has left the window
    }
    return n_after;
  };
  SongLocator keeps({r.ref});
  const int kept = after_burst(answers(keeps, q, rate));
  EXPECT_GT(kept, 0);
  LocatorOptions o;
  o.keep_lock_s = 0;  // every failed window is a cold start, and A is ambiguous
  SongLocator forgets({r.ref}, o);
  EXPECT_EQ(after_burst(answers(forgets, q, rate)), 0);
}

// Locked on the waltz, then straight into the second A of `r`, up to just before C: a place
// in the repeated song that A alone cannot tell, while the waltz's answer is still fresh.
void switch_into_repeat(const Repeated& r) {
  const Song& waltz = song(kWaltz);
  const int rate = waltz.rate;
  ASSERT_EQ(song(kTango).rate, rate);
  std::vector<float> q = excerpt(waltz, 10.0, 10.0, 0.5f, 30.0f);
  const double from = r.second_a_s + 0.5;
  const std::vector<float> a = r.input(from, r.c_s - 0.5 - from, 30.0f);
  q.insert(q.end(), a.begin(), a.end());
  // Answers that name the waltz, and those that place the repeated song wrong.
  const auto count = [&](const LocatorOptions& o) {
    SongLocator l({track(kWaltz), r.ref}, o);
    std::pair<int, int> n{0, 0};
    for (const SongMatch& m : answers(l, q, rate)) {
      if (m.track == 0)
        ++n.first;
      else
        n.second += std::abs(m.position_s - (m.time_s - 10.0) - from) > 0.3;
    }
    return n;
  };
  const auto [waltz_answers, wrong] = count({});
  EXPECT_GT(waltz_answers, 0);
  EXPECT_EQ(wrong, 0);
  // The same input without the rule lands on the first A: the test can see the fault.
  LocatorOptions off;
  off.ambiguity_margin = 0;
  EXPECT_GT(count(off).second, 0);
}

TEST(Fingerprint, ASwitchIntoARepeatedPassageIsNotPlacedAtTheOtherRepeat) {
  for (const bool intro : {true, false}) {
    SCOPED_TRACE(intro ? "I A B A C" : "A B A C: the first A opens the song");
    switch_into_repeat(repeated_song(intro));
  }
}

TEST(Fingerprint, ReferenceErrorsNameTheFile) {
  EXPECT_NE(
      error_of([] { load_reference_track("/nonexistent/song.ogg"); }).find("/nonexistent/song.ogg"),
      std::string::npos);
  const fs::path bad = fs::temp_directory_path() / "dancecraft_fingerprint_corrupt.ogg";
  std::ofstream(bad) << "not an ogg file at all";
  const std::string e = error_of([&] { load_reference_track(bad); });
  EXPECT_NE(e.find(bad.string()), std::string::npos) << e;
  fs::remove(bad);
  SongLocator l({});
  EXPECT_NE(error_of([&] { l.push(std::vector<float>(10), 0.0); }), "");
  const ReferenceTrack t = load_reference_track(kSongs / kTango);
  EXPECT_EQ(t.name, "latin_tango_macleod_tango_de_manzana_first120s");
  EXPECT_NEAR(t.duration_s, 120.0, 1.0);
}

}  // namespace
}  // namespace dancecraft::analysis

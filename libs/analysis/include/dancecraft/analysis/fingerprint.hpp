#pragma once
// Which song is playing, and where in it: raw chromaprint fingerprints (libchromaprint) of
// reference tracks, and a live locator that aligns the last seconds of the input against
// them by bit error rate. Authored routines (synth/routine.hpp) play when their range does.
//
// A raw fingerprint is one 32-bit word per item, item i describing the audio from i * item_s
// on (item_s = 1365 / 11025 s, 0.124 s): the same convention for a whole file and for a
// window of the live input, so an alignment's offset in items is an offset in time.
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace dancecraft::analysis {

// Chromaprint's own rate: everything is resampled to it (soxr) before fingerprinting, so
// the library never resamples and the item grid is exact.
inline constexpr int kFingerprintRate = 11025;

// One chromaprint context, reused: each compute() restarts it.
class Fingerprinter {
 public:
  Fingerprinter();
  ~Fingerprinter();
  Fingerprinter(const Fingerprinter&) = delete;
  Fingerprinter& operator=(const Fingerprinter&) = delete;

  // Raw sub-fingerprints of mono samples at kFingerprintRate (floats, clipped to [-1, 1]),
  // written over `items`. Under about 3 s of audio gives few or no items.
  void compute(std::span<const float> pcm, std::vector<std::uint32_t>& items);
  // Seconds between items, and of audio before the first item (its context).
  static double item_seconds();
  static double delay_seconds();

 private:
  void check_constants() const;  // throws if the library's grid is not the assumed one
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The whole signal at any rate (resampled to kFingerprintRate first).
std::vector<std::uint32_t> fingerprint(std::span<const float> mono, double sample_rate);

// A song the locator knows: its fingerprint from the first sample.
struct ReferenceTrack {
  std::string name;            // the file's stem, or what the caller named it
  std::filesystem::path path;  // the audio file ("" when built from samples)
  double duration_s = 0;
  std::vector<std::uint32_t> items;
};

// Decodes and fingerprints a file; errors name it (missing, undecodable, too short).
ReferenceTrack load_reference_track(const std::filesystem::path& audio);
ReferenceTrack reference_track(std::string name, std::span<const float> mono, double sample_rate);

// Fraction of differing bits between query item i and reference item i + offset, over the
// items both have; 1 when fewer than `min_overlap` overlap. Unrelated audio reads about 0.5.
float bit_error_rate(std::span<const std::uint32_t> query, std::span<const std::uint32_t> reference,
                     int offset, int min_overlap);

struct Alignment {
  int offset = 0;      // reference item that query item 0 falls on (may be negative)
  double refined = 0;  // the same to a fraction of an item (parabola through the minimum)
  float bit_error_rate = 1;
};

// The offset with the lowest bit error rate, over every offset with at least `min_overlap`
// items in common (so a query may hang over either end of the reference).
Alignment align(std::span<const std::uint32_t> query, std::span<const std::uint32_t> reference,
                int min_overlap);

// The lowest bit error rate over the offsets more than `separation` items from `offset`
// (1 when there are none): how well the query also fits elsewhere in the reference.
float best_error_away_from(std::span<const std::uint32_t> query,
                           std::span<const std::uint32_t> reference, int offset, int separation,
                           int min_overlap);

// Where the input is in a reference track: at stream time `time_s` (seconds of input pushed
// into the locator when it was asked) the track is at `position_s`.
struct SongMatch {
  int track = -1;
  double position_s = 0;
  double time_s = 0;
  float bit_error_rate = 1;
};

struct LocatorOptions {
  double window_s = 8.0;      // the last seconds of input matched
  double min_window_s = 5.0;  // the window (and overlap) that max_bit_error_rate is for
  // A first answer sooner: from first_window_s of input on, a window shorter than
  // min_window_s is matched too, against a threshold that rises linearly from
  // first_max_bit_error_rate there to max_bit_error_rate at min_window_s. Fewer items let
  // unrelated audio read lower. Both thresholds sit between what the right song and unrelated
  // audio read in bench_routines (docs/synth.md; the 4 s figures in docs/CHANGES.md,
  // 2026-12-23), set against 8 references: more of them give unrelated audio more chances to
  // read low. first_window_s >= min_window_s turns it off.
  double first_window_s = 4.0;
  float first_max_bit_error_rate = 0.07f;
  // A full match at most this often; between matches locate() returns the last one.
  double match_every_s = 0.3;
  // Matches worse than this are none: it lies between the worst right match of bench_routines'
  // noisy excerpts and the best unrelated audio (docs/synth.md).
  float max_bit_error_rate = 0.15f;
  // A window quieter than this RMS is never matched: the fingerprint of silence is a
  // constant word that would align with any silent stretch of a reference.
  float min_rms = 0.003f;
  // Continuity: while the predicted offset (last match + elapsed time) is within this of
  // the best offset's error, the prediction stands, so a repeated chorus does not jump.
  float keep_margin = 0.05f;
  // The prediction is made from the last answer up to this long ago, so windows that matched
  // nothing do not turn the next match into a cold start. A burst of noise (a cough, a
  // clap) spoils every window that holds it, so this is longer than window_s.
  double keep_lock_s = 10.0;
  // Cold start (no answer within keep_lock_s), or an answer that does not carry on from the
  // last one (another song, a seek): the best offset must beat every other offset of its
  // track more than ambiguity_separation_s away by this margin. A passage the song
  // repeats reads alike at each repeat, and the window alone cannot say which one plays: no
  // answer until the window reaches audio that tells them apart (bench_routines' wrong-repeat
  // hops with and without the rule: docs/synth.md, docs/CHANGES.md). 0 turns it off.
  float ambiguity_margin = 0.03f;
  double ambiguity_separation_s = 1.0;
  // Repeats sit at arbitrary fractions of an item from the query's grid, and half an item
  // off reads markedly worse than aligned. So the check reads every place at its best of
  // this many phases of the grid (phases - 1 more chromaprint passes, only when it runs).
  int ambiguity_phases = 4;
};

// Fed live input block by block; locate() says which track plays and where. Per match it
// fingerprints the window (one chromaprint pass) and aligns it against every track; the
// buffers are kept between matches (chromaprint itself allocates inside).
class SongLocator {
 public:
  explicit SongLocator(std::vector<ReferenceTrack> tracks, LocatorOptions options = {});
  ~SongLocator();
  SongLocator(SongLocator&&) noexcept;
  SongLocator& operator=(SongLocator&&) noexcept;

  // Mono samples at `sample_rate` (the rate of the first push; a different one restarts
  // the stream). Non-finite samples count as 0.
  void push(std::span<const float> mono, double sample_rate);
  std::optional<SongMatch> locate();

  const std::vector<ReferenceTrack>& tracks() const;
  double time_s() const;  // stream seconds pushed
  int matches() const;    // full matches run so far (for the cost measurements)

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dancecraft::analysis

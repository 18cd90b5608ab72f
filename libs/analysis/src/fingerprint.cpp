#include "dancecraft/analysis/fingerprint.hpp"

#include <chromaprint.h>

#include <algorithm>
#include <bit>
#include <cmath>

#include "dancecraft/audio/audio_buffer.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/audio/resample.hpp"
#include "dancecraft/core/error.hpp"

namespace dancecraft::analysis {

namespace {

// Chromaprint's frame hop at 11025 Hz, and the samples before its first item
// (chromaprint_get_item_duration / chromaprint_get_delay of the default algorithm; the
// tests check both against the library).
constexpr int kItemSamples = 1365;
constexpr int kDelaySamples = 28666;

// Items chromaprint gives for `seconds` of audio.
int items_for(double seconds) {
  return std::max(
      0, static_cast<int>((seconds * kFingerprintRate - kDelaySamples) / kItemSamples) + 1);
}

}  // namespace

struct Fingerprinter::Impl {
  ChromaprintContext* ctx = nullptr;
  std::vector<std::int16_t> pcm16;
};

Fingerprinter::Fingerprinter() : impl_(std::make_unique<Impl>()) {
  impl_->ctx = chromaprint_new(CHROMAPRINT_ALGORITHM_DEFAULT);
  if (!impl_->ctx) fail("chromaprint", "could not create a fingerprint context");
  check_constants();
}

Fingerprinter::~Fingerprinter() {
  if (impl_ && impl_->ctx) chromaprint_free(impl_->ctx);
}

double Fingerprinter::item_seconds() {
  return static_cast<double>(kItemSamples) / kFingerprintRate;
}
double Fingerprinter::delay_seconds() {
  return static_cast<double>(kDelaySamples) / kFingerprintRate;
}

void Fingerprinter::check_constants() const {
  if (chromaprint_get_item_duration(impl_->ctx) != kItemSamples ||
      chromaprint_get_delay(impl_->ctx) != kDelaySamples)
    fail("chromaprint", "this libchromaprint's item grid differs from the one the locator assumes");
}

void Fingerprinter::compute(std::span<const float> pcm, std::vector<std::uint32_t>& items) {
  items.clear();
  std::vector<std::int16_t>& s = impl_->pcm16;
  s.resize(pcm.size());
  for (std::size_t i = 0; i < pcm.size(); ++i) {
    const float x = std::isfinite(pcm[i]) ? std::clamp(pcm[i], -1.0f, 1.0f) : 0.0f;
    s[i] = static_cast<std::int16_t>(std::lround(x * 32767.0f));
  }
  ChromaprintContext* ctx = impl_->ctx;
  if (!chromaprint_start(ctx, kFingerprintRate, 1)) fail("chromaprint", "start failed");
  // Fed in blocks: chromaprint takes an int count.
  constexpr std::size_t kBlock = 1 << 20;
  for (std::size_t i = 0; i < s.size(); i += kBlock) {
    const int n = static_cast<int>(std::min(kBlock, s.size() - i));
    if (!chromaprint_feed(ctx, s.data() + i, n)) fail("chromaprint", "feed failed");
  }
  if (!chromaprint_finish(ctx)) fail("chromaprint", "finish failed");
  std::uint32_t* raw = nullptr;
  int size = 0;
  if (!chromaprint_get_raw_fingerprint(ctx, &raw, &size)) fail("chromaprint", "no fingerprint");
  items.assign(raw, raw + std::max(0, size));
  chromaprint_dealloc(raw);
}

std::vector<std::uint32_t> fingerprint(std::span<const float> mono, double sample_rate) {
  std::vector<std::uint32_t> items;
  Fingerprinter f;
  if (sample_rate == kFingerprintRate) {
    f.compute(mono, items);
  } else {
    const std::vector<float> pcm = audio::resample(mono, sample_rate, kFingerprintRate);
    f.compute(pcm, items);
  }
  return items;
}

ReferenceTrack reference_track(std::string name, std::span<const float> mono, double sample_rate) {
  ReferenceTrack t;
  t.name = std::move(name);
  t.duration_s = sample_rate > 0 ? static_cast<double>(mono.size()) / sample_rate : 0.0;
  t.items = fingerprint(mono, sample_rate);
  return t;
}

ReferenceTrack load_reference_track(const std::filesystem::path& audio) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(audio, ec))
    fail(audio.string(), "reference audio not found");
  const audio::AudioBuffer buffer = audio::decode_file(audio);  // names the file on failure
  ReferenceTrack t =
      reference_track(audio.stem().string(), audio::to_mono(buffer), buffer.sample_rate);
  t.path = audio;
  if (t.items.size() < 16)
    fail(audio.string(), "too short to fingerprint (" + std::to_string(t.duration_s) + " s)");
  return t;
}

float bit_error_rate(std::span<const std::uint32_t> query, std::span<const std::uint32_t> reference,
                     int offset, int min_overlap) {
  const int n = static_cast<int>(query.size()), l = static_cast<int>(reference.size());
  const int i0 = std::max(0, -offset), i1 = std::min(n, l - offset);
  if (i1 - i0 < std::max(1, min_overlap)) return 1.0f;
  int bits = 0;
  for (int i = i0; i < i1; ++i)
    bits += std::popcount(query[static_cast<std::size_t>(i)] ^
                          reference[static_cast<std::size_t>(i + offset)]);
  return static_cast<float>(bits) / (32.0f * static_cast<float>(i1 - i0));
}

Alignment align(std::span<const std::uint32_t> query, std::span<const std::uint32_t> reference,
                int min_overlap) {
  Alignment best;
  const int n = static_cast<int>(query.size()), l = static_cast<int>(reference.size());
  min_overlap = std::max(1, min_overlap);
  for (int o = min_overlap - n; o <= l - min_overlap; ++o) {
    const float e = bit_error_rate(query, reference, o, min_overlap);
    if (e < best.bit_error_rate) best.bit_error_rate = e, best.offset = o;
  }
  best.refined = best.offset;
  if (best.bit_error_rate >= 1) return best;
  // The items overlap in time (each sees 16 frames of chroma), so the error rate is smooth
  // across offsets and a parabola through the minimum finds the fraction of an item.
  const float a = bit_error_rate(query, reference, best.offset - 1, min_overlap);
  const float c = bit_error_rate(query, reference, best.offset + 1, min_overlap);
  const float curve = a - 2 * best.bit_error_rate + c;
  if (a < 1 && c < 1 && curve > 1e-6f) best.refined += std::clamp(0.5 * (a - c) / curve, -0.5, 0.5);
  return best;
}

float best_error_away_from(std::span<const std::uint32_t> query,
                           std::span<const std::uint32_t> reference, int offset, int separation,
                           int min_overlap) {
  const int n = static_cast<int>(query.size()), l = static_cast<int>(reference.size());
  min_overlap = std::max(1, min_overlap);
  float best = 1;
  for (int o = min_overlap - n; o <= l - min_overlap; ++o) {
    if (std::abs(o - offset) <= separation) continue;
    best = std::min(best, bit_error_rate(query, reference, o, min_overlap));
  }
  return best;
}

struct SongLocator::Impl {
  std::vector<ReferenceTrack> tracks;
  LocatorOptions options;
  double in_rate = 0;
  std::optional<audio::StreamResampler> resampler;
  std::vector<float> scratch;        // resampler output of one push
  std::vector<float> recent;         // the last input at kFingerprintRate (up to 2 windows)
  std::int64_t recent_start = 0;     // stream sample (kFingerprintRate) of recent[0]
  std::int64_t pushed_in = 0;        // input samples pushed
  std::int64_t last_match_end = -1;  // stream sample the last match ended at
  std::optional<SongMatch> last;
  std::optional<SongMatch> lock;  // the last answer that named a song (keep_lock_s)
  Fingerprinter fingerprinter;
  std::vector<std::uint32_t> query;
  std::vector<std::uint32_t> phase_query;  // the same window from a fraction of an item later
  int matches = 0;

  std::int64_t stream_end() const {
    return recent_start + static_cast<std::int64_t>(recent.size());
  }
  std::optional<SongMatch> match();
};

SongLocator::SongLocator(std::vector<ReferenceTrack> tracks, LocatorOptions options)
    : impl_(std::make_unique<Impl>()) {
  impl_->tracks = std::move(tracks);
  impl_->options = options;
  const std::size_t window = static_cast<std::size_t>(options.window_s * kFingerprintRate);
  impl_->recent.reserve(2 * window + kFingerprintRate);
}

SongLocator::~SongLocator() = default;
SongLocator::SongLocator(SongLocator&&) noexcept = default;
SongLocator& SongLocator::operator=(SongLocator&&) noexcept = default;

const std::vector<ReferenceTrack>& SongLocator::tracks() const { return impl_->tracks; }
double SongLocator::time_s() const {
  return impl_->in_rate > 0 ? impl_->pushed_in / impl_->in_rate : 0.0;
}
int SongLocator::matches() const { return impl_->matches; }

void SongLocator::push(std::span<const float> mono, double sample_rate) {
  Impl& m = *impl_;
  if (!(sample_rate > 0) || !std::isfinite(sample_rate)) fail("song locator", "bad sample rate");
  if (sample_rate != m.in_rate) {
    // A new stream: nothing before it is comparable.
    m.in_rate = sample_rate;
    m.resampler.reset();
    if (sample_rate != kFingerprintRate) m.resampler.emplace(sample_rate, kFingerprintRate);
    m.recent.clear();
    m.recent_start = 0;
    m.pushed_in = 0;
    m.last_match_end = -1;
    m.last.reset();
    m.lock.reset();
  }
  m.pushed_in += static_cast<std::int64_t>(mono.size());
  if (m.resampler) {
    m.scratch.clear();
    m.resampler->push(mono, m.scratch);
    m.recent.insert(m.recent.end(), m.scratch.begin(), m.scratch.end());
  } else {
    m.recent.insert(m.recent.end(), mono.begin(), mono.end());
  }
  // Keep one window; trim only past two, so the move is rare (and never reallocates).
  const std::size_t window = static_cast<std::size_t>(m.options.window_s * kFingerprintRate);
  if (m.recent.size() > 2 * window) {
    const std::size_t drop = m.recent.size() - window;
    m.recent.erase(m.recent.begin(), m.recent.begin() + static_cast<std::ptrdiff_t>(drop));
    m.recent_start += static_cast<std::int64_t>(drop);
  }
}

std::optional<SongMatch> SongLocator::locate() {
  Impl& m = *impl_;
  const std::int64_t end = m.stream_end();
  const auto every = static_cast<std::int64_t>(m.options.match_every_s * kFingerprintRate);
  if (m.last_match_end >= 0 && end - m.last_match_end < every) {
    if (!m.last) return std::nullopt;
    // Between matches: the last one, carried on by the time since.
    SongMatch s = *m.last;
    const double now = static_cast<double>(m.pushed_in) / m.in_rate;
    s.position_s += now - s.time_s;
    s.time_s = now;
    return s;
  }
  m.last_match_end = end;
  m.last = m.match();
  if (m.last) m.lock = m.last;
  return m.last;
}

std::optional<SongMatch> SongLocator::Impl::match() {
  const std::size_t window = static_cast<std::size_t>(options.window_s * kFingerprintRate);
  const std::size_t have = std::min(window, recent.size());
  const double first_s = std::clamp(options.first_window_s, 0.0, options.min_window_s);
  if (tracks.empty() || have < static_cast<std::size_t>(first_s * kFingerprintRate))
    return std::nullopt;
  // A window shorter than min_window_s is matched whole, against the stricter threshold.
  const bool short_window =
      have < static_cast<std::size_t>(options.min_window_s * kFingerprintRate);
  // The threshold rises linearly from first_max_bit_error_rate at first_window_s to
  // max_bit_error_rate at min_window_s, as the best offset of unrelated audio does.
  float max_error = options.max_bit_error_rate;
  if (short_window) {
    const double f = (static_cast<double>(have) / kFingerprintRate - first_s) /
                     std::max(1e-6, options.min_window_s - first_s);
    max_error = std::min(max_error, static_cast<float>(options.first_max_bit_error_rate +
                                                       f * (options.max_bit_error_rate -
                                                            options.first_max_bit_error_rate)));
  }
  const std::span<const float> pcm(recent.data() + (recent.size() - have), have);
  double energy = 0;
  for (float x : pcm) energy += static_cast<double>(x) * x;
  if (std::sqrt(energy / static_cast<double>(have)) < options.min_rms) return std::nullopt;
  ++matches;
  fingerprinter.compute(pcm, query);
  const double item_s = Fingerprinter::item_seconds();
  const int min_overlap =
      std::max(8, short_window ? static_cast<int>(query.size()) : items_for(options.min_window_s));
  if (static_cast<int>(query.size()) < min_overlap) return std::nullopt;
  const std::int64_t start = stream_end() - static_cast<std::int64_t>(have);
  const double t0 = static_cast<double>(start) / kFingerprintRate;  // stream time of item 0
  // Resampled sample n is input time n / 11025 (soxr aligns them); the resampler only holds
  // the newest input back, so the match is carried to the input's end: the song is at
  // position_s as the last pushed sample plays.
  const double now = static_cast<double>(pushed_in) / in_rate;

  int best_track = -1;
  Alignment best;
  for (std::size_t t = 0; t < tracks.size(); ++t) {
    const Alignment a = align(query, tracks[t].items, min_overlap);
    if (a.bit_error_rate < best.bit_error_rate) best = a, best_track = static_cast<int>(t);
  }
  // Continuity: the offset the last answer predicts, if it still fits about as well.
  const std::optional<SongMatch>& from =
      last ? last : (lock && now - lock->time_s <= options.keep_lock_s ? lock : last);
  bool continues = false;  // the answer carries on from the last one (not a switch or seek)
  if (from) {
    const std::span<const std::uint32_t> ref = tracks[static_cast<std::size_t>(from->track)].items;
    const double predicted = (from->position_s + (t0 - from->time_s)) / item_s;
    const int o = static_cast<int>(std::lround(predicted));
    Alignment keep;
    for (int d = -1; d <= 1; ++d) {
      const float e = bit_error_rate(query, ref, o + d, min_overlap);
      if (e < keep.bit_error_rate) keep.bit_error_rate = e, keep.offset = o + d;
    }
    // Not asked to fit under max_error itself: a prediction that fits about as well as the
    // best offset stands, and when both read too high (a noisy window inside a repeated
    // passage) there is no answer rather than a jump to the other repeat.
    if (keep.bit_error_rate <= best.bit_error_rate + options.keep_margin &&
        !(best_track == from->track && std::abs(best.offset - keep.offset) <= 1)) {
      keep.refined = keep.offset;
      best = keep;
      best_track = from->track;
    }
    continues = best_track == from->track && std::abs(best.offset - o) <= 1;
  }
  if (best_track < 0 || best.bit_error_rate > max_error) return std::nullopt;
  if (!continues && options.ambiguity_margin > 0) {
    // A cold start, or a new place (another song, a seek): a passage the song repeats is no
    // answer yet. (Other tracks are not asked: two files of one song would then never be
    // told apart, and either answer is right.)
    // The repeats of a passage sit at arbitrary fractions of an item from the query's grid,
    // and half an item off reads about 0.05 worse than aligned. So the query is also
    // fingerprinted from 1/P, 2/P ... of an item later, and each place reads its best phase.
    // Like with like: when the best offset hangs over an end of the reference (just after a
    // switch, the old song's part of the window may hang before the start), its error is
    // over the items that overlap, and every other place is judged on those items alone.
    const std::span<const std::uint32_t> ref = tracks[static_cast<std::size_t>(best_track)].items;
    const int separation = static_cast<int>(std::lround(options.ambiguity_separation_s / item_s));
    const auto elsewhere_on_overlap = [&](std::span<const std::uint32_t> q, int offset) {
      const int n = static_cast<int>(q.size()), l = static_cast<int>(ref.size());
      const int i0 = std::clamp(-offset, 0, n), i1 = std::clamp(l - offset, i0, n);
      const std::span<const std::uint32_t> part =
          q.subspan(static_cast<std::size_t>(i0), static_cast<std::size_t>(i1 - i0));
      return best_error_away_from(part, ref, offset + i0, separation,
                                  std::max(1, static_cast<int>(part.size())));
    };
    float here = best.bit_error_rate;
    float elsewhere = elsewhere_on_overlap(query, best.offset);
    const int phases = std::max(1, options.ambiguity_phases);
    for (int k = 1; k < phases; ++k) {
      const auto shift = static_cast<std::size_t>(kItemSamples * k / phases);
      fingerprinter.compute(pcm.subspan(shift), phase_query);
      const int overlap = std::min(min_overlap, static_cast<int>(phase_query.size()));
      for (int d = 0; d <= 1; ++d)  // item i now sits k/P of an item after best.offset + i
        here = std::min(here, bit_error_rate(phase_query, ref, best.offset + d, overlap));
      elsewhere = std::min(elsewhere, elsewhere_on_overlap(phase_query, best.offset));
    }
    if (elsewhere < here + options.ambiguity_margin) return std::nullopt;
  }
  SongMatch s;
  s.track = best_track;
  s.bit_error_rate = best.bit_error_rate;
  s.time_s = now;
  s.position_s = best.refined * item_s + (now - t0);
  return s;
}

}  // namespace dancecraft::analysis

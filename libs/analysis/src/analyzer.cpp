#include "dancecraft/analysis/analyzer.hpp"

#include <time.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <iostream>
#include <optional>

#include "dancecraft/analysis/bass_onsets.hpp"
#include "dancecraft/analysis/beat_dbn.hpp"
#include "dancecraft/analysis/beatnet.hpp"
#include "dancecraft/analysis/energy.hpp"
#include "dancecraft/analysis/meter.hpp"
#include "dancecraft/analysis/music_type.hpp"
#include "dancecraft/analysis/tempo_octave.hpp"
#include "dancecraft/analysis/tempo_tracker.hpp"
#include "dancecraft/analysis/yamnet.hpp"
#include "dancecraft/audio/decode.hpp"
#include "dancecraft/audio/resample.hpp"
#include "dancecraft/audio/sanitize.hpp"
#include "dancecraft/core/error.hpp"

namespace dancecraft::analysis {

struct AnalyzerModels {
  std::optional<YamnetModel> yamnet;
  std::array<std::optional<BeatNetModel>, 3> beatnet;
  std::optional<MusicTypeHead> head;
  std::optional<TempoOctaveCorrector> octave;
};

std::filesystem::path default_tempo_octave() {
  return std::filesystem::path(DANCECRAFT_REPO_MODELS) / "tempo_octave.json";
}

std::filesystem::path default_music_type_head() {
  return std::filesystem::path(DANCECRAFT_REPO_MODELS) / "music_type_head.json";
}

std::shared_ptr<const AnalyzerModels> load_analyzer_models(const std::filesystem::path& models_dir,
                                                           const std::filesystem::path& head_file) {
  auto m = std::make_shared<AnalyzerModels>();
  m->yamnet.emplace(models_dir / "yamnet" / "yamnet.safetensors");
  for (int i = 0; i < 3; ++i)
    m->beatnet[static_cast<std::size_t>(i)].emplace(BeatNetModel::file_in(models_dir, i + 1));
  // The repository's tempo-octave corrector: missing = no correction; damaged = a warning and
  // no correction.
  if (const auto oct = default_tempo_octave(); std::filesystem::exists(oct)) {
    try {
      m->octave = load_tempo_octave(oct);
    } catch (const Error& e) {
      std::cerr << "warning: " << e.what() << "; tempo is reported without octave correction\n";
    }
  }
  if (head_file == "none") return m;  // the rule decides
  const std::filesystem::path head = head_file.empty() ? default_music_type_head() : head_file;
  if (!head_file.empty()) {
    if (!std::filesystem::exists(head)) fail(head.string(), "music-type head not found");
    m->head = load_music_type_head(head);
  } else if (std::filesystem::exists(head)) {
    // The repository's own head: if it is damaged, say so and let the rule decide rather
    // than refuse to listen at all.
    try {
      m->head = load_music_type_head(head);
    } catch (const Error& e) {
      std::cerr << "warning: " << e.what() << "; music type falls back to the rule\n";
    }
  }
  return m;
}

std::shared_ptr<const AnalyzerModels> load_analyzer_models(
    const std::filesystem::path& models_dir) {
  return load_analyzer_models(models_dir, {});
}

bool has_music_type_head(const AnalyzerModels& models) { return models.head.has_value(); }
bool has_tempo_octave(const AnalyzerModels& models) { return models.octave.has_value(); }

namespace {

double thread_cpu_us() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e6 + static_cast<double>(ts.tv_nsec) * 1e-3;
}

// Exponential smoothing of YAMNet's genre and mood scores over hops: a time constant of
// about 3 s, so they describe the same stretch as the other descriptors without flicker.
constexpr float kSlowAlpha = 0.1f;
// Music presence reacts within a hop or two: the latest patch weighs most.
constexpr float kFastAlpha = 0.6f;
// A hop quieter than this (mean square, dBFS of a sine) is silence at once, without waiting
// for the 3 s loudness window to empty.
constexpr float kSilentHopDb = -60.f;
// Silent hops in a row that end a piece: the tracker then drops the beats it holds (its comb
// looks back 5 s, longer than a pause between tracks). One hop is not enough: MIDI renders
// fall to digital silence for a hop in a rest, and a slow blues restarted there read twice
// its tempo for 4 s (bench_musictype, held out: 85.53 % per hop on one hop, 85.76 % on two,
// the same on three, 85.82 % never restarting).
constexpr int kRestartSilentHops = 2;
// Novelty rising through this marks a boundary for the tempo tracker (a song cut, say). Within
// songs it also rises at section changes; the tracker only acts on a boundary whose beats no
// longer fit its tempo, and a false one every 3 s costs 0.4 points of ACC1 (bench_tempo_tune
// --set false_boundary_every_s=3), so the threshold is set low. Cuts read 0.5-0.8, sections
// inside a song up to about 0.5.
constexpr float kNoveltyBoundary = 0.35f;
// Descriptor::cut is set at most once in this long. After a cut the references of the views
// still hold the last song for a few seconds (the two-view score's reference is 1.2-3.9 s old),
// and the tracker's beat grid is still re-locking: with a 1 s hold the new songs read 2.7 false
// cuts a minute after their first 3 s, with 3 s 2.0 (bench_song_cut, train; steady songs 2.5
// and 2.1 a minute, cuts within 1 s 76.4 % and 75.5 %).
constexpr double kCutRefractory_s = 3.0;
// The song-cut evidence (set in finish_hop(); docs/analysis.md "Song cuts"):
// weights of its five views and its offset, fitted by logistic regression on the corpus'
// training split (hops 0.3-1.0 s after a cut against hops inside steady songs) and rounded.
constexpr float kCutWeightEmbedding = 0.5f, kCutWeightMel = 1.5f, kCutWeightUnheard = 10.f,
                kCutWeightBeats2 = 1.0f, kCutWeightBeats3 = 0.75f, kCutOffset = 4.f;
// The beat test: phases tried per period, and the frames either side of a grid point.
constexpr int kCutPhases = 24;
constexpr long kCutBeatTolerance = 1;
constexpr float kNoEvidence = -1e9f;
// A log-mel frame whose mean over the bands is below this is near digital silence (the floor
// is ln(0.001) = -6.9).
constexpr float kCutSilentLogMel = -6.5f;

}  // namespace

struct Analyzer::State {
  std::shared_ptr<const AnalyzerModels> models;
  AnalyzerOptions options;
  double rate;
  std::size_t hop_samples;
  std::size_t in_hop = 0;  // input samples of the current hop so far
  std::size_t total_in = 0;
  std::size_t hops = 0;
  double hop_square_sum = 0;
  audio::SampleHealth health;

  std::vector<float> chunk;  // sanitised copy of the pushed block
  EnergyMeter energy;
  audio::StreamResampler to16, to22;
  std::vector<float> out16, out22;

  // YAMNet: the last 0.975 s at 16 kHz in a ring, unrolled into `patch_wave` per hop.
  std::vector<float> ring16;
  std::size_t total16 = 0;
  std::vector<float> patch_wave, mel;
  YamnetFrontend frontend;
  YamnetWorkspace ws;
  YamnetOutput yout;
  std::array<float, 521> fast_scores{}, slow_scores{};
  std::vector<float> embedding_mean;
  bool have_scores = false;
  // The embeddings of the last kNoveltyRing patches (a ring by hop): the head's mean of the
  // newest two, and Descriptor::novelty.
  static constexpr std::size_t kNoveltyRing = 15;
  std::array<std::vector<float>, kNoveltyRing> past_embeddings;
  std::size_t yamnet_runs = 0;
  float novelty = -1;
  // The song-cut score (Descriptor::cut_score): the mean log-mel of the newest 0.3 s of each
  // hop's patch, in the same ring as the embeddings, and the last hop a cut was reported.
  std::array<std::array<float, YamnetFrontend::kBands>, kNoveltyRing> past_mel{};
  float cut_score = -1;
  double last_cut_s = -1e9;
  // The song-cut evidence. Its views: the embedding and log-mel distances of cut_score
  // (each over the value where it alone would report), the newest patch's distance to the
  // nearest of the patches 1.5-12 s old (kUnheardRing), and the beat test over the last 2 and
  // 3 hops. The last kMaxCutHops evidences, newest first, for the run of cut_hops.
  static constexpr std::size_t kUnheardRing = 40;
  std::array<std::vector<float>, kUnheardRing> unheard_embeddings;
  std::array<float, kUnheardRing> unheard_norms{};
  float embedding_view = 0, mel_view = 0, unheard_view = 0;
  static constexpr int kMaxCutHops = 4;
  std::array<float, kMaxCutHops> cut_evidences{kNoEvidence, kNoEvidence, kNoEvidence, kNoEvidence};
  bool cut_run_before = false;  // the last hop's run of cut_hops was at the threshold
  std::array<float, Analyzer::kCutTerms> cut_terms{};
  // For the beat test: the combined activation the tracker combs (newest kCombRing frames),
  // and for the last kGridRing hops the tracker's grid (raw tempo, last beat) and the frame
  // count at the hop's end.
  static constexpr std::size_t kCombRing = 256, kGridRing = 8;
  std::array<float, kCombRing> comb_ring{};
  std::size_t comb_frames = 0;
  std::array<float, kGridRing> grid_bpm{};
  std::array<double, kGridRing> grid_last_beat{};
  std::array<std::size_t, kGridRing> grid_frames{};
  bool newest_has_silence = false;  // a near-silent frame in the newest 0.3 s: a stop, not a cut

  // BeatNet, streaming, then the tempo tracker over its beat activation.
  BeatNetFeatures features;
  std::array<BeatNetState, 3> lstm;  // one per BeatNet model
  BeatNetOutput bout;
  std::vector<float> frames;
  std::vector<float> activation;  // beat + downbeat, per frame
  std::vector<float> act_beat, act_down, act_kick, act_bass;
  TempoTracker tempo;
  MeterTracker meter;  // beats to the bar, on the tracker's grid
  BassOnsets bass;     // kick and bass onsets added to the beat activation the tracker combs
  std::array<float, 10> hop_peaks{};  // per-hop activation peaks over the last 3 s

  // The paper's method: the last 3 s of (beat, downbeat) activations for the DBN.
  std::vector<float> act_ring, act_window;
  std::size_t act_frames = 0;
  DbnWorkspace dbn;
  DbnOptions dbn_options;
  std::vector<double> dbn_scratch;
  std::array<float, 5> dbn_tempi{};
  std::size_t dbn_count = 0;
  int silent_hops = 0;  // in a row

  double cpu_since_hop = 0;
  std::vector<float> last_features;
  std::vector<float> octave_features =
      std::vector<float>(static_cast<std::size_t>(kOctaveFeatures), 0.f);
  std::array<float, kOctaveMultipliers.size()> octave_p{};
  TempoOctaveSmoother octave_smoother;
  float raw_bpm = 0;

  State(std::shared_ptr<const AnalyzerModels> m, double r, AnalyzerOptions o)
      : models(std::move(m)),
        options(o),
        rate(r),
        hop_samples(static_cast<std::size_t>(std::lround(r * kHopSeconds))),
        energy(r, kWindowSeconds),
        to16(r, YamnetFrontend::kSampleRate),
        to22(r, BeatNetFeatures::kSampleRate),
        ring16(YamnetFrontend::kPatchSamples, 0.f),
        patch_wave(YamnetFrontend::kPatchSamples, 0.f),
        embedding_mean(YamnetOutput::kEmbedding, 0.f),
        bass(o.bass_onsets) {
    for (auto& e : past_embeddings) e.assign(YamnetOutput::kEmbedding, 0.f);
    for (auto& e : unheard_embeddings) e.assign(YamnetOutput::kEmbedding, 0.f);
    act_ring.assign(2 * 150, 0.f);
    act_window.reserve(2 * 150);
    chunk.reserve(hop_samples);
    mel.reserve(static_cast<std::size_t>(YamnetModel::kPatchValues));
    out16.reserve(hop_samples + 1024);
    out22.reserve(hop_samples + 1024);
    frames.reserve(64 * BeatNetFeatures::kFeatures);
    activation.reserve(64);
    act_beat.reserve(64);
    act_down.reserve(64);
    act_kick.reserve(64);
    act_bass.reserve(64);
  }

  void feed(std::span<const float> block) {
    chunk.assign(block.begin(), block.end());
    const audio::SampleHealth h = audio::sanitize(chunk);
    health.non_finite += h.non_finite;
    health.clipped += h.clipped;
    health.samples += h.samples;
    for (float s : chunk) hop_square_sum += static_cast<double>(s) * s;
    energy.push(chunk);

    out16.clear();
    to16.push(chunk, out16);
    for (float s : out16) ring16[total16++ % ring16.size()] = s;

    out22.clear();
    to22.push(chunk, out22);
    frames.clear();
    features.push(out22, frames);
    activation.clear();
    act_beat.clear();
    act_down.clear();
    act_kick.clear();
    act_bass.clear();
    const std::size_t n = frames.size() / BeatNetFeatures::kFeatures;
    const auto primary = static_cast<std::size_t>(std::clamp(options.beatnet_model, 1, 3) - 1);
    for (std::size_t f = 0; f < n; ++f) {
      const std::span<const float, BeatNetModel::kInput> in(
          frames.data() + f * BeatNetFeatures::kFeatures, BeatNetModel::kInput);
      models->beatnet[primary]->step(in, lstm[primary], bout);
      const float beat = bout.softmax[0], down = bout.softmax[1];
      activation.push_back(beat + down);
      const std::size_t slot = act_frames++ % 150;
      act_ring[2 * slot] = beat;
      act_ring[2 * slot + 1] = down;
      // The tracker's input: the ensemble's mean, plus the kick and bass onsets.
      float mean_beat = beat, mean_down = down;
      if (options.beatnet_ensemble &&
          options.tempo_method == TempoMethod::kComb) {  // the DBN reads model 1
        for (std::size_t k = 0; k < lstm.size(); ++k) {
          if (k == primary) continue;
          models->beatnet[k]->step(in, lstm[k], bout);
          mean_beat += bout.softmax[0];
          mean_down += bout.softmax[1];
        }
        mean_beat /= static_cast<float>(lstm.size());
        mean_down /= static_cast<float>(lstm.size());
      }
      const std::array<float, 2> flux = low_band_flux(in);
      act_beat.push_back(bass.options().enabled() ? bass.boost(flux, mean_beat) : mean_beat);
      act_down.push_back(mean_down);
      act_kick.push_back(flux[0]);
      act_bass.push_back(flux[1]);
      comb_ring[comb_frames++ % kCombRing] = act_beat.back() + mean_down;
    }
    if (!activation.empty()) {
      float& peak = hop_peaks[hops % hop_peaks.size()];
      for (float a : activation) peak = std::max(peak, a);
    }
    // Beats and downbeats apart: the tracker checks each tempo's fit to a bar of 2, 3 or 4.
    tempo.push(act_beat, act_down);
    meter.push(act_beat, act_down, act_kick, act_bass);
  }

  void run_yamnet() {
    // The newest 15600 samples, oldest first; zeros before the stream began.
    const std::size_t n = ring16.size();
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t age = n - i;  // 1 = newest
      patch_wave[i] = total16 >= age ? ring16[(total16 - age) % n] : 0.f;
    }
    mel.clear();
    frontend.log_mel_frames(patch_wave, mel);
    models->yamnet->run(mel, yout, ws);
    if (!have_scores) {
      fast_scores = yout.scores;
      slow_scores = yout.scores;
      have_scores = true;
    }
    for (std::size_t c = 0; c < fast_scores.size(); ++c) {
      fast_scores[c] += kFastAlpha * (yout.scores[c] - fast_scores[c]);
      slow_scores[c] += kSlowAlpha * (yout.scores[c] - slow_scores[c]);
    }
    std::copy(yout.embedding.begin(), yout.embedding.end(),
              past_embeddings[yamnet_runs % kNoveltyRing].begin());
    {
      auto& u = unheard_embeddings[yamnet_runs % kUnheardRing];
      std::copy(yout.embedding.begin(), yout.embedding.end(), u.begin());
      double square = 0;
      for (float v : u) square += static_cast<double>(v) * v;
      unheard_norms[yamnet_runs % kUnheardRing] = static_cast<float>(std::sqrt(square));
    }
    ++yamnet_runs;
    // The head sees the mean of the newest two patches (1.3 s of audio; the first one twice).
    const std::vector<float>& e0 = past_embeddings[(yamnet_runs - 1) % kNoveltyRing];
    const std::vector<float>& e1 =
        past_embeddings[(yamnet_runs - (yamnet_runs >= 2 ? 2 : 1)) % kNoveltyRing];
    for (std::size_t i = 0; i < embedding_mean.size(); ++i)
      embedding_mean[i] = 0.5f * (e0[i] + e1[i]);
    // Novelty: that mean against the mean of ten patches that ended before those two began
    // (6 to 15 hops back: 4.5 s to 1.5 s ago).
    if (yamnet_runs >= kNoveltyRing)
      novelty = static_cast<float>(distance_to_past(embedding_mean, 6, kNoveltyRing));
    cut_score = song_cut_score();
  }

  // The cosine distance (0..2) between `now` and the sum of the embeddings `first` to `last`
  // patches back (1 = the newest); 0 when either is all zeros.
  double distance_to_past(std::span<const float> now, std::size_t first, std::size_t last) const {
    double dot = 0, a = 0, b = 0;
    for (std::size_t i = 0; i < now.size(); ++i) {
      float ref = 0;
      for (std::size_t k = first; k <= last; ++k)
        ref += past_embeddings[(yamnet_runs - k) % kNoveltyRing][i];
      dot += static_cast<double>(now[i]) * ref;
      a += static_cast<double>(now[i]) * now[i];
      b += static_cast<double>(ref) * ref;
    }
    return a > 0 && b > 0 ? 1.0 - dot / std::sqrt(a * b) : 0.0;
  }

  // How sharply the sound changed in the last second, from two views that fail in different
  // places: (a) the cosine distance between the newest patch's embedding alone (0.975 s) and
  // the mean of the ten patches that ended 1.2-3.9 s ago, and (b) the mean over mel bands of
  // |newest 0.6 s - the 3 s that ended 0.3 s before it| / (that 3 s's spread + 0.5), on the
  // newest 0.3 s of each hop's log-mel (the gap keeps a half-new slice out of the reference).
  // The older novelty waits for two wholly new patches (about 1 s after a cut); this reads the
  // first 0.4-0.7 s. Each is divided by the value where it alone would report (0.35, 0.8) and
  // the two averaged, so one view on its own rarely reaches 1. Chosen on the corpus' training
  // split with bench_song_cut (docs/analysis.md). -1 until 14 patches exist.
  float song_cut_score() {
    auto& slot = past_mel[(yamnet_runs - 1) % kNoveltyRing];
    slot.fill(0.f);
    const std::size_t frames_in_patch = mel.size() / YamnetFrontend::kBands;
    const std::size_t from = frames_in_patch >= 30 ? frames_in_patch - 30 : 0;
    newest_has_silence = false;
    for (std::size_t f = from; f < frames_in_patch; ++f) {
      float level = 0;
      for (std::size_t b = 0; b < slot.size(); ++b) {
        slot[b] += mel[f * YamnetFrontend::kBands + b];
        level += mel[f * YamnetFrontend::kBands + b];
      }
      newest_has_silence |= level / static_cast<float>(slot.size()) < kCutSilentLogMel;
    }
    for (float& v : slot) v /= static_cast<float>(std::max<std::size_t>(1, frames_in_patch - from));
    if (yamnet_runs < 14) return -1.f;
    const double embedding_distance =
        distance_to_past(past_embeddings[(yamnet_runs - 1) % kNoveltyRing], 5, 14);
    double z = 0;
    for (std::size_t band = 0; band < YamnetFrontend::kBands; ++band) {
      const double newest = 0.5 * (past_mel[(yamnet_runs - 1) % kNoveltyRing][band] +
                                   past_mel[(yamnet_runs - 2) % kNoveltyRing][band]);
      double m = 0, q = 0;
      for (std::size_t k = 4; k <= 13; ++k) {
        const double v = past_mel[(yamnet_runs - k) % kNoveltyRing][band];
        m += v;
        q += v * v;
      }
      m /= 10;
      z += std::abs(newest - m) / (std::sqrt(std::max(0.0, q / 10 - m * m)) + 0.5);
    }
    const double mel_distance = z / YamnetFrontend::kBands;
    embedding_view = static_cast<float>(embedding_distance / 0.35);
    mel_view = static_cast<float>(mel_distance / 0.8);
    unheard_view = static_cast<float>(unheard_distance());
    return static_cast<float>(0.5 * (embedding_view + mel_view));
  }

  // The cosine distance between the newest patch's embedding and the nearest of the patches
  // 5 to 40 hops back (1.5-12 s; those the stream has): 0 when the song played something like
  // it lately. A bar, a chord or a riff comes back within a song; after a cut, nothing heard
  // before is near.
  double unheard_distance() const {
    const auto& now = unheard_embeddings[(yamnet_runs - 1) % kUnheardRing];
    const double now_norm = unheard_norms[(yamnet_runs - 1) % kUnheardRing];
    double nearest = 1;
    const std::size_t have = std::min(yamnet_runs, kUnheardRing);
    for (std::size_t k = 5; k <= have; ++k) {
      const std::size_t slot = (yamnet_runs - k) % kUnheardRing;
      const auto& e = unheard_embeddings[slot];
      double dot = 0;
      for (std::size_t i = 0; i < now.size(); ++i) dot += static_cast<double>(now[i]) * e[i];
      const double norms = now_norm * unheard_norms[slot];
      nearest = std::min(nearest, norms > 0 ? 1 - dot / norms : 1.0);
    }
    return nearest;
  }

  // The beat test: does the tracker's grid of `lag` hops ago still fit the activation since
  // then? For the tracker's period P, the comb over those frames (the mean over the grid
  // points of the highest activation within one frame) at the old grid's phase and at 24
  // phases across P: (own - mean) / (best - mean) is 1 when the old grid is still the best
  // fit and about 0 or below when the beats moved (a song cut; a section change keeps them).
  // Returns 1 - that, clamped to 0..2; 0 (no evidence) without a grid or without beats.
  float beat_break(std::size_t lag) const {
    if (hops < lag) return 0;
    const std::size_t then = (hops - lag) % kGridRing;
    const float bpm = grid_bpm[then];
    const double last_beat = grid_last_beat[then];
    const long lo = static_cast<long>(grid_frames[then]), hi = static_cast<long>(comb_frames);
    if (bpm <= 0 || last_beat <= 0 || hi - lo < 5 || hi - lo >= static_cast<long>(kCombRing))
      return 0;
    const double period = 60.0 / bpm * BeatNetFeatures::kFps;
    const double anchor = last_beat * BeatNetFeatures::kFps;
    const auto comb = [&](double a) {
      double sum = 0;
      int n = 0;
      for (double g = a + std::ceil((static_cast<double>(lo) - a) / period) * period;
           g < static_cast<double>(hi); g += period) {
        const long c = std::lround(g);
        float peak = 0;
        for (long f = std::max(lo, c - kCutBeatTolerance);
             f < std::min(hi, c + kCutBeatTolerance + 1); ++f)
          peak = std::max(peak, comb_ring[static_cast<std::size_t>(f) % kCombRing]);
        sum += peak;
        ++n;
      }
      return n ? sum / n : 0.0;
    };
    const double own = comb(anchor);
    double mean = 0, best = 0;
    for (int k = 0; k < kCutPhases; ++k) {
      const double v = comb(anchor + period * k / kCutPhases);
      mean += v;
      best = std::max(best, v);
    }
    mean /= kCutPhases;
    if (best - mean <= 1e-3) return 0;
    return static_cast<float>(1 - std::clamp((own - mean) / (best - mean), -1.0, 1.0));
  }

  TempoEstimate dbn_tempo(double now_s) {
    TempoEstimate est;
    const std::size_t have = std::min<std::size_t>(act_frames, 150);
    act_window.resize(2 * have);
    for (std::size_t i = 0; i < have; ++i) {
      const std::size_t slot = (act_frames - have + i) % 150;
      act_window[2 * i] = act_ring[2 * slot];
      act_window[2 * i + 1] = act_ring[2 * slot + 1];
    }
    const double t0 = static_cast<double>(act_frames - have) / BeatNetFeatures::kFps;
    const DbnWindowTempo w =
        dbn_window_tempo(act_window, t0, /*bars=*/true, dbn_options, dbn, dbn_scratch);
    const float window_bpm = w.bpm;
    if (w.bpm > 0) est.last_beat_s = w.last_beat_s;
    dbn_tempi[dbn_count++ % dbn_tempi.size()] = window_bpm;
    std::vector<float> recent;
    for (std::size_t i = 0; i < std::min(dbn_count, dbn_tempi.size()); ++i)
      if (dbn_tempi[i] > 0) recent.push_back(dbn_tempi[i]);
    if (recent.empty()) return est;
    std::nth_element(recent.begin(),
                     recent.begin() + static_cast<std::ptrdiff_t>(recent.size() / 2), recent.end());
    est.bpm = recent[recent.size() / 2];
    est.raw_bpm = window_bpm;
    est.confidence = static_cast<float>(recent.size()) / static_cast<float>(dbn_tempi.size());
    predict_next_beat(est, now_s);
    return est;
  }

  // One hop's descriptor, as the list of its steps in order: each step reads what the ones
  // before it left in the State.
  Descriptor finish_hop() {
    Descriptor d;
    const float hop_db = measure_energy(d);
    TempoEstimate t = track_tempo(d.time_s);
    forget_tempo_in_silence(hop_db, t);
    const std::array<float, 2> beat_breaks = test_and_keep_beat_grid(t);
    const float beat_strength = mean_beat_peak();
    listen(d.time_s);
    const float tracker_bpm = t.bpm;
    const float pace_bpm = correct_tempo_octave(t, d, beat_strength);
    report_tempo_and_metre(t, d);
    classify_music(d, t.confidence, tracker_bpm, pace_bpm, beat_strength, hop_db);
    weigh_cut_evidence(beat_breaks);
    decide_cut(d);
    report_yamnet_scores(d);
    end_hop();
    return d;
  }

  // Loudness and energy: the dancer's intensity, and the hop's own level, which tells silence
  // at once. Returns that level in dB.
  float measure_energy(Descriptor& d) const {
    d.time_s = static_cast<double>(total_in) / rate;
    d.intensity = energy.intensity();
    d.energy = energy.energy();
    d.loudness_lufs = energy.loudness_lufs();
    d.bad_samples = health.non_finite;
    d.clipped_fraction = static_cast<float>(health.clipped_fraction());
    return 10.f *
           std::log10(static_cast<float>(2.0 * hop_square_sum /
                                         static_cast<double>(std::max<std::size_t>(1, in_hop))) +
                      1e-12f);
  }

  // The tempo and beat grid from the method the options chose: the comb tracker or the paper's
  // DBN.
  TempoEstimate track_tempo(double now_s) {
    TempoEstimate t = tempo.update(now_s);
    if (options.tempo_method == TempoMethod::kDbnWindow) t = dbn_tempo(now_s);
    return t;
  }

  // BeatNet finds faint "beats" in room tone; silence has no tempo, and the next song must
  // not inherit the last one's: a silent hop forgets the filter's belief, and a pause of
  // kRestartSilentHops also the beats in the comb's window.
  void forget_tempo_in_silence(float hop_db, TempoEstimate& t) {
    silent_hops = hop_db < kSilentHopDb ? silent_hops + 1 : 0;
    if (silent_hops == 0) return;
    if (silent_hops >= kRestartSilentHops) {
      tempo.restart();
      meter.restart();
      act_frames = 0;  // the paper's DBN window (--tempo dbn) starts afresh too
      // BeatNet's LSTM too, as at the start of a stream: after a 1 s pause its state still
      // held the last song, and circles after welcome to osu read 14.7 % ACC1 over its
      // first 10 s against 76.5 % with the reset (bench_reaction, "pause between songs").
      for (auto& l : lstm) l.reset();
      bass.reset();
    } else {
      tempo.reset();
    }
    dbn_count = 0;
    dbn_tempi = {};
    t = TempoEstimate{};
  }

  // The song cut's beat test reads the grids of the hops before this one; then this hop's is
  // kept for the hops after it.
  std::array<float, 2> test_and_keep_beat_grid(const TempoEstimate& t) {
    const std::array<float, 2> breaks{beat_break(2), beat_break(3)};
    grid_bpm[hops % kGridRing] = t.bpm;
    grid_last_beat[hops % kGridRing] = t.last_beat_s;
    grid_frames[hops % kGridRing] = comb_frames;
    return breaks;
  }

  // Beat strength, the mean of the per-hop activation peaks in hop_peaks' window: how clearly
  // there is a beat, for the music type and the octave corrector.
  float mean_beat_peak() const {
    float beat_strength = 0;
    const std::size_t window_hops = std::min<std::size_t>(hops + 1, hop_peaks.size());
    for (std::size_t i = 0; i < window_hops; ++i) beat_strength += hop_peaks[i];
    beat_strength /= static_cast<float>(window_hops);
    return beat_strength;
  }

  // YAMNet hears the newest patch (presence, genre, mood, novelty, the cut's views), and a rise
  // in novelty tells the tempo tracker of a boundary.
  void listen(double now_s) {
    if (!options.run_yamnet || !models->yamnet) return;
    const float before = novelty;
    run_yamnet();
    // The newest patch began 0.975 s ago and is wholly new: the boundary is placed there.
    if (novelty >= kNoveltyBoundary && before < kNoveltyBoundary && before >= 0)
      tempo.mark_boundary(now_s - static_cast<double>(YamnetFrontend::kPatchSamples) /
                                      YamnetFrontend::kSampleRate);
  }

  // The tempo-octave corrector (tempo_octave.hpp) on the comb tracker's tempo: the tracker
  // keeps its own estimate; the Descriptor reports T * m and the beat grid follows it.
  // Returns the tempo slow/fast is read from.
  float correct_tempo_octave(TempoEstimate& t, const Descriptor& d, float beat_strength) {
    raw_bpm = t.bpm;
    float pace_bpm = t.bpm;
    if (options.tempo_method != TempoMethod::kComb) return pace_bpm;
    TempoOctaveInput oi;
    oi.bpm = t.bpm;
    oi.confidence = t.confidence;
    oi.beat_strength = beat_strength;
    oi.energy = d.energy;
    if (have_scores) oi.embedding = embedding_mean;
    analysis::tempo_octave_features(tempo, oi, octave_features);
    if (t.bpm <= 0) {
      octave_smoother.reset();
    } else if ((options.tempo_octave || (options.pace_from_octave && have_scores)) &&
               models->octave) {
      // Pace from the corrector only while YAMNet runs, as bench_musictype measured it (the
      // shipped corrector no longer reads the embedding, but was chosen in that setting).
      models->octave->model.predict(octave_features, octave_p);
      const float mult = octave_smoother.update(octave_p, models->octave->smoothing);
      pace_bpm = t.bpm * mult;
      if (options.tempo_octave && mult != 1.f) {
        t.bpm *= mult;
        predict_next_beat(t, d.time_s);
      }
    }
    return pace_bpm;
  }

  // The beats the dancer steps to, and the metre on that grid, which shapes the routine's
  // phrases.
  void report_tempo_and_metre(const TempoEstimate& t, Descriptor& d) {
    d.tempo_bpm = t.bpm;
    d.tempo_confidence = t.confidence;
    d.beat_phase = t.beat_phase;
    d.next_beat_s = t.next_beat_s;
    d.last_beat_s = t.last_beat_s;
    const Meter bar = meter.update(d.time_s, t.bpm, t.last_beat_s);
    d.beats_per_bar = bar.beats_per_bar;
    d.meter_confidence = bar.confidence;
  }

  // Presence and music type: whether to dance at all, and slow or fast; bad input and silence
  // are none outright, and a tempo without music is not trusted.
  void classify_music(Descriptor& d, float tempo_confidence, float tracker_bpm, float pace_bpm,
                      float beat_strength, float hop_db) {
    MusicTypeInput in;
    in.embedding = embedding_mean;
    in.tempo_bpm = tracker_bpm;  // the head was trained on the tracker's tempo
    in.pace_bpm = pace_bpm;
    in.tempo_confidence = tempo_confidence;
    in.energy = d.energy;
    in.loudness_lufs = d.loudness_lufs;
    in.beat_strength = beat_strength;
    if (have_scores) {
      in.music_score = fast_scores[kYamnetMusic];
      in.speech_score = fast_scores[kYamnetSpeech];
    }
    last_features.resize(static_cast<std::size_t>(kHeadFeatures));
    analysis::head_features(in, last_features);
    MusicTypeDecision m;
    if (health.non_finite > health.samples / 10) {
      m.reason = NoneReason::kBadInput;
    } else if (hop_db < kSilentHopDb) {
      m.reason = NoneReason::kSilence;
    } else if (have_scores) {
      m = decide_music_type(fast_scores, in, models->head ? &*models->head : nullptr,
                            options.music_type_method);
    } else {
      // Without YAMNet: music when there is a clear beat, slow/fast by tempo.
      std::array<float, 521> s{};
      s[kYamnetMusic] = beat_strength;
      m = decide_music_type(s, in, nullptr);
    }
    d.type = m.type;
    d.reason = m.reason;
    d.type_probability = m.probability;
    if (d.type == MusicType::kNone)
      d.tempo_confidence *= d.type_probability[1] + d.type_probability[2];
  }

  // The song-cut evidence (docs/analysis.md "Song cuts"), newest first in the run the cut
  // decision reads: undefined until cut_score is.
  void weigh_cut_evidence(const std::array<float, 2>& beat_breaks) {
    const float beats2 = beat_breaks[0], beats3 = beat_breaks[1];
    std::rotate(cut_evidences.rbegin(), cut_evidences.rbegin() + 1, cut_evidences.rend());
    cut_evidences[0] = kNoEvidence;
    if (cut_score >= 0) {
      cut_evidences[0] = kCutWeightEmbedding * embedding_view + kCutWeightMel * mel_view +
                         kCutWeightUnheard * unheard_view + kCutWeightBeats2 * beats2 +
                         kCutWeightBeats3 * beats3 - kCutOffset;
      cut_terms = {cut_evidences[0], embedding_view, mel_view, unheard_view, beats2, beats3};
    } else {
      cut_terms = {};
    }
  }

  // A cut when the evidence has been at the threshold for cut_hops hops in a row, and was not
  // on the hop before, while music plays and the newest 0.3 s has no silence in it (music
  // stopping is the music type's to report, and a jump there would hold up the dancer's way
  // to idle), at most once in kCutRefractory_s.
  void decide_cut(Descriptor& d) {
    const int run_hops = std::clamp(options.cut_hops, 1, kMaxCutHops);
    bool run_now = true;
    for (int k = 0; k < run_hops; ++k)
      run_now &= cut_evidences[static_cast<std::size_t>(k)] != kNoEvidence &&
                 cut_evidences[static_cast<std::size_t>(k)] >= options.cut_threshold;
    if (run_now && !cut_run_before && d.type != MusicType::kNone && !newest_has_silence &&
        d.time_s - last_cut_s >= kCutRefractory_s) {
      d.cut = true;
      last_cut_s = d.time_s;
    }
    cut_run_before = run_now;
  }

  // What YAMNet heard, for the dancer's style: novelty, the cut score, the presence scores,
  // genre and mood.
  void report_yamnet_scores(Descriptor& d) const {
    d.novelty = novelty;
    d.cut_score = cut_score;
    if (!have_scores) return;
    d.music_score = fast_scores[kYamnetMusic];
    d.speech_score = fast_scores[kYamnetSpeech];
    for (std::size_t g = 0; g < kGenreClasses.size(); ++g)
      d.genre[g] = slow_scores[static_cast<std::size_t>(kGenreClasses[g])];
    for (std::size_t g = 0; g < kMoodClasses.size(); ++g)
      d.mood[g] = slow_scores[static_cast<std::size_t>(kMoodClasses[g])];
  }

  // The next hop starts its sums and its activation peak afresh.
  void end_hop() {
    ++hops;
    hop_peaks[hops % hop_peaks.size()] = 0;
    in_hop = 0;
    hop_square_sum = 0;
    health = {};
  }
};

Analyzer::Analyzer(std::shared_ptr<const AnalyzerModels> models, double input_rate,
                   AnalyzerOptions options) {
  if (!models) fail("Analyzer", "no models loaded");
  if (!(input_rate >= 8000 && input_rate <= 192000))
    fail("Analyzer",
         "input sample rate " + std::to_string(input_rate) + " Hz is outside 8000..192000");
  state_ = std::make_unique<State>(std::move(models), input_rate, options);
}

Analyzer::~Analyzer() = default;

std::span<const float> Analyzer::head_features() const { return state_->last_features; }
std::span<const float> Analyzer::tempo_octave_features() const { return state_->octave_features; }
float Analyzer::tracker_bpm() const { return state_->raw_bpm; }
std::span<const float> Analyzer::cut_terms() const { return state_->cut_terms; }

double Analyzer::time_s() const { return static_cast<double>(state_->total_in) / state_->rate; }

std::size_t Analyzer::push(std::span<const float> samples, std::vector<Descriptor>& out) {
  State& s = *state_;
  std::size_t emitted = 0;
  while (!samples.empty()) {
    const double t0 = thread_cpu_us();
    const std::size_t take = std::min(samples.size(), s.hop_samples - s.in_hop);
    s.feed(samples.first(take));
    s.in_hop += take;
    s.total_in += take;
    samples = samples.subspan(take);
    if (s.in_hop == s.hop_samples) {
      Descriptor d = s.finish_hop();
      s.cpu_since_hop += thread_cpu_us() - t0;
      d.cost_us = static_cast<float>(s.cpu_since_hop);
      s.cpu_since_hop = 0;
      out.push_back(d);
      ++emitted;
    } else {
      s.cpu_since_hop += thread_cpu_us() - t0;
    }
  }
  return emitted;
}

std::vector<Descriptor> analyze_samples(std::span<const float> mono, double rate,
                                        std::shared_ptr<const AnalyzerModels> models,
                                        AnalyzerOptions options) {
  Analyzer analyzer(std::move(models), rate, options);
  std::vector<Descriptor> out;
  out.reserve(static_cast<std::size_t>(static_cast<double>(mono.size()) / rate / kHopSeconds) + 1);
  // Blocks of 20 ms, as a live source would deliver them.
  const auto block = static_cast<std::size_t>(rate / 50);
  for (std::size_t i = 0; i < mono.size(); i += block)
    analyzer.push(mono.subspan(i, std::min(block, mono.size() - i)), out);
  return out;
}

std::vector<Descriptor> analyze_file(const std::filesystem::path& path,
                                     std::shared_ptr<const AnalyzerModels> models,
                                     AnalyzerOptions options) {
  const audio::AudioBuffer buffer = audio::decode_file(path);
  return analyze_samples(audio::to_mono(buffer), buffer.sample_rate, std::move(models), options);
}

}  // namespace dancecraft::analysis

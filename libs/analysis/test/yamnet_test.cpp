#include "dancecraft/analysis/yamnet.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <numeric>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/core/safetensors.hpp"

namespace dancecraft::analysis {
namespace {

namespace fs = std::filesystem;

fs::path yamnet_dir() { return core::resolve_models_dir(std::nullopt) / "yamnet"; }

bool have_models() { return fs::exists(yamnet_dir() / "yamnet.safetensors"); }

#define SKIP_WITHOUT_MODELS()                                 \
  do {                                                        \
    if (!have_models()) {                                     \
      GTEST_SKIP() << "no shared models at " << yamnet_dir(); \
    }                                                         \
  } while (0)

// Loaded once: the weights take ~50 ms to dequantize and pack, the golden file is read-only.
const YamnetModel& model() {
  static const YamnetModel m(yamnet_dir() / "yamnet.safetensors");
  return m;
}
const core::SafeTensors& golden() {
  static const core::SafeTensors g(yamnet_dir() / "golden.safetensors");
  return g;
}

float max_abs_diff(std::span<const float> a, std::span<const float> b) {
  float d = 0;
  for (std::size_t i = 0; i < a.size(); ++i) d = std::max(d, std::abs(a[i] - b[i]));
  return d;
}
// Relative error of a whole tensor: max |a - b| over max |b|, so near-zero activations (most
// of them after ReLU) do not blow the ratio up.
float rel_diff(std::span<const float> a, std::span<const float> ref) {
  float m = 0;
  for (float x : ref) m = std::max(m, std::abs(x));
  return max_abs_diff(a, ref) / std::max(m, 1e-30f);
}

std::vector<float> clip_mean_scores(const YamnetClip& clip) {
  std::vector<float> mean(YamnetOutput::kClasses, 0.0f);
  for (const YamnetOutput& p : clip.patches)
    for (int c = 0; c < YamnetOutput::kClasses; ++c) mean[c] += p.scores[c] / clip.patches.size();
  return mean;
}
int rank_of(const std::vector<float>& scores, int cls) {
  int rank = 0;
  for (float s : scores)
    if (s > scores[cls]) ++rank;
  return rank;  // 0 = top
}

std::vector<float> clip_wave(const std::string& name) {
  if (name == "clip_zeros") return std::vector<float>(48000, 0.0f);
  if (name == "clip_sine440") {
    // numpy: np.sin(2 * np.pi * 440 * np.arange(0, 3, 1 / 16000)), then float32.
    std::vector<float> w(48000);
    const double pi = 3.14159265358979323846;
    for (std::size_t i = 0; i < w.size(); ++i)
      w[i] = static_cast<float>(std::sin(2 * pi * 440 * (static_cast<double>(i) * (1.0 / 16000))));
    return w;
  }
  return golden().floats(name + ".waveform", {48000});
}

std::string g3(float v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

fs::path unique_temp_dir() {
  std::random_device rd;
  const auto now = std::chrono::steady_clock::now().time_since_epoch().count();
  fs::path dir = fs::temp_directory_path() /
                 ("yamnet_test_" + std::to_string(now) + "_" + std::to_string(rd()));
  fs::create_directories(dir);
  return dir;
}

TEST(YamnetFrontend, FrameCountFollowsTheFormula) {
  EXPECT_EQ(YamnetFrontend::frame_count(0), 0u);
  EXPECT_EQ(YamnetFrontend::frame_count(399), 0u);
  EXPECT_EQ(YamnetFrontend::frame_count(400), 1u);
  EXPECT_EQ(YamnetFrontend::frame_count(559), 1u);
  EXPECT_EQ(YamnetFrontend::frame_count(560), 2u);
  EXPECT_EQ(YamnetFrontend::frame_count(15600), 96u);
  EXPECT_EQ(YamnetFrontend::kPatchSamples, 15600);
  YamnetFrontend fe;
  std::vector<float> out(3, 7.0f);  // appends, keeps what was there
  fe.log_mel_frames(std::vector<float>(560, 0.0f), out);
  ASSERT_EQ(out.size(), 3u + 2 * 64);
  EXPECT_EQ(out[0], 7.0f);
  EXPECT_NEAR(out[3], std::log(0.001f), 1e-6);  // silence is ln(0 + 0.001)
}

TEST(YamnetFrontend, MelMatrixMatchesTheFile) {
  SKIP_WITHOUT_MODELS();
  const core::SafeTensors st(yamnet_dir() / "yamnet.safetensors");
  const std::vector<float> ref = st.floats("frontend.mel_float.weight", {64, 257});
  YamnetFrontend fe;
  EXPECT_LT(max_abs_diff(fe.mel_matrix(), ref), 1e-6f);
}

TEST(YamnetFrontend, LogMelMatchesGolden) {
  SKIP_WITHOUT_MODELS();
  YamnetFrontend fe;
  for (const std::string name : {"sine1k", "noise"}) {
    const std::vector<float> wave = golden().floats(name + ".waveform", {15600});
    const std::vector<float> ref = golden().floats(name + ".log_mel", {96, 64});
    std::vector<float> got;
    fe.log_mel_frames(wave, got);
    ASSERT_EQ(got.size(), ref.size());
    const float err = max_abs_diff(got, ref);
    RecordProperty(name + "_log_mel_max_abs", g3(err));
    EXPECT_LT(err, 1e-3f) << name;
  }
}

TEST(YamnetModel, LayersEmbeddingAndScoresMatchGolden) {
  SKIP_WITHOUT_MODELS();
  YamnetWorkspace ws;
  YamnetOutput out;
  for (const std::string name : {"sine1k", "noise"}) {
    model().run(golden().floats(name + ".log_mel", {96, 64}), out, ws);
    const float e1 = rel_diff(ws.layer1(), golden().floats(name + ".layer1", {48, 32, 32}));
    const float e6 = rel_diff(ws.layer6(), golden().floats(name + ".layer6", {12, 8, 256}));
    const float e14 = rel_diff(ws.layer14(), golden().floats(name + ".layer14", {3, 2, 1024}));
    const float ee = max_abs_diff(out.embedding, golden().floats(name + ".embedding", {1024}));
    const float el = max_abs_diff(out.logits, golden().floats(name + ".logits", {521}));
    const float es = max_abs_diff(out.scores, golden().floats(name + ".scores", {521}));
    RecordProperty(name + "_errors", "l1 " + g3(e1) + " l6 " + g3(e6) + " l14 " + g3(e14) +
                                         " emb " + g3(ee) + " logits " + g3(el) + " scores " +
                                         g3(es));
    EXPECT_LT(e1, 1e-4f) << name;
    EXPECT_LT(e6, 1e-4f) << name;
    EXPECT_LT(e14, 1e-4f) << name;
    EXPECT_LT(ee, 1e-4f) << name;
    EXPECT_LT(el, 1e-3f) << name;
    EXPECT_LT(es, 1e-4f) << name;
  }
}

TEST(YamnetModel, RunIsRepeatableWithAReusedWorkspace) {
  SKIP_WITHOUT_MODELS();
  YamnetWorkspace ws;
  YamnetOutput a, b, c;
  const std::vector<float> sine = golden().floats("sine1k.log_mel", {96, 64});
  const std::vector<float> noise = golden().floats("noise.log_mel", {96, 64});
  model().run(sine, a, ws);
  model().run(noise, b, ws);
  model().run(sine, c, ws);
  EXPECT_EQ(a.scores, c.scores);
  EXPECT_NE(a.scores, b.scores);
}

TEST(YamnetModel, RefusesAPatchOfTheWrongSize) {
  SKIP_WITHOUT_MODELS();
  YamnetWorkspace ws;
  YamnetOutput out;
  EXPECT_THROW(model().run(std::vector<float>(100, 0.0f), out, ws), Error);
}

TEST(YamnetModel, ClipPatchesMatchGolden) {
  SKIP_WITHOUT_MODELS();
  YamnetWorkspace ws;
  YamnetOutput out;
  for (const std::string name : {"clip_zeros", "clip_random51773", "clip_sine440"}) {
    const std::vector<float> ref_mel = golden().floats(name + ".log_mel", {336, 64});
    const std::vector<float> ref_scores = golden().floats(name + ".scores", {6, 521});
    const std::vector<float> ref_emb = golden().floats(name + ".embeddings", {6, 1024});
    // The network alone, on the stored log-mel.
    float net_scores = 0, net_emb = 0;
    for (int p = 0; p < 6; ++p) {
      model().run(std::span<const float>(ref_mel).subspan(p * 48 * 64, 96 * 64), out, ws);
      net_scores = std::max(
          net_scores,
          max_abs_diff(out.scores, std::span<const float>(ref_scores).subspan(p * 521, 521)));
      net_emb = std::max(
          net_emb,
          max_abs_diff(out.embedding, std::span<const float>(ref_emb).subspan(p * 1024, 1024)));
    }
    EXPECT_LT(net_scores, 1e-4f) << name;
    EXPECT_LT(net_emb, 1e-4f) << name;

    // End to end: padding, front end, patching.
    const YamnetClip clip = yamnet_clip(model(), clip_wave(name));
    ASSERT_EQ(clip.frames, 336u) << name;
    ASSERT_EQ(clip.patches.size(), 6u) << name;
    const float mel_err = max_abs_diff(clip.log_mel, ref_mel);
    float e2e_scores = 0;
    for (int p = 0; p < 6; ++p)
      e2e_scores = std::max(e2e_scores,
                            max_abs_diff(clip.patches[p].scores,
                                         std::span<const float>(ref_scores).subspan(p * 521, 521)));
    RecordProperty(name + "_errors", "net scores " + g3(net_scores) + " net emb " + g3(net_emb) +
                                         " log_mel " + g3(mel_err) + " e2e scores " +
                                         g3(e2e_scores));
    EXPECT_LT(mel_err, 1e-3f) << name;
    // The double-precision FFT keeps the front end within ~3e-7 of the reference, so end to
    // end needs no more slack than the network alone.
    EXPECT_LT(e2e_scores, 1e-4f) << name;
  }
}

// The three checks of the official YAMNet self-test (tensorflow/models yamnet_test.py): the
// expected class must be in the top 10 of the clip's mean score.
TEST(YamnetModel, PassesTheOfficialSelfTest) {
  SKIP_WITHOUT_MODELS();
  const std::vector<std::string> names =
      load_yamnet_class_names(yamnet_dir() / "yamnet_class_map.csv");
  const auto index_of = [&](const std::string& n) {
    return static_cast<int>(std::find(names.begin(), names.end(), n) - names.begin());
  };
  const std::vector<float> zeros = clip_mean_scores(yamnet_clip(model(), clip_wave("clip_zeros")));
  EXPECT_EQ(rank_of(zeros, index_of("Silence")), 0);
  const std::vector<float> noise =
      clip_mean_scores(yamnet_clip(model(), clip_wave("clip_random51773")));
  EXPECT_EQ(rank_of(noise, index_of("White noise")), 0);
  const std::vector<float> sine = clip_mean_scores(yamnet_clip(model(), clip_wave("clip_sine440")));
  EXPECT_LT(rank_of(sine, index_of("Sine wave")), 10);
}

TEST(YamnetClassNames, HasTheAudioSetClasses) {
  SKIP_WITHOUT_MODELS();
  const std::vector<std::string> names =
      load_yamnet_class_names(yamnet_dir() / "yamnet_class_map.csv");
  ASSERT_EQ(names.size(), 521u);
  EXPECT_EQ(names[0], "Speech");
  EXPECT_EQ(names[1], "Child speech, kid speaking");  // quoted, holds a comma
  EXPECT_EQ(names[132], "Music");
  EXPECT_EQ(names[494], "Silence");
  EXPECT_EQ(names[514], "White noise");
  EXPECT_EQ(names[520], "Field recording");  // the last line, CRLF stripped
}

TEST(YamnetClassNames, RefusesMalformedFiles) {
  const fs::path dir = unique_temp_dir();
  const auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir / name, std::ios::binary) << text;
    return dir / name;
  };
  std::string good = "index,mid,display_name\n";
  for (int i = 0; i < 521; ++i)
    good += std::to_string(i) + ",/m/x,\"Class, " + std::to_string(i) + "\"\n";
  EXPECT_EQ(load_yamnet_class_names(write("good.csv", good)).size(), 521u);
  const fs::path short_file = write("short.csv", "index,mid,display_name\n0,/m/x,Speech\n");
  try {
    load_yamnet_class_names(short_file);
    ADD_FAILURE() << "a 1-row class map was accepted";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(short_file.string()), std::string::npos) << e.what();
  }
  EXPECT_THROW(
      load_yamnet_class_names(write("quote.csv", "index,mid,display_name\n0,/m/x,\"Speech\n")),
      Error);
  EXPECT_THROW(
      load_yamnet_class_names(write("index.csv", "index,mid,display_name\n1,/m/x,Speech\n")),
      Error);
  EXPECT_THROW(load_yamnet_class_names(write("header.csv", "0,/m/x,Speech\n")), Error);
  EXPECT_THROW(load_yamnet_class_names(dir / "missing.csv"), Error);
  fs::remove_all(dir);
}

TEST(YamnetModel, RefusesMissingTruncatedOrWrongFiles) {
  SKIP_WITHOUT_MODELS();
  const fs::path dir = unique_temp_dir();
  const auto expect_error_naming = [](const fs::path& file) {
    try {
      YamnetModel m(file);
      ADD_FAILURE() << "loaded " << file;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(file.string()), std::string::npos) << e.what();
    }
  };
  expect_error_naming(dir / "missing.safetensors");

  // Truncated copies: inside the tensor data, and inside the JSON header.
  const fs::path src = yamnet_dir() / "yamnet.safetensors";
  std::ifstream in(src, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  for (std::size_t keep : {bytes.size() / 2, std::size_t{100}}) {
    const fs::path cut = dir / ("truncated_" + std::to_string(keep) + ".safetensors");
    std::ofstream(cut, std::ios::binary) << bytes.substr(0, keep);
    expect_error_naming(cut);
  }
  // A valid safetensors file without YAMNet's tensors.
  const fs::path other = dir / "golden_copy.safetensors";
  fs::copy_file(yamnet_dir() / "golden.safetensors", other);
  expect_error_naming(other);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace dancecraft::analysis

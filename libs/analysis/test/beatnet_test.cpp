#include "dancecraft/analysis/beatnet.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <string>

#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/core/safetensors.hpp"

namespace dancecraft::analysis {
namespace {

std::filesystem::path beatnet_dir() { return core::resolve_models_dir(std::nullopt) / "beatnet"; }

#define SKIP_WITHOUT_MODELS()                                                 \
  if (!std::filesystem::exists(beatnet_dir() / "golden.safetensors")) {       \
    GTEST_SKIP() << "no " << (beatnet_dir() / "golden.safetensors").string(); \
  }

float max_abs_diff(std::span<const float> a, std::span<const float> b) {
  float m = 0.0f;
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i)
    m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

TEST(BeatNetFeatures, FilterbankBinsAndSumsMatchGolden) {
  SKIP_WITHOUT_MODELS();
  const core::SafeTensors g(beatnet_dir() / "golden.safetensors");
  const std::vector<std::int32_t> bins = g.ints("filterbank.bins");
  const std::span<const int> mine = BeatNetFeatures::filterbank_bins();
  ASSERT_EQ(mine.size(), bins.size());
  for (std::size_t i = 0; i < bins.size(); ++i) {
    EXPECT_EQ(mine[i], bins[i]) << "bin " << i;
  }
  const std::vector<float> sums = g.floats("filterbank.matrix_col_sums", {BeatNetFeatures::kBands});
  const std::vector<float> my_sums = BeatNetFeatures::filterbank_column_sums();
  ASSERT_EQ(my_sums.size(), sums.size());
  EXPECT_LT(max_abs_diff(my_sums, sums), 1e-6f);
}

TEST(BeatNetFeatures, ClickFeaturesMatchGolden) {
  SKIP_WITHOUT_MODELS();
  const core::SafeTensors g(beatnet_dir() / "golden.safetensors");
  const std::vector<float> wave = g.floats("click.waveform", {132300});
  const std::vector<float> want = g.floats("click.features", {300, 272});
  BeatNetFeatures fe;
  std::vector<float> got;
  fe.compute(wave, got);
  ASSERT_EQ(got.size(), want.size());
  const float err = max_abs_diff(got, want);
  std::printf("click features max abs error %.3g\n", static_cast<double>(err));
  EXPECT_LT(err, 1e-5f);
}

TEST(BeatNetFeatures, FrameCountIsCeilOfHops) {
  BeatNetFeatures fe;
  std::vector<float> out;
  for (std::size_t n :
       {std::size_t{0}, std::size_t{1}, std::size_t{441}, std::size_t{442}, std::size_t{5000}}) {
    fe.compute(std::vector<float>(n, 0.1f), out);
    EXPECT_EQ(out.size(), (n + 440) / 441 * 272) << n;
  }
}

TEST(BeatNetFeatures, StreamingEqualsOffline) {
  std::mt19937 rng(7);
  std::normal_distribution<float> nd(0.0f, 0.3f);
  std::vector<float> wave(22050 * 2 + 123);
  for (float& v : wave) v = nd(rng);
  BeatNetFeatures fe;
  std::vector<float> offline;
  fe.compute(wave, offline);
  // Irregular block sizes, including 1 sample and blocks bigger than the internal buffer.
  const std::size_t blocks[] = {1, 7, 441, 1000, 9000, 3, 256};
  std::vector<float> streamed;
  std::size_t pos = 0, k = 0;
  while (pos < wave.size()) {
    const std::size_t n = std::min(blocks[k++ % std::size(blocks)], wave.size() - pos);
    fe.push(std::span<const float>(wave).subspan(pos, n), streamed);
    pos += n;
    // A frame is out as soon as its window is complete: 705 samples after its centre.
    const auto pushed = static_cast<std::int64_t>(pos);
    const std::int64_t ready =
        pushed < BeatNetFeatures::kLookahead + 1
            ? 0
            : (pushed - BeatNetFeatures::kLookahead - 1) / BeatNetFeatures::kHop + 1;
    if (fe.frames_emitted() != ready) {
      ADD_FAILURE() << "after " << pos << " samples: " << fe.frames_emitted() << " frames, want "
                    << ready;
      break;
    }
  }
  const std::size_t before_flush = streamed.size();
  EXPECT_LT(before_flush, offline.size());
  fe.flush(streamed);
  ASSERT_EQ(streamed.size(), offline.size());
  EXPECT_EQ(max_abs_diff(streamed, offline), 0.0f);
  // flush() resets: the same signal again gives the same frames.
  std::vector<float> again;
  fe.push(wave, again);
  fe.flush(again);
  EXPECT_EQ(again, offline);
}

TEST(BeatNetModel, MissingOrWrongFileNamesIt) {
  const std::filesystem::path missing = "/nonexistent/beatnet_model_9.safetensors";
  try {
    BeatNetModel m(missing);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("beatnet_model_9"), std::string::npos) << e.what();
  }
  SKIP_WITHOUT_MODELS();
  // golden.safetensors is a valid file without the weights.
  EXPECT_THROW(BeatNetModel(beatnet_dir() / "golden.safetensors"), Error);
  EXPECT_THROW((void)BeatNetModel::file_in(beatnet_dir(), 4), Error);
}

class BeatNetGolden : public ::testing::TestWithParam<int> {};

TEST_P(BeatNetGolden, LogitsAndSoftmaxMatch) {
  SKIP_WITHOUT_MODELS();
  const int n = GetParam();
  const core::SafeTensors g(beatnet_dir() / "golden.safetensors");
  const BeatNetModel model(BeatNetModel::file_in(core::resolve_models_dir(std::nullopt), n));
  for (const std::string set : {"click", "random"}) {
    const std::vector<float> feats = g.floats(set + ".features");
    const std::vector<float> want_logits =
        g.floats("model" + std::to_string(n) + "." + set + ".logits");
    const std::vector<float> want_soft =
        g.floats("model" + std::to_string(n) + "." + set + ".softmax");
    BeatNetState st;
    std::vector<float> soft, logits;
    model.run(feats, st, soft, &logits);
    ASSERT_EQ(logits.size(), want_logits.size());
    const float el = max_abs_diff(logits, want_logits), es = max_abs_diff(soft, want_soft);
    std::printf("model %d %s: run max abs error logits %.3g softmax %.3g\n", n, set.c_str(),
                static_cast<double>(el), static_cast<double>(es));
    EXPECT_LT(el, 1e-4f) << set;
    EXPECT_LT(es, 1e-5f) << set;
    // Frame by frame with the state carried over equals the batched run.
    BeatNetState st2;
    BeatNetOutput out;
    float step_logit_err = 0, step_soft_err = 0, step_vs_run = 0;
    const std::size_t frames = feats.size() / 272;
    for (std::size_t t = 0; t < frames; ++t) {
      model.step(std::span<const float, 272>(feats.data() + t * 272, 272), st2, out);
      for (std::size_t k = 0; k < 3; ++k) {
        step_logit_err = std::max(step_logit_err, std::abs(out.logits[k] - want_logits[t * 3 + k]));
        step_soft_err = std::max(step_soft_err, std::abs(out.softmax[k] - want_soft[t * 3 + k]));
        step_vs_run = std::max(step_vs_run, std::abs(out.logits[k] - logits[t * 3 + k]));
      }
    }
    std::printf("model %d %s: step max abs error logits %.3g softmax %.3g; step vs run %.3g\n", n,
                set.c_str(), static_cast<double>(step_logit_err),
                static_cast<double>(step_soft_err), static_cast<double>(step_vs_run));
    EXPECT_LT(step_logit_err, 1e-4f);
    EXPECT_LT(step_soft_err, 1e-5f);
    EXPECT_LT(step_vs_run, 1e-5f);
    float state_diff = 0;
    for (std::size_t l = 0; l < 2; ++l)
      for (std::size_t i = 0; i < 150; ++i)
        // The cell state c is unbounded (only h is squashed), so compare it relative to its size.
        state_diff = std::max({state_diff, std::abs(st.h[l][i] - st2.h[l][i]),
                               std::abs(st.c[l][i] - st2.c[l][i]) / (1.0f + std::abs(st.c[l][i]))});
    EXPECT_LT(state_diff, 1e-5f);
  }
}

INSTANTIATE_TEST_SUITE_P(AllModels, BeatNetGolden, ::testing::Values(1, 2, 3));

TEST(BeatNetModel, Model1IntermediatesAndFinalStateMatch) {
  SKIP_WITHOUT_MODELS();
  const core::SafeTensors g(beatnet_dir() / "golden.safetensors");
  const BeatNetModel model(BeatNetModel::file_in(core::resolve_models_dir(std::nullopt), 1));
  const std::vector<float> feats = g.floats("click.features", {300, 272});
  const std::vector<float> conv = g.floats("model1.click.conv_relu", {300, 2, 263});
  const std::vector<float> pool = g.floats("model1.click.pool", {300, 2, 131});
  const std::vector<float> lin0 = g.floats("model1.click.linear0", {300, 150});
  const std::vector<float> lstm = g.floats("model1.click.lstm", {300, 150});
  const std::vector<float> h_n = g.floats("model1.click.h_n", {2, 150});
  const std::vector<float> c_n = g.floats("model1.click.c_n", {2, 150});
  BeatNetState st;
  BeatNetOutput out;
  BeatNetTrace tr;
  float e_conv = 0, e_pool = 0, e_lin0 = 0, e_lstm = 0;
  for (std::size_t t = 0; t < 300; ++t) {
    model.step(std::span<const float, 272>(feats.data() + t * 272, 272), st, out, &tr);
    e_conv = std::max(
        e_conv, max_abs_diff(tr.conv_relu, std::span<const float>(conv).subspan(t * 526, 526)));
    e_pool =
        std::max(e_pool, max_abs_diff(tr.pool, std::span<const float>(pool).subspan(t * 262, 262)));
    e_lin0 = std::max(e_lin0,
                      max_abs_diff(tr.linear0, std::span<const float>(lin0).subspan(t * 150, 150)));
    e_lstm =
        std::max(e_lstm, max_abs_diff(tr.lstm, std::span<const float>(lstm).subspan(t * 150, 150)));
  }
  float e_h = 0, e_c = 0;
  for (std::size_t l = 0; l < 2; ++l) {
    e_h = std::max(e_h, max_abs_diff(st.h[l], std::span<const float>(h_n).subspan(l * 150, 150)));
    e_c = std::max(e_c, max_abs_diff(st.c[l], std::span<const float>(c_n).subspan(l * 150, 150)));
  }
  std::printf(
      "model 1 click max abs error: conv_relu %.3g pool %.3g linear0 %.3g lstm %.3g h_n %.3g c_n "
      "%.3g\n",
      static_cast<double>(e_conv), static_cast<double>(e_pool), static_cast<double>(e_lin0),
      static_cast<double>(e_lstm), static_cast<double>(e_h), static_cast<double>(e_c));
  EXPECT_LT(e_conv, 1e-5f);
  EXPECT_LT(e_pool, 1e-5f);
  EXPECT_LT(e_lin0, 1e-4f);
  EXPECT_LT(e_lstm, 1e-5f);
  EXPECT_LT(e_h, 1e-5f);
  EXPECT_LT(e_c, 1e-4f);
}

TEST(BeatNetModel, StateCarriesOverBetweenRuns) {
  SKIP_WITHOUT_MODELS();
  const core::SafeTensors g(beatnet_dir() / "golden.safetensors");
  const BeatNetModel model(BeatNetModel::file_in(core::resolve_models_dir(std::nullopt), 1));
  const std::vector<float> feats = g.floats("click.features", {300, 272});
  BeatNetState whole_state, split_state;
  std::vector<float> whole, a, b;
  BeatNetRunScratch scratch;
  model.run(feats, whole_state, whole, nullptr, scratch);
  // Two calls with the carried state = one call over the whole sequence (BeatNet's behaviour).
  model.run(std::span<const float>(feats).first(137 * 272), split_state, a, nullptr, scratch);
  model.run(std::span<const float>(feats).subspan(137 * 272), split_state, b, nullptr, scratch);
  a.insert(a.end(), b.begin(), b.end());
  EXPECT_LT(max_abs_diff(a, whole), 1e-6f);
  EXPECT_THROW(model.run(std::span<const float>(feats).first(100), whole_state, a), Error);
}

}  // namespace
}  // namespace dancecraft::analysis

// BeatNet's CRNN (the `BDA` module of mjhydri/BeatNet model.py) with Eigen, float32 like the
// PyTorch original. step() is matrix-vector per frame; run() batches the parts that do not
// depend on the recurrence (conv, linear0, the input half of each LSTM layer, the output layer)
// into matrix-matrix products, leaving only W_hh * h per frame and layer.
#include "dancecraft/analysis/beatnet.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <string>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/safetensors.hpp"

namespace dancecraft::analysis {

namespace {

using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
// Weights are kept column-major: Eigen's column-major matrix-vector kernel is ~15% faster here
// than its row-major (dot-product) one (600 x 150, AVX-512).
using Mat = Eigen::MatrixXf;
using Vec = Eigen::VectorXf;
constexpr int kIn = BeatNetModel::kInput;
constexpr int kConvOut = BeatNetModel::kConvOut;
constexpr int kPooled = BeatNetModel::kPooled;
constexpr int kFlat = BeatNetModel::kFlat;
constexpr int kH = BeatNetModel::kHidden;
constexpr int kG = BeatNetModel::kGates;
constexpr int kC = BeatNetModel::kClasses;
constexpr int kKernel = 10;

Mat load_matrix(const core::SafeTensors& st, const std::string& name, int rows, int cols) {
  const std::vector<float> v = st.floats(name, {rows, cols});  // PyTorch: row-major
  return Eigen::Map<const RowMat>(v.data(), rows, cols);
}
Vec load_vector(const core::SafeTensors& st, const std::string& name, int n) {
  const std::vector<float> v = st.floats(name, {n});
  return Eigen::Map<const Vec>(v.data(), n);
}

}  // namespace

struct BeatNetModel::Weights {
  std::array<float, 2 * kKernel> conv_w{};
  std::array<float, 2> conv_b{};
  Mat lin0_w;  // 150 x 262
  Vec lin0_b;
  Mat w_ih[2], w_hh[2];  // 600 x 150
  Vec bias[2];           // b_ih + b_hh
  Mat out_w;             // 3 x 150
  Vec out_b;
};

struct BeatNetRunScratch::Buffers {
  Eigen::MatrixXf pooled, lin0, gates, h0, h1, logits;  // column = frame
  Eigen::Index capacity = 0;
  void reserve(Eigen::Index t) {
    if (t <= capacity) return;
    // Grow geometrically so a caller with slowly growing sequences does not reallocate often.
    capacity = std::max<Eigen::Index>(t, 2 * capacity);
    pooled.resize(kFlat, capacity);
    lin0.resize(kH, capacity);
    gates.resize(kG, capacity);
    h0.resize(kH, capacity);
    h1.resize(kH, capacity);
    logits.resize(kC, capacity);
  }
};
BeatNetRunScratch::BeatNetRunScratch() : b(std::make_unique<Buffers>()) {}
BeatNetRunScratch::~BeatNetRunScratch() = default;

BeatNetModel::BeatNetModel(const std::filesystem::path& safetensors) {
  const core::SafeTensors st(safetensors);  // throws Error naming the file
  auto w = std::make_unique<Weights>();
  const std::vector<float> cw = st.floats("conv1.weight", {2, 1, kKernel});
  std::copy(cw.begin(), cw.end(), w->conv_w.begin());
  const std::vector<float> cb = st.floats("conv1.bias", {2});
  std::copy(cb.begin(), cb.end(), w->conv_b.begin());
  w->lin0_w = load_matrix(st, "linear0.weight", kH, kFlat);
  w->lin0_b = load_vector(st, "linear0.bias", kH);
  for (int l = 0; l < 2; ++l) {
    const std::string s = std::to_string(l);
    w->w_ih[l] = load_matrix(st, "lstm.weight_ih_l" + s, kG, kH);
    w->w_hh[l] = load_matrix(st, "lstm.weight_hh_l" + s, kG, kH);
    w->bias[l] =
        load_vector(st, "lstm.bias_ih_l" + s, kG) + load_vector(st, "lstm.bias_hh_l" + s, kG);
  }
  w->out_w = load_matrix(st, "linear.weight", kC, kH);
  w->out_b = load_vector(st, "linear.bias", kC);
  for (float v : cw)
    if (!std::isfinite(v)) fail(safetensors.string(), "conv1.weight is not finite");
  if (!w->lin0_w.allFinite() || !w->w_ih[0].allFinite() || !w->w_hh[0].allFinite() ||
      !w->w_ih[1].allFinite() || !w->w_hh[1].allFinite() || !w->out_w.allFinite() ||
      !w->bias[0].allFinite() || !w->bias[1].allFinite())
    fail(safetensors.string(), "BeatNet weights are not finite");
  w_ = std::move(w);
}

BeatNetModel::~BeatNetModel() = default;
BeatNetModel::BeatNetModel(BeatNetModel&&) noexcept = default;
BeatNetModel& BeatNetModel::operator=(BeatNetModel&&) noexcept = default;

std::filesystem::path BeatNetModel::file_in(const std::filesystem::path& models_dir, int model) {
  if (model < 1 || model > 3)
    fail("beatnet", "model must be 1, 2 or 3, got " + std::to_string(model));
  return models_dir / "beatnet" / ("beatnet_model_" + std::to_string(model) + ".safetensors");
}

namespace {

// conv1 (cross-correlation, kernel 10) + ReLU + max-pool 2 -> 262 values, channel-major.
// Tap-outer loops so the compiler vectorises over the 263 outputs.
void conv_pool(const std::array<float, 2 * kKernel>& w, const std::array<float, 2>& b,
               const float* x, float* pooled, float* conv_relu) {
  alignas(32) float acc[kConvOut + 1];
  for (int o = 0; o < 2; ++o) {
    const float* wk = w.data() + o * kKernel;
    for (int j = 0; j < kConvOut; ++j) acc[j] = b[static_cast<std::size_t>(o)];
    for (int k = 0; k < kKernel; ++k) {
      const float wv = wk[k];
      const float* xk = x + k;
      for (int j = 0; j < kConvOut; ++j) acc[j] += wv * xk[j];
    }
    for (int j = 0; j < kConvOut; ++j) acc[j] = std::max(acc[j], 0.0f);
    if (conv_relu) std::copy(acc, acc + kConvOut, conv_relu + o * kConvOut);
    // The odd tail value j = 262 has no partner and is dropped by the pool.
    for (int j = 0; j < kPooled; ++j)
      pooled[o * kPooled + j] = std::max(acc[2 * j], acc[2 * j + 1]);
  }
}

// PyTorch LSTM cell, gate order i, f, g, o. `gates` holds W_ih x + b on entry; it is clobbered.
template <class Gates>
void lstm_cell(Gates&& gates, const Mat& w_hh, float* h_ptr, float* c_ptr) {
  Eigen::Map<Eigen::VectorXf> h(h_ptr, kH), c(c_ptr, kH);
  gates.noalias() += w_hh * h;
  auto a = gates.array();
  const auto i = a.segment(0, kH).logistic();
  const auto f = a.segment(kH, kH).logistic();
  const auto g = a.segment(2 * kH, kH).tanh();
  const auto o = a.segment(3 * kH, kH).logistic();
  c.array() = f * c.array() + i * g;
  h.array() = o * c.array().tanh();
}

void softmax3(const float* logits, float* out) {
  const float m = std::max({logits[0], logits[1], logits[2]});
  float s = 0.0f;
  for (int k = 0; k < kC; ++k) s += (out[k] = std::exp(logits[k] - m));
  for (int k = 0; k < kC; ++k) out[k] /= s;
}

}  // namespace

void BeatNetModel::step(std::span<const float, kInput> feature, BeatNetState& state,
                        BeatNetOutput& out, BeatNetTrace* trace) const {
  const Weights& w = *w_;
  alignas(32) float pooled[kFlat];
  alignas(32) float lin0[kH];
  alignas(32) float gates[kG];
  conv_pool(w.conv_w, w.conv_b, feature.data(), pooled, trace ? trace->conv_relu.data() : nullptr);
  Eigen::Map<Eigen::VectorXf> x0(lin0, kH);
  x0.noalias() = w.lin0_w * Eigen::Map<const Eigen::VectorXf>(pooled, kFlat);
  x0 += w.lin0_b;
  Eigen::Map<Eigen::VectorXf> g(gates, kG);
  const float* in = lin0;
  for (int l = 0; l < 2; ++l) {
    g.noalias() = w.w_ih[l] * Eigen::Map<const Eigen::VectorXf>(in, kH);
    g += w.bias[l];
    lstm_cell(g, w.w_hh[l], state.h[static_cast<std::size_t>(l)].data(),
              state.c[static_cast<std::size_t>(l)].data());
    in = state.h[static_cast<std::size_t>(l)].data();
  }
  Eigen::Map<Eigen::Vector3f> lg(out.logits.data());
  lg.noalias() = w.out_w * Eigen::Map<const Eigen::VectorXf>(state.h[1].data(), kH);
  lg += w.out_b;
  softmax3(out.logits.data(), out.softmax.data());
  if (trace) {
    std::copy(pooled, pooled + kFlat, trace->pool.begin());
    std::copy(lin0, lin0 + kH, trace->linear0.begin());
    std::copy(state.h[1].begin(), state.h[1].end(), trace->lstm.begin());
  }
}

void BeatNetModel::run(std::span<const float> features, BeatNetState& state,
                       std::vector<float>& softmax_out, std::vector<float>* logits_out) const {
  BeatNetRunScratch scratch;
  run(features, state, softmax_out, logits_out, scratch);
}

void BeatNetModel::run(std::span<const float> features, BeatNetState& state,
                       std::vector<float>& softmax_out, std::vector<float>* logits_out,
                       BeatNetRunScratch& scratch) const {
  if (features.size() % kIn != 0)
    fail("beatnet",
         "feature count " + std::to_string(features.size()) + " is not a multiple of 272");
  const auto t_count = static_cast<Eigen::Index>(features.size() / kIn);
  softmax_out.resize(static_cast<std::size_t>(t_count * kC));
  if (logits_out) logits_out->resize(static_cast<std::size_t>(t_count * kC));
  if (t_count == 0) return;
  const Weights& w = *w_;
  BeatNetRunScratch::Buffers& b = *scratch.b;
  b.reserve(t_count);
  for (Eigen::Index t = 0; t < t_count; ++t)
    conv_pool(w.conv_w, w.conv_b, features.data() + t * kIn, b.pooled.col(t).data(), nullptr);
  auto lin0 = b.lin0.leftCols(t_count);
  lin0.noalias() = w.lin0_w * b.pooled.leftCols(t_count);
  lin0.colwise() += w.lin0_b;
  Eigen::MatrixXf* outs[2] = {&b.h0, &b.h1};
  const Eigen::MatrixXf* ins[2] = {&b.lin0, &b.h0};
  for (int l = 0; l < 2; ++l) {
    auto gates = b.gates.leftCols(t_count);
    gates.noalias() = w.w_ih[l] * ins[l]->leftCols(t_count);
    gates.colwise() += w.bias[l];
    float* h = state.h[static_cast<std::size_t>(l)].data();
    float* c = state.c[static_cast<std::size_t>(l)].data();
    for (Eigen::Index t = 0; t < t_count; ++t) {
      lstm_cell(b.gates.col(t), w.w_hh[l], h, c);
      outs[l]->col(t) = Eigen::Map<const Eigen::VectorXf>(h, kH);
    }
  }
  auto logits = b.logits.leftCols(t_count);
  logits.noalias() = w.out_w * b.h1.leftCols(t_count);
  logits.colwise() += w.out_b;
  for (Eigen::Index t = 0; t < t_count; ++t) {
    const float* lg = b.logits.col(t).data();
    softmax3(lg, softmax_out.data() + t * kC);
    if (logits_out) std::copy(lg, lg + kC, logits_out->data() + t * kC);
  }
}

}  // namespace dancecraft::analysis

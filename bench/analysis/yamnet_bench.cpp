// YAMNet benchmark, single thread: front end (15600 samples -> 96 x 64 log-mel) and network
// (patch -> 521 scores) per patch, median and p95, against two baselines in the same run:
//   naive  - the same network in plain scalar loops (what a first port would be)
//   eigen  - pointwise convs and classifier as Eigen GEMMs (Eigen repacks the weights on
//            every call and may heap-allocate), depthwise convs as plain loops
//   port   - YamnetModel::run (weights packed once at load, register-blocked kernels)
// Each baseline's scores are compared with the port's, so a fast but wrong kernel shows.
// Usage: bench_yamnet [--models DIR] [--runs N] [--json]
#include <Eigen/Core>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "common/harness.hpp"
#include "dancecraft/analysis/yamnet.hpp"
#include "dancecraft/core/data_path.hpp"
#include "dancecraft/core/error.hpp"
#include "dancecraft/core/safetensors.hpp"

using namespace dancecraft;
using namespace dancecraft::analysis;
using Clock = std::chrono::steady_clock;

namespace {

struct Stats {
  double min_us = 0, median_us = 0, p95_us = 0;
};

template <class F>
Stats time_runs(int runs, F&& f) {
  f();  // warm caches and page in the weights
  std::vector<double> us(runs);
  for (int i = 0; i < runs; ++i) {
    const auto t0 = Clock::now();
    f();
    us[i] = std::chrono::duration<double, std::micro>(Clock::now() - t0).count();
  }
  std::sort(us.begin(), us.end());
  return {us.front(), us[us.size() / 2], us[std::min(us.size() - 1, us.size() * 95 / 100)]};
}

// The reference network, straight from ARCHITECTURE.md, with a switch for the pointwise
// product. Deliberately simple: HWC vectors, bounds checks in the inner loops.
class Baseline {
 public:
  explicit Baseline(const std::filesystem::path& file) {
    const core::SafeTensors st(file);
    l1_w_ = st.dequantized_weight("layer1.conv", {32, 3, 3, 1});
    l1_b_ = st.floats("layer1.conv.bias", {32});
    for (int i = 0; i < 13; ++i) {
      const std::string n = "layer" + std::to_string(i + 2);
      Layer l;
      l.cin = kSpec[i][0];
      l.cout = kSpec[i][1];
      l.stride = kSpec[i][2];
      l.dw_w = st.dequantized_weight(n + ".depthwise", {1, 3, 3, l.cin});
      l.dw_b = st.floats(n + ".depthwise.bias", {l.cin});
      l.pw_w = st.dequantized_weight(n + ".pointwise", {l.cout, 1, 1, l.cin});
      l.pw_b = st.floats(n + ".pointwise.bias", {l.cout});
      layers_.push_back(std::move(l));
    }
    cls_w_ = st.dequantized_weight("classifier", {521, 1024});
    cls_b_ = st.floats("classifier.bias", {521});
  }

  void run(const std::vector<float>& patch, bool eigen, std::vector<float>& scores) {
    int h = 48, w = 32, c = 32;
    x_.assign(std::size_t(h) * w * c, 0.0f);
    for (int oh = 0; oh < h; ++oh)
      for (int ow = 0; ow < w; ++ow)
        for (int o = 0; o < 32; ++o) {
          float s = l1_b_[o];
          for (int kh = 0; kh < 3; ++kh)
            for (int kw = 0; kw < 3; ++kw) {
              const int ih = 2 * oh + kh, iw = 2 * ow + kw;  // SAME, stride 2: pad 0 before
              if (ih < 96 && iw < 64) s += patch[ih * 64 + iw] * l1_w_[o * 9 + kh * 3 + kw];
            }
          x_[(std::size_t(oh) * w + ow) * c + o] = std::max(s, 0.0f);
        }
    for (const Layer& l : layers_) {
      const int ho = (h + l.stride - 1) / l.stride, wo = (w + l.stride - 1) / l.stride;
      const int pad = l.stride == 1 ? 1 : 0;
      y_.assign(std::size_t(ho) * wo * c, 0.0f);
      for (int oh = 0; oh < ho; ++oh)
        for (int ow = 0; ow < wo; ++ow)
          for (int ch = 0; ch < c; ++ch) {
            float s = l.dw_b[ch];
            for (int kh = 0; kh < 3; ++kh)
              for (int kw = 0; kw < 3; ++kw) {
                const int ih = oh * l.stride + kh - pad, iw = ow * l.stride + kw - pad;
                if (ih >= 0 && ih < h && iw >= 0 && iw < w)
                  s += x_[(std::size_t(ih) * w + iw) * c + ch] * l.dw_w[(kh * 3 + kw) * c + ch];
              }
            y_[(std::size_t(oh) * wo + ow) * c + ch] = std::max(s, 0.0f);
          }
      h = ho;
      w = wo;
      const int m = h * w;
      x_.assign(std::size_t(m) * l.cout, 0.0f);
      if (eigen) {
        using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
        Eigen::Map<const RowMat> a(y_.data(), m, l.cin);
        Eigen::Map<const Eigen::MatrixXf> wt(l.pw_w.data(), l.cin,
                                             l.cout);  // [out][in] = W^T col-major
        Eigen::Map<RowMat> out(x_.data(), m, l.cout);
        out.noalias() = a * wt;
        out.rowwise() += Eigen::Map<const Eigen::RowVectorXf>(l.pw_b.data(), l.cout);
        out = out.cwiseMax(0.0f);
      } else {
        for (int r = 0; r < m; ++r)
          for (int o = 0; o < l.cout; ++o) {
            float s = l.pw_b[o];
            for (int k = 0; k < l.cin; ++k)
              s += y_[std::size_t(r) * l.cin + k] * l.pw_w[std::size_t(o) * l.cin + k];
            x_[std::size_t(r) * l.cout + o] = std::max(s, 0.0f);
          }
      }
      c = l.cout;
    }
    std::vector<float>& emb = y_;
    emb.assign(1024, 0.0f);
    for (int p = 0; p < h * w; ++p)
      for (int ch = 0; ch < 1024; ++ch) emb[ch] += x_[std::size_t(p) * 1024 + ch] / (h * w);
    scores.resize(521);
    if (eigen) {
      using RowMat = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
      Eigen::Map<Eigen::VectorXf> s(scores.data(), 521);
      s.noalias() = Eigen::Map<const RowMat>(cls_w_.data(), 521, 1024) *
                    Eigen::Map<const Eigen::VectorXf>(emb.data(), 1024);
      s += Eigen::Map<const Eigen::VectorXf>(cls_b_.data(), 521);
    } else {
      for (int j = 0; j < 521; ++j) {
        float s = cls_b_[j];
        for (int k = 0; k < 1024; ++k) s += cls_w_[std::size_t(j) * 1024 + k] * emb[k];
        scores[j] = s;
      }
    }
    for (float& s : scores) s = 1.0f / (1.0f + std::exp(-s));
  }

 private:
  static constexpr int kSpec[13][3] = {{32, 64, 1},    {64, 128, 2},  {128, 128, 1}, {128, 256, 2},
                                       {256, 256, 1},  {256, 512, 2}, {512, 512, 1}, {512, 512, 1},
                                       {512, 512, 1},  {512, 512, 1}, {512, 512, 1}, {512, 1024, 2},
                                       {1024, 1024, 1}};
  struct Layer {
    int cin = 0, cout = 0, stride = 1;
    std::vector<float> dw_w, dw_b, pw_w, pw_b;
  };
  std::vector<float> l1_w_, l1_b_, cls_w_, cls_b_;
  std::vector<Layer> layers_;
  std::vector<float> x_, y_;
};

}  // namespace

int main(int argc, char** argv) {
  bench::Cli cli("bench_yamnet", "YAMNet front end and network per patch, against baselines");
  std::optional<std::string> models_flag;
  int runs = 200;
  cli.app.add_option("--models", models_flag, "models directory");
  cli.app.add_option("--runs", runs, "timed runs per stage (at least 1)");
  if (const auto rc = cli.parse(argc, argv)) return *rc;
  const bool json = cli.json;
  runs = std::max(1, runs);
  cli.start(1);
  try {
    const auto file = core::resolve_models_dir(models_flag) / "yamnet" / "yamnet.safetensors";
    auto t0 = Clock::now();
    const YamnetModel model(file);
    const double load_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();

    // Uniform noise in [-0.5, 0.5): every band and channel active, no shortcut possible.
    std::vector<float> wave(YamnetFrontend::kPatchSamples);
    std::mt19937 rng(1234);
    std::uniform_real_distribution<float> u(-0.5f, 0.5f);
    for (float& x : wave) x = u(rng);

    YamnetFrontend frontend;
    std::vector<float> patch;
    patch.reserve(YamnetModel::kPatchValues);
    const Stats fe = time_runs(runs, [&] {
      patch.clear();
      frontend.log_mel_frames(wave, patch);
    });
    YamnetWorkspace ws;
    YamnetOutput out;
    const Stats net = time_runs(runs, [&] { model.run(patch, out, ws); });

    Baseline base(file);
    std::vector<float> scores;
    const int base_runs = std::max(1, runs / 10);  // the naive loops are slow
    const Stats naive = time_runs(base_runs, [&] { base.run(patch, false, scores); });
    float naive_diff = 0;
    for (int j = 0; j < 521; ++j)
      naive_diff = std::max(naive_diff, std::abs(scores[j] - out.scores[j]));
    const Stats eig = time_runs(runs, [&] { base.run(patch, true, scores); });
    float eigen_diff = 0;
    for (int j = 0; j < 521; ++j)
      eigen_diff = std::max(eigen_diff, std::abs(scores[j] - out.scores[j]));

    if (json) {
      nlohmann::json j;
      j["load_ms"] = load_ms;
      j["runs"] = runs;
      j["frontend_us"] = {{"min", fe.min_us}, {"median", fe.median_us}, {"p95", fe.p95_us}};
      j["network_us"] = {
          {"port", {{"min", net.min_us}, {"median", net.median_us}, {"p95", net.p95_us}}},
          {"eigen",
           {{"min", eig.min_us},
            {"median", eig.median_us},
            {"p95", eig.p95_us},
            {"max_score_diff", eigen_diff}}},
          {"naive",
           {{"min", naive.min_us},
            {"median", naive.median_us},
            {"p95", naive.p95_us},
            {"max_score_diff", naive_diff},
            {"runs", base_runs}}}};
      cli.write_json(std::move(j));
    } else {
      std::printf("YAMNet, one thread, per 96x64 patch (%d runs; naive %d)  load %.1f ms\n", runs,
                  base_runs, load_ms);
      // min is the figure to trust on a loaded machine; median and p95 include other load.
      bench::Table table;
      table.text("stage", 26).number("min us", 1, 10).number("median us", 1, 10);
      table.number("p95 us", 1, 10).text("max |d score|", 14);
      const auto row = [&](const char* name, const Stats& s, const std::string& diff) {
        table.row({name, s.min_us, s.median_us, s.p95_us, diff});
      };
      const auto g = [](float v) {
        char buf[32];
        std::snprintf(buf, sizeof buf, "%.2g", v);
        return std::string(buf);
      };
      row("frontend (15600 samples)", fe, "-");
      row("network: port", net, "reference");
      row("network: eigen gemm", eig, g(eigen_diff));
      row("network: naive loops", naive, g(naive_diff));
      row("frontend + port",
          {fe.min_us + net.min_us, fe.median_us + net.median_us, fe.p95_us + net.p95_us}, "-");
      table.print();
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_yamnet: %s\n", e.what());
    return 1;
  }
  return 0;
}

#include "dancecraft/analysis/tempo_likelihood.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <thread>

#include "dancecraft/core/error.hpp"
#include "dancecraft/core/file_io.hpp"

namespace dancecraft::analysis {

namespace {
constexpr std::array<const char*, kTempoFeatures> kNames = {
    "comb (score/best - 1)",
    "log comb (log max(score/best, 1e-3))",
    "bar support (support/best - 1; 0 without downbeats)",
    "3:2 ratio (max(0, m(1.5p)/m(p) - 1))",
    "2:1 ratio (max(0, m(2p)/m(p) - 1))",
    "3:1 ratio (max(0, m(3p)/m(p) - 1))",
    "half subdivision m(p/2)/m(p)",
    "third subdivision m(p/3)/m(p)",
    "comb at 2x minus own (0 out of range)",
    "comb at 1/2x minus own",
    "comb at 3/2x minus own",
    "comb at 2/3x minus own",
    "comb at 3x minus own",
    "comb at 1/3x minus own",
    "log-normal prior (-0.5 log2(bpm/100)^2)",
    "rbf 55 BPM",
    "rbf 73 BPM",
    "rbf 96 BPM",
    "rbf 127 BPM",
    "rbf 167 BPM",
    "rbf 220 BPM",
    "no downbeat evidence (1/0)",
};

// Softmax over bins of w . f(b); writes p and returns the log-sum-exp.
double window_softmax(std::span<const float> w, const float* f, std::size_t bins,
                      std::vector<double>& p) {
  p.resize(bins);
  double mx = -1e300;
  for (std::size_t b = 0; b < bins; ++b) {
    double s = 0;
    for (int k = 0; k < kTempoFeatures; ++k)
      s += static_cast<double>(w[static_cast<std::size_t>(k)]) * f[b * kTempoFeatures + k];
    p[b] = s;
    mx = std::max(mx, s);
  }
  double z = 0;
  for (double& v : p) z += v = std::exp(v - mx);
  for (double& v : p) v /= z;
  return mx + std::log(z);
}

// The label as a distribution over bins: a Gaussian of `sigma` bins around the target.
void target_distribution(float target, std::size_t bins, float sigma, std::vector<double>& q) {
  q.assign(bins, 0.0);
  double z = 0;
  const int lo = std::max(0, static_cast<int>(std::floor(target - 3 * sigma)));
  const int hi =
      std::min(static_cast<int>(bins) - 1, static_cast<int>(std::ceil(target + 3 * sigma)));
  for (int b = lo; b <= hi; ++b) {
    const double d = (b - target) / sigma;
    z += q[static_cast<std::size_t>(b)] = std::exp(-0.5 * d * d);
  }
  if (z > 0)
    for (double& v : q) v /= z;
}

// Loss and gradient over windows [begin, end).
double loss_grad(std::span<const float> w, const TempoTrainingSet& data, std::size_t begin,
                 std::size_t end, float sigma, std::array<double, kTempoFeatures>* grad) {
  std::vector<double> p, q;
  double loss = 0;
  const std::size_t bins = data.bins;
  for (std::size_t i = begin; i < end; ++i) {
    const float* f = data.features.data() + i * bins * kTempoFeatures;
    const double lse = window_softmax(w, f, bins, p);
    target_distribution(data.target_bin[i], bins, sigma, q);
    for (std::size_t b = 0; b < bins; ++b) {
      if (q[b] > 0) {
        double s = 0;
        for (int k = 0; k < kTempoFeatures; ++k)
          s += static_cast<double>(w[static_cast<std::size_t>(k)]) * f[b * kTempoFeatures + k];
        loss -= q[b] * (s - lse);
      }
      if (grad) {
        const double g = p[b] - q[b];
        if (g != 0)
          for (int k = 0; k < kTempoFeatures; ++k)
            (*grad)[static_cast<std::size_t>(k)] += g * f[b * kTempoFeatures + k];
      }
    }
  }
  return loss;
}

double parallel_loss(std::span<const float> w, const TempoTrainingSet& data, float sigma,
                     int threads, std::array<double, kTempoFeatures>* grad) {
  const auto t = static_cast<std::size_t>(std::max(1, threads));
  std::vector<double> losses(t, 0.0);
  std::vector<std::array<double, kTempoFeatures>> grads(t);
  for (auto& g : grads) g.fill(0.0);
  std::vector<std::thread> pool;
  const std::size_t n = data.windows();
  for (std::size_t j = 0; j < t; ++j)
    pool.emplace_back([&, j] {
      losses[j] = loss_grad(w, data, n * j / t, n * (j + 1) / t, sigma, grad ? &grads[j] : nullptr);
    });
  for (auto& th : pool) th.join();
  double loss = 0;
  if (grad) grad->fill(0.0);
  for (std::size_t j = 0; j < t; ++j) {
    loss += losses[j];
    if (grad)
      for (int k = 0; k < kTempoFeatures; ++k)
        (*grad)[static_cast<std::size_t>(k)] += grads[j][static_cast<std::size_t>(k)];
  }
  return n ? loss / static_cast<double>(n) : 0.0;
}
}  // namespace

std::span<const char* const> tempo_feature_names() { return kNames; }

float TempoLikelihoodModel::log_likelihood(std::span<const float> f) const {
  float s = 0;
  for (int k = 0; k < kTempoFeatures; ++k)
    s += weight[static_cast<std::size_t>(k)] * f[static_cast<std::size_t>(k)];
  return s;
}

TempoLikelihoodModel load_tempo_likelihood(const std::filesystem::path& file) {
  const std::string text = core::read_file(file);
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) fail(file.string(), "not a JSON object");
  TempoLikelihoodModel m;
  std::vector<float> w;
  try {
    w = j.at("weight").get<std::vector<float>>();
    m.trained_on = j.value("trained_on", "");
  } catch (const nlohmann::json::exception& e) {
    fail(file.string(), std::string("malformed tempo likelihood: ") + e.what());
  }
  if (w.size() != static_cast<std::size_t>(kTempoFeatures))
    fail(file.string(), "tempo likelihood has " + std::to_string(w.size()) + " weights, expected " +
                            std::to_string(kTempoFeatures));
  for (std::size_t k = 0; k < w.size(); ++k) {
    if (!std::isfinite(w[k])) fail(file.string(), "tempo likelihood has non-finite weights");
    m.weight[k] = w[k];
  }
  return m;
}

void save_tempo_likelihood(const TempoLikelihoodModel& m, const std::filesystem::path& file) {
  nlohmann::json j;
  j["format"] = "dancecraft tempo likelihood v1: log L(bin) = weight . features(bin)";
  j["features"] = std::vector<std::string>(kNames.begin(), kNames.end());
  j["trained_on"] = m.trained_on;
  j["weight"] = std::vector<float>(m.weight.begin(), m.weight.end());
  const std::string text = j.dump(1);
  if (file.has_parent_path()) std::filesystem::create_directories(file.parent_path());
  core::write_file_atomic(file, std::as_bytes(std::span<const char>(text.data(), text.size())));
}

double tempo_likelihood_loss(const TempoLikelihoodModel& model, const TempoTrainingSet& data,
                             float sigma) {
  return parallel_loss(model.weight, data, sigma, 2, nullptr);
}

TempoLikelihoodModel fit_tempo_likelihood(const TempoTrainingSet& data, const TempoFitOptions& o,
                                          const std::function<void(int, double)>& progress) {
  if (data.bins == 0 || data.features.size() != data.windows() * data.bins * kTempoFeatures)
    fail("fit_tempo_likelihood", "feature matrix does not match bins x windows");
  TempoLikelihoodModel m;
  // Start from the hand-set rule's shape: sharp comb, bar support, 3:2 penalty, prior.
  m.weight[0] = 10.f;
  m.weight[2] = 10.f;
  m.weight[3] = -30.f;
  m.weight[14] = 1.f;
  std::array<double, kTempoFeatures> g{}, mom{}, var{};
  const double b1 = 0.9, b2 = 0.999;
  for (int it = 1; it <= o.iterations; ++it) {
    const double loss = parallel_loss(m.weight, data, o.target_sigma_bins, o.threads, &g);
    const double n = static_cast<double>(std::max<std::size_t>(1, data.windows()));
    for (int k = 0; k < kTempoFeatures; ++k) {
      const auto kk = static_cast<std::size_t>(k);
      const double gk = g[kk] / n + 2.0 * o.l2 * m.weight[kk];
      mom[kk] = b1 * mom[kk] + (1 - b1) * gk;
      var[kk] = b2 * var[kk] + (1 - b2) * gk * gk;
      const double mh = mom[kk] / (1 - std::pow(b1, it)), vh = var[kk] / (1 - std::pow(b2, it));
      m.weight[kk] -= static_cast<float>(o.learning_rate * mh / (std::sqrt(vh) + 1e-8));
    }
    if (progress && (it % 25 == 0 || it == 1)) progress(it, loss);
  }
  return m;
}

}  // namespace dancecraft::analysis

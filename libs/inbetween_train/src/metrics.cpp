#include "dancecraft/inbetween_train/metrics.hpp"

#include <fftw3.h>

#include <cassert>
#include <cmath>
#include <mutex>

#include "dancecraft/motion/canonical.hpp"
#include "dancecraft/motion/forward_kinematics.hpp"

namespace dancecraft::inbetween {

GlobalPoses global_poses(const motion::Motion& m, int begin, int count) {
  const motion::Skeleton& skeleton = motion::canonical::skeleton();
  assert(m.num_joints == skeleton.size() && begin >= 0 && begin + count <= m.num_frames);
  GlobalPoses out;
  out.num_frames = count;
  out.num_joints = m.num_joints;
  const auto J = static_cast<std::size_t>(m.num_joints);
  out.rotations.resize(J * static_cast<std::size_t>(count));
  out.positions.resize(out.rotations.size());
  std::vector<Transform> world(J);
  for (int i = 0; i < count; ++i) {
    motion::forward_kinematics(skeleton, m, begin + i, world);
    for (std::size_t j = 0; j < J; ++j) {
      out.rotations[i * J + j] = world[j].rotation;
      out.positions[i * J + j] = world[j].translation;
    }
  }
  return out;
}

void PositionStatsBuilder::add(const GlobalPoses& poses) {
  const std::size_t coords = static_cast<std::size_t>(poses.num_joints) * 3;
  if (sum_.empty()) {
    sum_.assign(coords, 0.0);
    sum_sq_.assign(coords, 0.0);
  }
  assert(sum_.size() == coords);
  for (int f = 0; f < poses.num_frames; ++f)
    for (std::size_t c = 0; c < coords; ++c) {
      const double v = poses.positions[f * static_cast<std::size_t>(poses.num_joints) + c / 3]
                                      [static_cast<Eigen::Index>(c % 3)];
      sum_[c] += v;
      sum_sq_[c] += v * v;
    }
  frames_ += static_cast<std::size_t>(poses.num_frames);
}

PositionStats PositionStatsBuilder::finish() const {
  PositionStats stats;
  stats.mean.resize(sum_.size());
  stats.std.resize(sum_.size());
  const double n = frames_ > 0 ? static_cast<double>(frames_) : 1.0;
  for (std::size_t c = 0; c < sum_.size(); ++c) {
    stats.mean[c] = sum_[c] / n;
    const double var = std::max(0.0, sum_sq_[c] / n - stats.mean[c] * stats.mean[c]);
    stats.std[c] = var > 1e-12 ? std::sqrt(var) : 1.0;
  }
  return stats;
}

namespace {

// FFTW plans are made under one lock (planning is not thread-safe) and kept per thread for
// the length last used; executing a plan on the thread's own buffers is safe.
std::mutex fftw_planner_mutex;

struct RealPartDft {
  int n = 0;
  float* in = nullptr;
  fftwf_complex* out = nullptr;
  fftwf_plan plan = nullptr;

  ~RealPartDft() { reset(); }
  void reset() {
    const std::lock_guard lock(fftw_planner_mutex);
    if (plan) fftwf_destroy_plan(plan);
    fftwf_free(in);
    fftwf_free(out);
    plan = nullptr;
    in = nullptr;
    out = nullptr;
  }
  // The real part of the full n-point DFT of x (numpy's np.real(np.fft.fft(x))).
  void run(std::span<const float> x, std::span<double> re) {
    const int len = static_cast<int>(x.size());
    if (len != n) {
      reset();
      const std::lock_guard lock(fftw_planner_mutex);
      n = len;
      in = fftwf_alloc_real(static_cast<std::size_t>(n));
      out = fftwf_alloc_complex(static_cast<std::size_t>(n / 2 + 1));
      plan = fftwf_plan_dft_r2c_1d(n, in, out, FFTW_ESTIMATE);
    }
    for (int t = 0; t < n; ++t) in[t] = x[static_cast<std::size_t>(t)];
    fftwf_execute(plan);
    // r2c gives bins 0..n/2; a real signal's spectrum is conjugate-symmetric, so the real
    // part of bin k equals that of bin n - k.
    for (int k = 0; k <= n / 2; ++k) re[static_cast<std::size_t>(k)] = out[k][0];
    for (int k = n / 2 + 1; k < n; ++k) re[static_cast<std::size_t>(k)] = out[n - k][0];
  }
};

}  // namespace

NpssTerm npss_term(std::span<const float> pred, std::span<const float> truth, int frames,
                   int features) {
  assert(pred.size() == truth.size() &&
         pred.size() == static_cast<std::size_t>(frames) * static_cast<std::size_t>(features));
  thread_local RealPartDft dft;
  const auto T = static_cast<std::size_t>(frames);
  std::vector<float> series_p(T), series_t(T);
  std::vector<double> re_p(T), re_t(T);
  NpssTerm term;
  for (int c = 0; c < features; ++c) {
    for (std::size_t t = 0; t < T; ++t) {
      series_p[t] = pred[t * static_cast<std::size_t>(features) + static_cast<std::size_t>(c)];
      series_t[t] = truth[t * static_cast<std::size_t>(features) + static_cast<std::size_t>(c)];
    }
    dft.run(series_p, re_p);
    dft.run(series_t, re_t);
    double total_p = 0, total_t = 0;
    for (std::size_t k = 0; k < T; ++k) {
      re_p[k] *= re_p[k];
      re_t[k] *= re_t[k];
      total_p += re_p[k];
      total_t += re_t[k];
    }
    if (total_t <= 0) continue;  // weight 0: contributes nothing to the weighted mean
    double cdf_p = 0, cdf_t = 0, emd = 0;
    for (std::size_t k = 0; k < T; ++k) {
      // A prediction with no power at all has no spectrum to compare: its CDF stays at 0,
      // the largest distance short of NaN.
      cdf_p += total_p > 0 ? re_p[k] / total_p : 0.0;
      cdf_t += re_t[k] / total_t;
      emd += std::abs(cdf_p - cdf_t);
    }
    term.weighted_emd += total_t * emd;
    term.weight += total_t;
  }
  return term;
}

void MetricAccumulator::add(const GlobalPoses& prediction, const GlobalPoses& truth) {
  assert(prediction.num_frames == truth.num_frames && prediction.num_joints == truth.num_joints);
  const auto J = static_cast<std::size_t>(truth.num_joints);
  const int T = truth.num_frames;
  for (int f = 0; f < T; ++f) {
    double q2 = 0, p2 = 0;
    for (std::size_t j = 0; j < J; ++j) {
      const Quat& a = prediction.rotations[f * J + j];
      const Quat& b = truth.rotations[f * J + j];
      q2 += static_cast<double>((a.coeffs() - b.coeffs()).squaredNorm());
      const Vec3 d = prediction.positions[f * J + j] - truth.positions[f * J + j];
      for (int c = 0; c < 3; ++c) {
        // (pred - mean) / std - (truth - mean) / std = (pred - truth) / std.
        const double z = d[c] / stats_->std[j * 3 + static_cast<std::size_t>(c)];
        p2 += z * z;
      }
    }
    l2q_sum_ += std::sqrt(q2);
    l2p_sum_ += std::sqrt(p2);
  }
  // NPSS features: the four components of every joint's global quaternion, in w, x, y, z order.
  const std::size_t F = J * 4;
  // Reused between windows, per thread: an accumulator is then only its sums, cheap to keep
  // one per window (run_benchmark sums them in window order, whichever thread filled them).
  thread_local std::vector<float> pred_features, truth_features;
  pred_features.resize(static_cast<std::size_t>(T) * F);
  truth_features.resize(pred_features.size());
  for (int f = 0; f < T; ++f)
    for (std::size_t j = 0; j < J; ++j) {
      const Quat& a = prediction.rotations[f * J + j];
      const Quat& b = truth.rotations[f * J + j];
      float* p = &pred_features[f * F + j * 4];
      float* t = &truth_features[f * F + j * 4];
      p[0] = a.w(), p[1] = a.x(), p[2] = a.y(), p[3] = a.z();
      t[0] = b.w(), t[1] = b.x(), t[2] = b.y(), t[3] = b.z();
    }
  const NpssTerm term = npss_term(pred_features, truth_features, T, static_cast<int>(F));
  npss_emd_ += term.weighted_emd;
  npss_weight_ += term.weight;
  frames_ += static_cast<std::size_t>(T);
  windows_ += 1;
}

void MetricAccumulator::merge(const MetricAccumulator& other) {
  l2q_sum_ += other.l2q_sum_;
  l2p_sum_ += other.l2p_sum_;
  npss_emd_ += other.npss_emd_;
  npss_weight_ += other.npss_weight_;
  windows_ += other.windows_;
  frames_ += other.frames_;
}

Metrics MetricAccumulator::result() const {
  Metrics m;
  m.windows = windows_;
  m.frames = frames_;
  if (frames_ == 0) return m;
  m.l2q = l2q_sum_ / static_cast<double>(frames_);
  m.l2p = l2p_sum_ / static_cast<double>(frames_);
  m.npss = npss_weight_ > 0 ? npss_emd_ / npss_weight_ : 0.0;
  return m;
}

}  // namespace dancecraft::inbetween

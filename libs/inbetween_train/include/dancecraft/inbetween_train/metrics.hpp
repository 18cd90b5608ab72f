#pragma once
// The LAFAN1 benchmark's three metrics (Harvey et al. 2020, `benchmarks.py`), on global joint
// rotations and positions from forward kinematics:
//  - L2Q: per frame, the L2 norm of the difference of all global joint quaternions (no sign
//    alignment), averaged over frames and windows;
//  - L2P: per frame, the L2 norm of the difference of all global joint positions, each
//    coordinate normalised by the training windows' mean and standard deviation;
//  - NPSS: per feature (global quaternion component), power = (real part of the DFT over the
//    scored frames)^2, normalised to sum 1, cumulated; the L1 distance between prediction and
//    truth, averaged over windows and features weighted by the truth's total power.
#include <cstddef>
#include <span>
#include <vector>

#include "dancecraft/motion/motion.hpp"

namespace dancecraft::inbetween {

// Global rotations and positions of frames [begin, begin + count) of a canonical motion,
// frame-major (frames x joints).
struct GlobalPoses {
  int num_frames = 0;
  int num_joints = 0;
  std::vector<Quat> rotations;
  std::vector<Vec3> positions;
};
GlobalPoses global_poses(const motion::Motion& m, int begin, int count);

// Per-coordinate mean and standard deviation (population, as numpy's std) of global joint
// positions, joints x 3, over every frame of the training windows.
struct PositionStats {
  std::vector<double> mean;
  std::vector<double> std;
};
class PositionStatsBuilder {
 public:
  void add(const GlobalPoses& poses);
  std::size_t frames() const { return frames_; }
  // Coordinates that never vary get std 1, so they count in metres rather than divide by 0.
  PositionStats finish() const;

 private:
  std::vector<double> sum_, sum_sq_;
  std::size_t frames_ = 0;
};

// One window's NPSS contribution: sum over features of weight * emd, and the sum of weights.
struct NpssTerm {
  double weighted_emd = 0;
  double weight = 0;
};
// pred and truth are time-major: frames x features.
NpssTerm npss_term(std::span<const float> pred, std::span<const float> truth, int frames,
                   int features);

struct Metrics {
  double l2q = 0;
  double l2p = 0;
  double npss = 0;
  std::size_t windows = 0;
  std::size_t frames = 0;
};

// Sums the three metrics over windows; merge() joins accumulators filled by other threads.
class MetricAccumulator {
 public:
  explicit MetricAccumulator(const PositionStats& stats) : stats_(&stats) {}
  void add(const GlobalPoses& prediction, const GlobalPoses& truth);
  void merge(const MetricAccumulator& other);
  Metrics result() const;

 private:
  const PositionStats* stats_;
  double l2q_sum_ = 0, l2p_sum_ = 0, npss_emd_ = 0, npss_weight_ = 0;
  std::size_t windows_ = 0, frames_ = 0;
};

}  // namespace dancecraft::inbetween

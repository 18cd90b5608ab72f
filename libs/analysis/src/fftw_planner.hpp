// FFTW's planner is not thread-safe (fftw_plan_*, fftwf_plan_* and the destroy_plan calls
// share the planner's global state, across both precisions); executing a plan is. Every file
// of this library that makes or destroys a plan holds this one process-wide lock while it does.
// Private to the analysis library.
#pragma once

#include <mutex>

namespace dancecraft::analysis::detail {

inline std::mutex& fftw_planner_mutex() {
  static std::mutex m;
  return m;
}

// Held around every fftw(f)_plan_* and fftw(f)_destroy_plan call.
class FftwPlannerLock {
 public:
  FftwPlannerLock() : lock_(fftw_planner_mutex()) {}

 private:
  std::lock_guard<std::mutex> lock_;
};

}  // namespace dancecraft::analysis::detail

// Shared inference objects under concurrency: the server hands one TransitionGenerator to
// every session's worker and `bench inbetween` one TransitionNet to every benchmark thread,
// so the shipped networks run the same transitions on four threads at once, several rounds,
// and every output float must equal the one-thread result bit for bit. Its own binary with
// the ctest label `concurrency`, so the ThreadSanitizer build (scripts/tsan.sh) runs it alone.
#include <dlfcn.h>
#include <gtest/gtest.h>

#include <atomic>
#include <barrier>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "dancecraft/inbetween/baselines.hpp"
#include "dancecraft/inbetween/transition_net.hpp"
#include "dancecraft/inbetween/window.hpp"
#include "dancecraft/inbetween_train/benchmark.hpp"
#include "test_clips.hpp"

// libtorch's GEMMs go to the system BLAS, Debian's libopenblas0-serial, which gives wrong
// products when two threads call it at once (transition_net.cpp). The definitions below come
// first in the dynamic symbol lookup, so every sgemm_ and sgemv_ libtorch makes passes
// through them on its way to the real one: they count the calls and the most in flight at
// once. A race shows in a few fills in a thousand; an overlap shows on every run.
namespace {
std::atomic<int> blas_in_flight{0}, blas_most_at_once{0};
std::atomic<long> blas_calls{0};

class BlasCall {
 public:
  BlasCall() {
    blas_calls.fetch_add(1);
    const int now = blas_in_flight.fetch_add(1) + 1;
    int most = blas_most_at_once.load();
    while (now > most && !blas_most_at_once.compare_exchange_weak(most, now)) {
    }
  }
  ~BlasCall() { blas_in_flight.fetch_sub(1); }
  BlasCall(const BlasCall&) = delete;
  BlasCall& operator=(const BlasCall&) = delete;
};

template <class Fn>
Fn* real_symbol(const char* name) {
  void* f = dlsym(RTLD_NEXT, name);
  if (!f) std::abort();  // no BLAS behind libtorch: nothing could have called this
  return reinterpret_cast<Fn*>(f);
}
}  // namespace

// The Fortran BLAS signatures libtorch declares (aten/src/ATen/native/CPUBlas.cpp).
extern "C" void sgemm_(char* transa, char* transb, int* m, int* n, int* k, float* alpha,
                       const float* a, int* lda, const float* b, int* ldb, float* beta, float* c,
                       int* ldc) {
  using Fn = void(char*, char*, int*, int*, int*, float*, const float*, int*, const float*, int*,
                  float*, float*, int*);
  static Fn* const real = real_symbol<Fn>("sgemm_");
  const BlasCall call;
  real(transa, transb, m, n, k, alpha, a, lda, b, ldb, beta, c, ldc);
}
extern "C" void sgemv_(char* trans, int* m, int* n, float* alpha, const float* a, int* lda,
                       const float* x, int* incx, float* beta, float* y, int* incy) {
  using Fn =
      void(char*, int*, int*, float*, const float*, int*, const float*, int*, float*, float*, int*);
  static Fn* const real = real_symbol<Fn>("sgemv_");
  const BlasCall call;
  real(trans, m, n, alpha, a, lda, x, incx, beta, y, incy);
}

namespace dancecraft::inbetween {
namespace {

namespace fs = std::filesystem;

// The BLAS was reached (the counting above is in the path) and never by two threads at once.
void expect_blas_never_overlapped(const std::string& what) {
  EXPECT_GT(blas_calls.load(), 0) << what
                                  << ": libtorch's sgemm_/sgemv_ did not come through this test's";
  EXPECT_EQ(blas_most_at_once.load(), 1) << what << ": two threads were inside the BLAS at once";
}
void reset_blas_counts() {
  blas_calls = 0;
  blas_most_at_once = 0;
}

constexpr int kThreads = 4;
constexpr int kRounds = 3;
constexpr int kP = TransitionGenerator::kPast, kG = TransitionGenerator::kGap,
              kF = TransitionGenerator::kFuture;

// The weights in the repository: the network and its no-transformer ablation.
std::vector<fs::path> shipped_weights() {
  const fs::path net = default_transition_weights();
  std::vector<fs::path> out;
  for (const fs::path& p : {net, net.parent_path() / "transition_net_notransformer.safetensors"})
    if (fs::exists(p)) out.push_back(p);
  return out;
}

// 160-frame stretches, each a different motion: walks turned and paced differently, and
// real Bandai-2 walks from the shared data (a transition between two moments of a take).
std::vector<motion::Motion> stretches() {
  std::vector<motion::Motion> out;
  for (int k = 0; k < 4; ++k)
    out.push_back(test::walking_clip(kP + kG + kF, -60.0f + 35.0f * static_cast<float>(k),
                                     Vec3(0.4f * static_cast<float>(k), 0, -1.0f)));
  const motion::Library walks = test::bandai_sample(DANCECRAFT_TEST_DATA, 2);
  for (const motion::LibraryClip& clip : walks.clips)
    for (int b = 0; b + kP + kG + kF <= clip.motion.num_frames && out.size() < 8; b += 97)
      out.push_back(clip.motion.slice(b, b + kP + kG + kF));
  return out;
}

// The first float that differs, as "frame f joint j", or "" when the two are bit-identical.
std::string first_difference(const motion::Motion& a, const motion::Motion& b) {
  if (a.num_frames != b.num_frames || a.num_joints != b.num_joints) return "sizes differ";
  for (int f = 0; f < a.num_frames; ++f) {
    for (int j = 0; j < a.num_joints; ++j)
      if (std::memcmp(a.rotation(f, j).coeffs().data(), b.rotation(f, j).coeffs().data(),
                      4 * sizeof(float)) != 0)
        return "frame " + std::to_string(f) + " joint " + std::to_string(j) + " rotation";
    const auto u = static_cast<std::size_t>(f);
    if (std::memcmp(a.root_translation[u].data(), b.root_translation[u].data(),
                    3 * sizeof(float)) != 0)
      return "frame " + std::to_string(f) + " root";
  }
  return "";
}

// Runs `job(i)` for every input on kThreads threads released together, kRounds times; each
// thread starts at a different input so that different transitions overlap. Returns every
// output as [round][thread][input].
template <class Job>
std::vector<std::vector<std::vector<motion::Motion>>> on_threads(std::size_t inputs,
                                                                 const Job& job) {
  std::vector<std::vector<std::vector<motion::Motion>>> out(
      kRounds,
      std::vector<std::vector<motion::Motion>>(kThreads, std::vector<motion::Motion>(inputs)));
  for (int r = 0; r < kRounds; ++r) {
    std::barrier start(kThreads);
    std::vector<std::thread> pool;
    for (int t = 0; t < kThreads; ++t)
      pool.emplace_back([&, t] {
        start.arrive_and_wait();
        for (std::size_t k = 0; k < inputs; ++k) {
          const std::size_t i = (k + static_cast<std::size_t>(t) * 3) % inputs;
          out[static_cast<std::size_t>(r)][static_cast<std::size_t>(t)][i] = job(i);
        }
      });
    for (std::thread& p : pool) p.join();
  }
  return out;
}

void expect_all_equal(const std::vector<motion::Motion>& reference,
                      const std::vector<std::vector<std::vector<motion::Motion>>>& runs,
                      const std::string& what) {
  int mismatches = 0;
  std::ostringstream first;
  for (std::size_t r = 0; r < runs.size(); ++r)
    for (std::size_t t = 0; t < runs[r].size(); ++t)
      for (std::size_t i = 0; i < reference.size(); ++i)
        if (const std::string d = first_difference(runs[r][t][i], reference[i]); !d.empty()) {
          if (mismatches++ == 0)
            first << "round " << r << " thread " << t << " input " << i << ": " << d;
        }
  EXPECT_EQ(mismatches, 0) << what << ": " << mismatches << " of "
                           << runs.size() * kThreads * reference.size()
                           << " outputs differ from one thread's, first " << first.str();
}

TEST(TransitionConcurrency, OneSharedNetFillsBitIdenticallyOnFourThreads) {
  const auto weights = shipped_weights();
  if (weights.empty())
    GTEST_SKIP() << "no weights in " << default_transition_weights().parent_path();
  std::vector<motion::Motion> windows;
  for (const motion::Motion& s : stretches())
    windows.push_back(canonical_window(s, 0, s.num_frames, kP - 1));
  for (const fs::path& w : weights) {
    const std::unique_ptr<const TransitionNet> net = TransitionNet::load(w);
    auto fill = [&](std::size_t i) {
      motion::Motion m = windows[i];
      net->fill(m, kP, kG);
      return m;
    };
    std::vector<motion::Motion> reference;
    for (std::size_t i = 0; i < windows.size(); ++i) reference.push_back(fill(i));
    // The network changed the placeholders (else equal outputs would prove little).
    motion::Motion slerp = windows[0];
    Interpolation{}.fill(slerp, kP, kG);
    EXPECT_NE(first_difference(reference[0], slerp), "") << w;
    reset_blas_counts();
    expect_all_equal(reference, on_threads(windows.size(), fill), w.filename().string());
    expect_blas_never_overlapped(w.filename().string());
  }
}

// As the server uses it: one generator, every session's worker calling generate().
TEST(TransitionConcurrency, OneSharedGeneratorMatchesOneThreadBitForBit) {
  const auto weights = shipped_weights();
  if (weights.empty())
    GTEST_SKIP() << "no weights in " << default_transition_weights().parent_path();
  const std::vector<motion::Motion> inputs = stretches();
  for (const fs::path& w : weights) {
    const TransitionGenerator generator(w);
    ASSERT_TRUE(generator.learned()) << generator.warning();
    auto generate = [&](std::size_t i) {
      return generator.generate(inputs[i].slice(0, kP), inputs[i].slice(kP + kG, kP + kG + kF));
    };
    std::vector<motion::Motion> reference;
    for (std::size_t i = 0; i < inputs.size(); ++i) reference.push_back(generate(i));
    reset_blas_counts();
    expect_all_equal(reference, on_threads(inputs.size(), generate), w.filename().string());
    expect_blas_never_overlapped(w.filename().string());
  }
}

// `bench inbetween --threads N` prints the same figures for every N: the windows' scores are
// summed in window order, whichever thread filled them.
TEST(TransitionConcurrency, BenchmarkFiguresDoNotDependOnTheThreadCount) {
  motion::Library library;
  const char* names[] = {"x/a", "x/b", "x/c", "x/d", "x/e", "x/f", "x/g", "x/h"};
  for (int k = 0; k < 8; ++k) {
    motion::LibraryClip clip;
    clip.info.name = names[k];
    clip.info.kind = motion::ClipKind::kDance;
    clip.motion = test::walking_clip(400, 20.0f * static_cast<float>(k), Vec3::Zero());
    library.clips.push_back(clip);
  }
  const BenchmarkData data = prepare_benchmark(library, dance_setting(), dance_split);
  ASSERT_GT(data.test_windows.size(), 4u);
  const Interpolation interp;
  std::vector<std::unique_ptr<const TransitionNet>> nets;
  std::vector<const Inbetweener*> methods{&interp};
  for (const fs::path& w : shipped_weights()) {
    nets.push_back(TransitionNet::load(w));
    methods.push_back(nets.back().get());
  }
  const std::vector<BenchmarkRow> one = run_benchmark(data, methods, 1);
  for (int round = 0; round < 2; ++round) {
    const std::vector<BenchmarkRow> many = run_benchmark(data, methods, kThreads);
    ASSERT_EQ(many.size(), one.size());
    for (std::size_t r = 0; r < one.size(); ++r) {
      const Metrics &a = one[r].metrics, &b = many[r].metrics;
      EXPECT_EQ(a.windows, b.windows);
      // Exact: the printed figures are these doubles.
      EXPECT_EQ(a.l2q, b.l2q) << one[r].method;
      EXPECT_EQ(a.l2p, b.l2p) << one[r].method;
      EXPECT_EQ(a.npss, b.npss) << one[r].method;
    }
  }
}

}  // namespace
}  // namespace dancecraft::inbetween

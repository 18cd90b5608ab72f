#include "dancecraft/synth/transition_worker.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <vector>

namespace dancecraft::synth {
namespace {

motion::Motion frames(int n) { return motion::Motion::with_size(n, 1, 30.0f); }

TEST(TransitionWorker, RunsJobsInOrderOnItsOwnThread) {
  TransitionWorker worker;
  const std::thread::id caller = std::this_thread::get_id();
  std::vector<int> order;  // written by the worker only, read after every future is ready
  std::atomic<bool> elsewhere{true};
  std::vector<std::future<motion::Motion>> results;
  for (int i = 1; i <= 5; ++i)
    results.push_back(worker.submit([i, &order, &elsewhere, caller] {
      if (std::this_thread::get_id() == caller) elsewhere = false;
      order.push_back(i);
      return frames(i);
    }));
  for (int i = 0; i < 5; ++i)
    EXPECT_EQ(results[static_cast<std::size_t>(i)].get().num_frames, i + 1);
  EXPECT_EQ(order, (std::vector<int>{1, 2, 3, 4, 5}));
  EXPECT_TRUE(elsewhere);
}

TEST(TransitionWorker, AJobsExceptionComesThroughItsFutureAndTheWorkerGoesOn) {
  TransitionWorker worker;
  auto bad = worker.submit([]() -> motion::Motion { throw std::runtime_error("network failed"); });
  auto good = worker.submit([] { return frames(3); });
  EXPECT_THROW(bad.get(), std::runtime_error);
  EXPECT_EQ(good.get().num_frames, 3);
}

TEST(TransitionWorker, DroppingAFutureDoesNotWaitAndTheDestructorFinishesTheQueue) {
  // The jobs wait for a release that comes only after their futures are dropped: had a
  // dropped future waited for its job (std::async's does), the first would see no release
  // within its 5 s and say so, rather than hang the test.
  std::atomic<bool> released{false};
  std::atomic<int> done{0}, saw_release{0};
  {
    TransitionWorker worker;
    for (int i = 0; i < 3; ++i)
      (void)worker.submit([&] {
        const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
        while (!released && std::chrono::steady_clock::now() < until)
          std::this_thread::sleep_for(std::chrono::milliseconds(1));
        saw_release += released ? 1 : 0;
        ++done;
        return frames(1);
      });
    released = true;
  }  // the destructor finishes all three
  EXPECT_EQ(done.load(), 3);
  EXPECT_EQ(saw_release.load(), 3);
}

}  // namespace
}  // namespace dancecraft::synth

#include "dancecraft/synth/transition_worker.hpp"

#include <utility>

namespace dancecraft::synth {

TransitionWorker::TransitionWorker() : thread_([this] { loop(); }) {}

TransitionWorker::~TransitionWorker() {
  {
    const std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_one();
  thread_.join();
}

std::future<motion::Motion> TransitionWorker::submit(std::function<motion::Motion()> job) {
  std::packaged_task<motion::Motion()> task(std::move(job));
  std::future<motion::Motion> result = task.get_future();
  {
    const std::lock_guard lock(mutex_);
    jobs_.push_back(std::move(task));
  }
  wake_.notify_one();
  return result;
}

void TransitionWorker::loop() {
  for (;;) {
    std::packaged_task<motion::Motion()> task;
    {
      std::unique_lock lock(mutex_);
      wake_.wait(lock, [this] { return stopping_ || !jobs_.empty(); });
      if (jobs_.empty()) return;  // stopping, and nothing left to finish
      task = std::move(jobs_.front());
      jobs_.pop_front();
    }
    task();  // an exception is stored in the task's future
  }
}

}  // namespace dancecraft::synth

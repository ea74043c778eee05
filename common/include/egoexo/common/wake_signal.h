// A level-triggered wake-up flag: producers call Notify() from any thread; one consumer waits.
// Used to wake the render thread when a view or the scene changes.
#pragma once

#include <chrono>
#include <condition_variable>
#include <mutex>

namespace egoexo {

class WakeSignal {
 public:
  void Notify() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      pending_ = true;
    }
    cv_.notify_one();
  }
  // Returns true if notified (and clears the flag), false on timeout.
  template <typename Clock, typename Duration>
  bool WaitUntil(std::chrono::time_point<Clock, Duration> deadline) {
    std::unique_lock<std::mutex> lock(mutex_);
    const bool woke = cv_.wait_until(lock, deadline, [&] { return pending_; });
    pending_ = false;
    return woke;
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  bool pending_ = false;
};

}  // namespace egoexo

// An immutable, versioned value shared between threads (docs/ARCHITECTURE.md "Data flow").
//
// A writer publishes a new shared_ptr<const T>; readers take the current one and keep it as long
// as they need it. Readers never block the writer for longer than a pointer copy. Any thread may
// call any method.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>

namespace egoexo {

template <typename T>
class Snapshot {
 public:
  // Publishes `value` and wakes every waiter. Returns the new version (1, 2, ...).
  uint64_t Publish(std::shared_ptr<const T> value) {
    uint64_t version;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      value_ = std::move(value);
      version = ++version_;
    }
    cv_.notify_all();
    return version;
  }

  std::shared_ptr<const T> Get() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return value_;
  }

  uint64_t version() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return version_;
  }

  // Waits until the version exceeds `seen_version` or `timeout` passes; returns the version.
  template <typename Rep, typename Period>
  uint64_t WaitNewer(uint64_t seen_version, std::chrono::duration<Rep, Period> timeout) const {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait_for(lock, timeout, [&] { return version_ > seen_version; });
    return version_;
  }

 private:
  mutable std::mutex mutex_;
  mutable std::condition_variable cv_;
  std::shared_ptr<const T> value_;
  uint64_t version_ = 0;
};

}  // namespace egoexo

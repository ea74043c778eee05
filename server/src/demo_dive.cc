#include "demo_dive.h"

#include <chrono>
#include <string>

#include "egoexo/common/error.h"
#include "egoexo/common/time.h"

namespace egoexo::server {

void DemoOptions::Check() const {
  seabed.Check();
  if (!(update_hz >= 1 && update_hz <= 120)) {
    throw InputError("demo update rate must be within [1, 120] Hz, got " +
                     std::to_string(update_hz));
  }
}

DemoDive::DemoDive(const DemoOptions& options, Snapshot<SceneState>* scene, WakeSignal* wake)
    : options_(options),
      seabed_(options.seabed),
      survey_(seabed_, options.survey),
      scene_(scene),
      wake_(wake) {
  options_.Check();
}

DemoDive::~DemoDive() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void DemoDive::Start() {
  thread_ = std::thread([this] { Loop(); });
}

void DemoDive::Loop() {
  using Clock = std::chrono::steady_clock;
  const auto start = Clock::now();
  const auto period = std::chrono::duration<double>(1.0 / options_.update_hz);
  uint64_t version = 0;
  for (int64_t tick = 0; !stop_; ++tick) {
    const auto due = start + std::chrono::duration_cast<Clock::duration>(period * tick);
    std::this_thread::sleep_until(due);
    auto state = std::make_shared<SceneState>();
    state->version = ++version;
    state->capture_time_ns = WallClockNs();
    state->dive_time_s = std::chrono::duration<double>(due - start).count();
    state->T_world_body = survey_.T_world_body(state->dive_time_s);
    scene_->Publish(std::move(state));
    wake_->Notify();
  }
}

}  // namespace egoexo::server

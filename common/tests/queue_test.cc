#include <gtest/gtest.h>

#include <thread>

#include "egoexo/common/bounded_queue.h"
#include "egoexo/common/snapshot.h"

namespace egoexo {
namespace {

TEST(BoundedQueue, DropsOldestWhenFull) {
  BoundedQueue<int> q(2);
  q.Push(1);
  q.Push(2);
  q.Push(3);
  EXPECT_EQ(q.dropped(), 1u);
  EXPECT_EQ(*q.TryPop(), 2);
  EXPECT_EQ(*q.TryPop(), 3);
  EXPECT_FALSE(q.TryPop().has_value());
}

TEST(BoundedQueue, CloseWakesWaitersAndRejectsPushes) {
  BoundedQueue<int> q(4);
  std::thread waiter([&] { EXPECT_FALSE(q.Pop(std::chrono::seconds(10)).has_value()); });
  q.Close();
  waiter.join();
  EXPECT_FALSE(q.Push(5));
}

TEST(Snapshot, ReadersKeepTheirVersionWhileWritersPublish) {
  Snapshot<int> snap;
  EXPECT_EQ(snap.Get(), nullptr);
  snap.Publish(std::make_shared<const int>(1));
  const auto held = snap.Get();
  EXPECT_EQ(snap.Publish(std::make_shared<const int>(2)), 2u);
  EXPECT_EQ(*held, 1);
  EXPECT_EQ(*snap.Get(), 2);
}

TEST(Snapshot, WaitNewerReturnsOnPublish) {
  Snapshot<int> snap;
  std::thread writer([&] { snap.Publish(std::make_shared<const int>(7)); });
  const uint64_t v = snap.WaitNewer(0, std::chrono::seconds(10));
  writer.join();
  EXPECT_EQ(v, 1u);
}

}  // namespace
}  // namespace egoexo

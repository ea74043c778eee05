#include "admission.h"

#include <gtest/gtest.h>

namespace egoexo::server {
namespace {

using proto::Role;

AdmissionOptions Small() {
  AdmissionOptions o;
  o.max_clients = 4;
  o.reserved_slots = 2;
  o.max_pending_per_address = 3;
  o.hello_timeout_s = 10;
  return o;
}

TEST(Admission, ObserversLeaveTheReservedSlotsToPilotAndTrainer) {
  Admission a(Small());
  for (uint64_t id = 1; id <= 4; ++id)
    ASSERT_TRUE(a.Connect(id, "10.0.0." + std::to_string(id), 0).accept);
  EXPECT_TRUE(a.Hello(1, Role::kObserver).accept);
  EXPECT_TRUE(a.Hello(2, Role::kObserver).accept);
  const auto third = a.Hello(3, Role::kObserver);
  EXPECT_FALSE(third.accept);
  EXPECT_NE(third.reason.find("observer slots are full"), std::string::npos) << third.reason;
  EXPECT_TRUE(a.Hello(3, Role::kPilot).accept);
  EXPECT_TRUE(a.Hello(4, Role::kTrainer).accept);
  EXPECT_TRUE(a.Hello(1, Role::kObserver).accept);  // a second hello keeps its own slot
  // All four have said hello: a fifth connection is refused, nobody evicted.
  const auto fifth = a.Connect(5, "10.0.0.5", 1);
  EXPECT_FALSE(fifth.accept);
  EXPECT_EQ(fifth.evict, 0u);
  EXPECT_NE(fifth.reason.find("full"), std::string::npos);
  a.Closed(2);
  EXPECT_TRUE(a.Connect(5, "10.0.0.5", 1).accept);
}

TEST(Admission, SilentConnectionsMakeRoomAndTimeOut) {
  Admission a(Small());
  // Four silent sockets from four addresses fill the server ...
  for (uint64_t id = 1; id <= 4; ++id)
    ASSERT_TRUE(a.Connect(id, "10.0.1." + std::to_string(id), id).accept);
  // ... the pilot's connection gets in by closing the oldest silent one.
  const auto pilot = a.Connect(9, "10.0.0.9", 5);
  EXPECT_TRUE(pilot.accept);
  EXPECT_EQ(pilot.evict, 1u);
  a.Closed(1);
  EXPECT_TRUE(a.Hello(9, Role::kPilot).accept);
  // Overdue after 10 s, oldest first; the pilot, having said hello, never.
  EXPECT_TRUE(a.Overdue(12).empty());
  EXPECT_EQ(a.Overdue(13.5), (std::vector<uint64_t>{2, 3}));
}

TEST(Admission, OneAddressHoldsFewConnectionsBeforeHello) {
  Admission a(Small());
  for (uint64_t id = 1; id <= 3; ++id) ASSERT_TRUE(a.Connect(id, "10.0.0.1", 0).accept);
  const auto d = a.Connect(4, "10.0.0.1", 0);
  EXPECT_FALSE(d.accept);
  EXPECT_NE(d.reason.find("10.0.0.1"), std::string::npos);
  EXPECT_TRUE(a.Connect(4, "10.0.0.2", 0).accept);  // another address
  a.Hello(1, Role::kObserver);
  // Once one of them has said hello, the address may open another (the server has room).
  a.Closed(4);
  EXPECT_TRUE(a.Connect(5, "10.0.0.1", 0).accept);
}

TEST(Admission, WrongTokensLockTheAddressOut) {
  Admission a(Small());  // 5 failures within 60 s: 60 s locked out
  for (int i = 0; i < 4; ++i) a.TokenFailed("10.0.0.1", i);
  EXPECT_FALSE(a.LockedOut("10.0.0.1", 4));
  a.TokenFailed("10.0.0.1", 4);
  ASSERT_TRUE(a.LockedOut("10.0.0.1", 5));
  EXPECT_NEAR(*a.LockedOut("10.0.0.1", 5), 59, 1e-9);
  EXPECT_FALSE(a.LockedOut("10.0.0.2", 5));
  EXPECT_FALSE(a.LockedOut("10.0.0.1", 64.5));
  // Failures spread over more than the window do not add up.
  for (int i = 0; i < 10; ++i) a.TokenFailed("10.0.0.3", 100 + 61.0 * i);
  EXPECT_FALSE(a.LockedOut("10.0.0.3", 100 + 61.0 * 9));
}

TEST(TokensEqual, ComparesWholeStrings) {
  EXPECT_TRUE(TokensEqual("0123456789abcdef", "0123456789abcdef"));
  EXPECT_FALSE(TokensEqual("0123456789abcdeX", "0123456789abcdef"));
  EXPECT_FALSE(TokensEqual("0123456789abcde", "0123456789abcdef"));    // a prefix
  EXPECT_FALSE(TokensEqual("0123456789abcdef0", "0123456789abcdef"));  // longer
  EXPECT_FALSE(TokensEqual("", "0123456789abcdef"));
  EXPECT_FALSE(TokensEqual(std::string("0123456789abcdef\0", 17), "0123456789abcdef"));
}

TEST(OriginAllowed, OwnOriginAndTheAllowListOnly) {
  const std::vector<std::string> allowed = {"http://blueos.local"};
  EXPECT_TRUE(OriginAllowed("", "127.0.0.1:8080", allowed));  // not a browser
  EXPECT_TRUE(OriginAllowed("http://127.0.0.1:8080", "127.0.0.1:8080", allowed));
  EXPECT_TRUE(OriginAllowed("https://rov.example:8443", "rov.example:8443", allowed));
  EXPECT_TRUE(OriginAllowed("http://blueos.local", "127.0.0.1:8080", allowed));
  EXPECT_FALSE(OriginAllowed("http://evil.example", "127.0.0.1:8080", allowed));
  EXPECT_FALSE(OriginAllowed("http://127.0.0.1:9999", "127.0.0.1:8080", allowed));  // other port
  EXPECT_FALSE(OriginAllowed("http://127.0.0.1:8080.evil.example", "127.0.0.1:8080", allowed));
  EXPECT_FALSE(OriginAllowed("null", "127.0.0.1:8080", allowed));  // a sandboxed or file page
  EXPECT_FALSE(OriginAllowed("http://blueos.local.evil", "127.0.0.1:8080", allowed));
}

TEST(AdmissionOptions, CheckNamesTheBadValue) {
  AdmissionOptions o;
  o.reserved_slots = 128;
  EXPECT_THROW(o.Check(), InputError);
  o = AdmissionOptions{};
  o.allowed_origins = {"http://x/"};
  EXPECT_THROW(o.Check(), InputError);
  o = AdmissionOptions{};
  o.hello_timeout_s = 0;
  EXPECT_THROW(o.Check(), InputError);
  EXPECT_NO_THROW(AdmissionOptions{}.Check());
}

}  // namespace
}  // namespace egoexo::server

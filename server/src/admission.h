// Who may connect and say hello (issue 22), as bookkeeping the network thread consults: no
// sockets here, so that every rule is unit-tested.
//
// - Connection slots: `max_clients` connections in all, of which `reserved_slots` only pilots and
//   trainers may take (observers are refused at hello once the others are used). A connection
//   that has not said hello holds a slot for at most `hello_timeout_s`, and one remote address
//   may hold at most `max_pending_per_address` such connections. When every slot is taken, the
//   oldest connection still without a hello is closed to make room, so that 128 silent sockets
//   cannot lock the pilot out.
// - Tokens: compared in constant time; `max_token_failures` wrong ones from an address within
//   `failure_window_s` lock that address out of token-carrying hellos for `lockout_s`.
// - Origin: a browser's WebSocket upgrade is accepted only from the server's own origin (the
//   Origin header's host:port equal to the Host header) or one in `allowed_origins` (Cockpit's,
//   say); a client that sends no Origin (not a browser) is not refused for it.
//
// Threading: one thread (the network thread).
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "egoexo/proto/messages.h"

namespace egoexo::server {

struct AdmissionOptions {
  int max_clients = 128;                     // connections in all (--max-clients)
  int reserved_slots = 2;                    // of those, kept for pilot and trainer
  int max_pending_per_address = 64;          // connections without a hello, per remote address
  double hello_timeout_s = 10;               // a connection without a hello is closed after this
  int max_token_failures = 5;                // wrong tokens from one address within the window ...
  double failure_window_s = 60;              // ...
  double lockout_s = 60;                     // ... lock it out of token-carrying hellos this long
  std::vector<std::string> allowed_origins;  // exact Origin values, besides the server's own
  void Check() const;                        // throws InputError
};

// The shortest token a pilot or trainer token given by the user may be (16 characters: the
// server's own are 32 hex digits).
constexpr size_t kMinTokenLength = 16;

// Equal strings, in a time that depends only on their lengths (no early exit on a mismatch).
bool TokensEqual(const std::string& given, const std::string& needed);

// Whether a WebSocket upgrade with headers `origin` (empty: none sent) and `host` may proceed.
bool OriginAllowed(const std::string& origin, const std::string& host,
                   const std::vector<std::string>& allowed);

class Admission {
 public:
  explicit Admission(const AdmissionOptions& options) : options_(options) {}

  struct Decision {
    bool accept = false;
    std::string reason;  // why not (a close reason for the client and the log)
    uint64_t evict = 0;  // a connection without a hello to close first (0: none)
  };
  // A new connection `id` from `address` at steady time `now_s`. When accepted it holds a slot
  // until Closed(id).
  Decision Connect(uint64_t id, const std::string& address, double now_s);
  // Its hello as `role` (the token already checked): refused when an observer would take a
  // reserved slot.
  Decision Hello(uint64_t id, proto::Role role);
  void Closed(uint64_t id);
  // Connections whose hello is overdue at `now_s`, oldest first (they stay counted until Closed).
  std::vector<uint64_t> Overdue(double now_s) const;

  // Tokens: seconds `address` is still locked out for (nullopt: it is not), and a wrong one.
  std::optional<double> LockedOut(const std::string& address, double now_s) const;
  void TokenFailed(const std::string& address, double now_s);

  size_t size() const { return connections_.size(); }

 private:
  struct Connection {
    std::string address;
    double since_s = 0;
    bool hello = false;
    proto::Role role = proto::Role::kObserver;
  };
  struct Failures {
    std::vector<double> times_s;  // within the window
    double locked_until_s = 0;
  };
  AdmissionOptions options_;
  std::map<uint64_t, Connection> connections_;  // ids increase: oldest first
  std::map<std::string, Failures> failures_;
};

}  // namespace egoexo::server

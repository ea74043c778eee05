#include "admission.h"

#include <algorithm>
#include <cstdio>

#include "egoexo/common/error.h"

namespace egoexo::server {

void AdmissionOptions::Check() const {
  if (max_clients < 1 || max_clients > 10000) throw InputError("max clients must be 1-10000");
  if (reserved_slots < 0 || reserved_slots >= max_clients)
    throw InputError("reserved slots must be 0 to max clients - 1");
  if (max_pending_per_address < 1)
    throw InputError("connections per address before hello must be at least 1");
  if (!(hello_timeout_s > 0 && hello_timeout_s <= 600))
    throw InputError("the hello timeout must be within (0, 600] s");
  if (max_token_failures < 1 || !(failure_window_s > 0) || !(lockout_s >= 0))
    throw InputError("token lockout: failures >= 1, window > 0 s, lockout >= 0 s");
  for (const auto& o : allowed_origins)
    if (o.empty() || o.find('\n') != std::string::npos || o.back() == '/')
      throw InputError("--allow-origin '" + o +
                       "' must be an origin such as https://cockpit.local:8080 (no path, no "
                       "trailing slash)");
}

bool TokensEqual(const std::string& given, const std::string& needed) {
  // Every byte of the longer is visited; the lengths' difference is folded in, not returned on.
  const size_t n = std::max(given.size(), needed.size());
  unsigned diff = given.size() == needed.size() ? 0u : 1u;
  for (size_t i = 0; i < n; ++i) {
    const unsigned a = i < given.size() ? static_cast<unsigned char>(given[i]) : 0u;
    const unsigned b = i < needed.size() ? static_cast<unsigned char>(needed[i]) : 0u;
    diff |= a ^ b;
  }
  return diff == 0;
}

bool OriginAllowed(const std::string& origin, const std::string& host,
                   const std::vector<std::string>& allowed) {
  if (origin.empty()) return true;  // not a browser: it could send any Origin it liked anyway
  if (std::find(allowed.begin(), allowed.end(), origin) != allowed.end()) return true;
  // Same origin: scheme://host[:port] whose authority is the Host header's.
  const size_t scheme = origin.find("://");
  if (scheme == std::string::npos || host.empty()) return false;
  return origin.substr(scheme + 3) == host;
}

Admission::Decision Admission::Connect(uint64_t id, const std::string& address, double now_s) {
  Decision d;
  int pending_here = 0;
  uint64_t oldest_pending = 0;
  for (const auto& [other, c] : connections_) {
    if (c.hello) continue;
    if (!oldest_pending) oldest_pending = other;
    pending_here += c.address == address;
  }
  if (pending_here >= options_.max_pending_per_address) {
    d.reason = "too many connections from " + address + " that have not said hello";
    return d;
  }
  if (static_cast<int>(connections_.size()) >= options_.max_clients) {
    if (!oldest_pending) {
      d.reason = "the server is full (" + std::to_string(options_.max_clients) + " clients)";
      return d;
    }
    d.evict = oldest_pending;  // a silent connection makes room for one that may speak
  }
  connections_[id] = {address, now_s, false, proto::Role::kObserver};
  d.accept = true;
  return d;
}

Admission::Decision Admission::Hello(uint64_t id, proto::Role role) {
  Decision d;
  const auto it = connections_.find(id);
  if (it == connections_.end()) {
    d.reason = "unknown connection";
    return d;
  }
  if (role == proto::Role::kObserver && !(it->second.hello && it->second.role == role)) {
    int observers = 0;
    for (const auto& [other, c] : connections_)
      observers += other != id && c.hello && c.role == proto::Role::kObserver;
    if (observers >= options_.max_clients - options_.reserved_slots) {
      d.reason = "observer slots are full (" +
                 std::to_string(options_.max_clients - options_.reserved_slots) + "; the other " +
                 std::to_string(options_.reserved_slots) + " are kept for pilot and trainer)";
      return d;
    }
  }
  it->second.hello = true;
  it->second.role = role;
  d.accept = true;
  return d;
}

void Admission::Closed(uint64_t id) { connections_.erase(id); }

std::vector<uint64_t> Admission::Overdue(double now_s) const {
  std::vector<uint64_t> out;
  for (const auto& [id, c] : connections_)
    if (!c.hello && now_s - c.since_s > options_.hello_timeout_s) out.push_back(id);
  return out;
}

std::optional<double> Admission::LockedOut(const std::string& address, double now_s) const {
  const auto it = failures_.find(address);
  if (it == failures_.end() || it->second.locked_until_s <= now_s) return std::nullopt;
  return it->second.locked_until_s - now_s;
}

void Admission::TokenFailed(const std::string& address, double now_s) {
  Failures& f = failures_[address];
  std::erase_if(f.times_s, [&](double t) { return now_s - t > options_.failure_window_s; });
  f.times_s.push_back(now_s);
  if (static_cast<int>(f.times_s.size()) >= options_.max_token_failures) {
    f.locked_until_s = now_s + options_.lockout_s;
    f.times_s.clear();
  }
  // Bounded memory under a spray of addresses: forget those with nothing left to remember.
  if (failures_.size() > 4096)
    std::erase_if(failures_, [&](const auto& kv) {
      return kv.second.locked_until_s <= now_s && kv.second.times_s.empty();
    });
}

}  // namespace egoexo::server

// Error handling (house style): CHECK for bugs; InputError for bad start-up input, caught in
// main with a message the user can act on; Expected<T> for expected runtime failures (a bad
// client message, an unreadable frame) so that nothing throws across a thread or a socket.
#pragma once

#include <cstdio>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <variant>

#include "egoexo/common/check.h"

namespace egoexo {

// Bad start-up input: a flag, a file, a port. The message names the input and the problem.
class InputError : public std::runtime_error {
 public:
  explicit InputError(const std::string& message) : std::runtime_error(message) {}
};

// The body of a command-line tool's main(): runs `run` (returning the exit status) and turns bad
// start-up input into one line on stderr, "NAME: message", and exit status 2. Main thread.
template <typename Run>
int ToolMain(const char* name, Run&& run) {
  try {
    return run();
  } catch (const InputError& e) {
    std::fprintf(stderr, "%s: %s\n", name, e.what());
    return 2;
  }
}

// A runtime failure as a value. `code` is machine-readable (stable, snake_case), `message` is
// for a person.
struct Error {
  std::string code;
  std::string message;
};

// Minimal std::expected stand-in (C++20): either a T or an Error.
template <typename T>
class Expected {
 public:
  Expected(T value) : v_(std::move(value)) {}  // NOLINT: implicit on purpose, like std::expected
  Expected(Error error) : v_(std::move(error)) {}  // NOLINT

  bool ok() const { return v_.index() == 0; }
  explicit operator bool() const { return ok(); }

  const T& value() const& {
    EGOEXO_CHECK(ok());
    return std::get<0>(v_);
  }
  T& value() & {
    EGOEXO_CHECK(ok());
    return std::get<0>(v_);
  }
  T&& value() && {
    EGOEXO_CHECK(ok());
    return std::get<0>(std::move(v_));
  }
  const T* operator->() const { return &value(); }
  const T& operator*() const { return value(); }

  const Error& error() const {
    EGOEXO_CHECK(!ok());
    return std::get<1>(v_);
  }

 private:
  std::variant<T, Error> v_;
};

}  // namespace egoexo

// The role tokens a hello must carry (issue 7; lengths issue 22; --tokens FILE issue 23).
//
// From `--tokens FILE` when given: a JSON object {"pilot": ..., "trainer": ..., "observer": ...}
// (observer optional), created with fresh pilot and trainer tokens (mode 0600) when it does not
// exist, so that the URLs a pilot and a trainer were given survive restarts. Otherwise from
// EGOEXO_PILOT_TOKEN, EGOEXO_TRAINER_TOKEN and EGOEXO_OBSERVER_TOKEN, else generated at each
// start. Every token is at least kMinTokenLength printable characters without spaces.
//
// Threading: free functions; any thread (start-up only in practice).
#pragma once

#include <string>

#include "egoexo/common/error.h"

namespace egoexo::server {

struct RoleTokens {
  std::string pilot, trainer;
  std::string observer;  // empty: observers need none
  // Where they came from, for the start-up lines: "generated", "environment" or "file".
  std::string pilot_from, trainer_from;
  bool file_created = false;  // --tokens FILE did not exist and was written
};

// A fresh random token: 32 hex digits (128 bits from std::random_device).
std::string RandomToken();

// A token file's contents (unknown keys, short tokens, spaces or control characters are
// errors naming the key). `what` names the file in messages.
Expected<RoleTokens> ParseTokenFile(const std::string& text, const std::string& what);

// The tokens to use (see above). Throws InputError with a message a user can act on: an
// unreadable or malformed file, a short token, --tokens together with the environment's tokens.
RoleTokens ChooseTokens(const std::string& tokens_file);

}  // namespace egoexo::server

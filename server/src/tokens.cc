#include "tokens.h"

#include <sys/stat.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>

#include "admission.h"  // kMinTokenLength
#include "egoexo/common/files.h"

namespace egoexo::server {
namespace {

// Why `token` cannot be one, or empty if it can.
std::string TokenProblem(const std::string& token) {
  if (token.size() < kMinTokenLength) {
    return "is " + std::to_string(token.size()) + " characters long; a token needs at least " +
           std::to_string(kMinTokenLength);
  }
  for (char ch : token) {
    // Tokens travel in URLs and hellos: printable ASCII without spaces, quotes or '&'.
    if (ch <= 0x20 || ch >= 0x7f || ch == '&' || ch == '#' || ch == '"' || ch == '%')
      return "holds a space, a control character or one of & # % \" (URLs carry it)";
  }
  return "";
}

std::string FromEnv(const char* variable) {
  const char* v = std::getenv(variable);
  if (!v || !*v) return "";
  const std::string token(v);
  if (const std::string problem = TokenProblem(token); !problem.empty())
    throw InputError(std::string(variable) + " " + problem + " (or leave it unset)");
  return token;
}

// Writes `text` to `path` readable by its owner only, all or nothing.
void WritePrivateFile(const std::filesystem::path& path, const std::string& text) {
  const mode_t old_mask = umask(077);
  const bool ok = WriteAtomically(path, [&](const std::filesystem::path& tmp) {
    return WriteFileChecked(tmp, text.data(), text.size(), /*sync=*/true);
  });
  umask(old_mask);
  if (!ok) {
    throw InputError("--tokens: cannot write " + path.string() +
                     " (is its folder there and writable?)");
  }
}

}  // namespace

std::string RandomToken() {
  std::random_device random;
  char buf[33];
  std::snprintf(buf, sizeof(buf), "%08x%08x%08x%08x", random(), random(), random(), random());
  return buf;
}

Expected<RoleTokens> ParseTokenFile(const std::string& text, const std::string& what) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    return Error{"bad_tokens", what +
                                   " is not a JSON object like {\"pilot\": \"...\", "
                                   "\"trainer\": \"...\"}"};
  }
  RoleTokens t;
  for (const auto& [key, value] : j.items()) {
    std::string* slot = key == "pilot"      ? &t.pilot
                        : key == "trainer"  ? &t.trainer
                        : key == "observer" ? &t.observer
                                            : nullptr;
    if (!slot) {
      return Error{"bad_tokens", what + ": unknown key '" + key.substr(0, 32) +
                                     "' (known: pilot, trainer, observer)"};
    }
    if (!value.is_string()) return Error{"bad_tokens", what + ": '" + key + "' is not a string"};
    *slot = value.get<std::string>();
    if (const std::string problem = TokenProblem(*slot); !problem.empty())
      return Error{"bad_tokens", what + ": the " + key + " token " + problem};
  }
  for (const auto& [key, token] : {std::pair{"pilot", &t.pilot}, {"trainer", &t.trainer}}) {
    if (token->empty()) return Error{"bad_tokens", what + " has no '" + key + "' token"};
  }
  t.pilot_from = t.trainer_from = "file";
  return t;
}

RoleTokens ChooseTokens(const std::string& tokens_file) {
  if (!tokens_file.empty()) {
    for (const char* variable :
         {"EGOEXO_PILOT_TOKEN", "EGOEXO_TRAINER_TOKEN", "EGOEXO_OBSERVER_TOKEN"}) {
      if (const char* v = std::getenv(variable); v && *v) {
        throw InputError(std::string("--tokens ") + tokens_file + " and " + variable +
                         " are both set: give the tokens one way (unset the variable, or drop "
                         "--tokens)");
      }
    }
    const std::filesystem::path path(tokens_file);
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) {
      RoleTokens t;
      t.pilot = RandomToken();
      t.trainer = RandomToken();
      t.pilot_from = t.trainer_from = "file";
      t.file_created = true;
      WritePrivateFile(path,
                       nlohmann::json{{"pilot", t.pilot}, {"trainer", t.trainer}}.dump(2) + "\n");
      return t;
    }
    const Expected<std::string> text = ReadSmallFile(path, 64 * 1024);
    if (!text.ok() && text.error().code == "unreadable")
      throw InputError("--tokens: cannot read " + tokens_file);
    if (!text.ok())
      throw InputError("--tokens " + tokens_file +
                       " is not a token file (a folder, a device, or over 64 KiB)");
    auto parsed = ParseTokenFile(text.value(), "--tokens " + tokens_file);
    if (!parsed.ok()) throw InputError(parsed.error().message);
    struct stat st {};
    if (stat(tokens_file.c_str(), &st) == 0 && (st.st_mode & 077)) {
      std::fprintf(stderr,
                   "egoexo-server: warning: %s can be read by other users of this machine "
                   "(chmod 600 it)\n",
                   tokens_file.c_str());
    }
    return std::move(parsed).value();
  }
  RoleTokens t;
  t.pilot = FromEnv("EGOEXO_PILOT_TOKEN");
  t.trainer = FromEnv("EGOEXO_TRAINER_TOKEN");
  t.observer = FromEnv("EGOEXO_OBSERVER_TOKEN");
  t.pilot_from = t.pilot.empty() ? "generated" : "environment";
  t.trainer_from = t.trainer.empty() ? "generated" : "environment";
  if (t.pilot.empty()) t.pilot = RandomToken();
  if (t.trainer.empty()) t.trainer = RandomToken();
  return t;
}

}  // namespace egoexo::server

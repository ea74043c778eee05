// A QR code in the terminal (issue 23: "a QR code in the terminal is a plus"): the server
// prints one for the observers' URL, so that students scan it off the trainer's screen instead
// of typing it. The modules come from OpenCV's encoder (objdetect, byte mode, correction level
// M); the terminal lines use half blocks, two module rows per line.
//
// Threading: free functions; any thread.
#pragma once

#include <string>
#include <vector>

namespace egoexo::server {

// The code's modules, row by row (true: dark), without a quiet zone; empty when `text` is empty
// or over 1024 bytes.
std::vector<std::vector<bool>> QrModules(const std::string& text);

// The code as terminal lines with a 4-module quiet zone: light modules are drawn (U+2580,
// U+2584, U+2588) and dark ones left blank, for a terminal with a dark background. Empty when
// `text` cannot be encoded.
std::vector<std::string> TerminalQr(const std::string& text);

// This machine's first IPv4 address that is not a loopback one ("192.168.1.10"), for a URL a
// phone can open; empty when there is none.
std::string FirstLanAddress();

}  // namespace egoexo::server

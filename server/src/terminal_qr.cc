#include "terminal_qr.h"

#include <arpa/inet.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <netinet/in.h>

#include <opencv2/core.hpp>
#include <opencv2/objdetect.hpp>

namespace egoexo::server {

constexpr size_t kMaxQrBytes = 1024;

std::vector<std::vector<bool>> QrModules(const std::string& text) {
  // Debian's OpenCV 4.6 encoder crashes on texts beyond what a code holds (2331 bytes at level
  // M): refused here, well below that. A URL is about 100.
  if (text.empty() || text.size() > kMaxQrBytes) return {};
  cv::QRCodeEncoder::Params params;
  params.correction_level = cv::QRCodeEncoder::CORRECT_LEVEL_M;  // a screen photographed askew
  params.mode = cv::QRCodeEncoder::MODE_BYTE;
  cv::Mat code;
  try {
    cv::QRCodeEncoder::create(params)->encode(text, code);
  } catch (const cv::Exception&) {
    return {};  // longer than the largest version holds
  }
  if (code.empty() || code.type() != CV_8UC1) return {};
  // OpenCV's image has one pixel per module and a quiet zone of its own: cropped to the code.
  int top = code.rows, left = code.cols, bottom = -1, right = -1;
  for (int r = 0; r < code.rows; ++r) {
    for (int c = 0; c < code.cols; ++c) {
      if (code.at<uint8_t>(r, c) >= 128) continue;
      top = std::min(top, r);
      bottom = std::max(bottom, r);
      left = std::min(left, c);
      right = std::max(right, c);
    }
  }
  if (bottom < 0) return {};
  std::vector<std::vector<bool>> modules;
  for (int r = top; r <= bottom; ++r) {
    modules.emplace_back();
    for (int c = left; c <= right; ++c) modules.back().push_back(code.at<uint8_t>(r, c) < 128);
  }
  return modules;
}

std::vector<std::string> TerminalQr(const std::string& text) {
  const std::vector<std::vector<bool>> modules = QrModules(text);
  if (modules.empty()) return {};
  constexpr int kQuiet = 4;  // modules of light margin on every side (the standard's)
  const int n = static_cast<int>(modules.size());
  const auto light = [&](int r, int c) {
    r -= kQuiet;
    c -= kQuiet;
    return r < 0 || c < 0 || r >= n || c >= n || !modules[r][c];
  };
  std::vector<std::string> lines;
  for (int r = 0; r < n + 2 * kQuiet; r += 2) {
    std::string line;
    for (int c = 0; c < n + 2 * kQuiet; ++c) {
      const bool upper = light(r, c), lower = r + 1 < n + 2 * kQuiet ? light(r + 1, c) : false;
      line += upper && lower ? "\u2588" : upper ? "\u2580" : lower ? "\u2584" : " ";
    }
    lines.push_back(std::move(line));
  }
  return lines;
}

std::string FirstLanAddress() {
  ifaddrs* list = nullptr;
  if (getifaddrs(&list) != 0) return "";
  std::string address;
  for (const ifaddrs* a = list; a && address.empty(); a = a->ifa_next) {
    if (!a->ifa_addr || a->ifa_addr->sa_family != AF_INET || (a->ifa_flags & IFF_LOOPBACK) ||
        !(a->ifa_flags & IFF_UP))
      continue;
    char text[INET_ADDRSTRLEN] = {};
    const auto* in = reinterpret_cast<const sockaddr_in*>(a->ifa_addr);
    if (inet_ntop(AF_INET, &in->sin_addr, text, sizeof(text))) address = text;
  }
  freeifaddrs(list);
  return address;
}

}  // namespace egoexo::server

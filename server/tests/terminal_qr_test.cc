// The terminal's QR code is a real one: drawn back into an image from the printed characters
// and read by ZBar's zbarimg (Debian's zbar-tools, installed by scripts/install-deps.sh --test;
// Debian's OpenCV decodes no QR codes: it is built without quirc), it gives the URL it was made
// from.
#include "terminal_qr.h"

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace egoexo::server {
namespace {

// The printed lines back to modules (light: 255), as a phone's camera would see them, scaled up.
cv::Mat ImageOf(const std::vector<std::string>& lines) {
  std::vector<std::vector<bool>> rows;  // true: light
  for (const std::string& line : lines) {
    std::vector<bool> upper, lower;
    for (size_t i = 0; i < line.size();) {
      const std::string ch = line.substr(i, line[i] == ' ' ? 1 : 3);
      i += ch.size();
      upper.push_back(ch == "\u2588" || ch == "\u2580");
      lower.push_back(ch == "\u2588" || ch == "\u2584");
    }
    rows.push_back(upper);
    rows.push_back(lower);
  }
  cv::Mat image(static_cast<int>(rows.size()), static_cast<int>(rows[0].size()), CV_8UC1);
  for (int r = 0; r < image.rows; ++r)
    for (int c = 0; c < image.cols; ++c) image.at<uint8_t>(r, c) = rows[r][c] ? 255 : 0;
  cv::Mat big;
  cv::resize(image, big, {}, 8, 8, cv::INTER_NEAREST);
  return big;
}

TEST(TerminalQr, ThePrintedCodeDecodesToTheUrl) {
  const std::string url =
      "http://192.168.1.10:8080/?role=trainer&token=0123456789abcdef0123456789abcdef";
  const auto lines = TerminalQr(url);
  ASSERT_FALSE(lines.empty());
  const auto modules = QrModules(url);
  EXPECT_EQ(modules.size(), modules[0].size());           // square
  EXPECT_EQ((modules.size() - 17) % 4, 0u);               // a QR version's side: 17 + 4 v
  EXPECT_EQ(lines.size(), (modules.size() + 8 + 1) / 2);  // two rows a line, with the margin
  const auto png = std::filesystem::temp_directory_path() / "egoexo_terminal_qr.png";
  ASSERT_TRUE(cv::imwrite(png.string(), ImageOf(lines)));
  // Its stderr apart: it may complain about D-Bus, which has nothing to do with the code.
  const auto log = std::filesystem::temp_directory_path() / "egoexo_terminal_qr.log";
  FILE* zbar = popen(("zbarimg --raw -q " + png.string() + " 2>" + log.string()).c_str(), "r");
  ASSERT_NE(zbar, nullptr);
  std::string decoded;
  char buffer[512];
  while (std::fgets(buffer, sizeof(buffer), zbar)) decoded += buffer;
  const int status = pclose(zbar);
  std::ifstream errors(log);
  const std::string said((std::istreambuf_iterator<char>(errors)),
                         std::istreambuf_iterator<char>());
  ASSERT_EQ(status, 0) << "zbarimg (Debian's zbar-tools: scripts/install-deps.sh --test) said: "
                       << decoded << said;
  EXPECT_EQ(decoded, url + "\n");
}

TEST(TerminalQr, TooLongOrEmptyTextGivesNone) {
  EXPECT_TRUE(TerminalQr(std::string(4000, 'x')).empty());  // OpenCV's encoder would crash
  EXPECT_TRUE(TerminalQr(std::string(1025, 'x')).empty());
  EXPECT_TRUE(TerminalQr("").empty());
  EXPECT_FALSE(TerminalQr(std::string(1024, 'x')).empty());
}

}  // namespace
}  // namespace egoexo::server

#include "egoexo/common/progress.h"

#include <cstdio>

namespace egoexo {

void PrintProgress(long done, long total, double elapsed_s, const std::string& extra) {
  const double fps = elapsed_s > 0 ? done / elapsed_s : 0;
  if (total > 0) {
    const int width = 30;
    const int filled = static_cast<int>(done * width / total);
    const double eta = fps > 0 ? (total - done) / fps : 0;
    std::fprintf(stderr, "\r[%.*s%*s] %ld/%ld frames, %.1f fps, %.0f s left %s ", filled,
                 "##############################", width - filled, "", done, total, fps, eta,
                 extra.c_str());
    if (done == total) std::fputc('\n', stderr);
  } else {
    std::fprintf(stderr, "\r%ld frames, %.1f fps %s ", done, fps, extra.c_str());
  }
  std::fflush(stderr);
}

}  // namespace egoexo

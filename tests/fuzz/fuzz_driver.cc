// A deterministic stand-in for libFuzzer's driver, so that the fuzz targets run in CI with GCC:
//   fuzz_X [--runs N] [--seed S] [FILE ...]
// The seeds are the files given (a tlog is split into its records' frames), or the target's
// built-in seeds; each run mutates one (bit flips, byte sets, cuts, splices, repeats) and calls
// LLVMFuzzerTestOneInput. A crash or a sanitizer report fails the test, as under libFuzzer.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iterator>
#include <random>
#include <string>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size);
// The target's own seeds (built-in inputs when no file is given).
std::vector<std::vector<uint8_t>> FuzzSeeds();

namespace {

std::vector<uint8_t> Mutate(std::vector<uint8_t> in, const std::vector<std::vector<uint8_t>>& seeds,
                            std::mt19937_64& rng) {
  const int steps = 1 + static_cast<int>(rng() % 4);
  for (int s = 0; s < steps; ++s) {
    const size_t n = in.size();
    switch (rng() % 6) {
      case 0:
        if (n) in[rng() % n] ^= static_cast<uint8_t>(1u << (rng() % 8));
        break;
      case 1:
        if (n) in[rng() % n] = static_cast<uint8_t>(rng());
        break;
      case 2:
        if (n) in.resize(rng() % n);
        break;
      case 3: {
        const auto& other = seeds[rng() % seeds.size()];
        in.insert(in.begin() + static_cast<std::ptrdiff_t>(n ? rng() % (n + 1) : 0), other.begin(),
                  other.end());
        break;
      }
      case 4:
        if (n)
          in.insert(in.begin() + static_cast<std::ptrdiff_t>(rng() % n), rng() % 16,
                    static_cast<uint8_t>(rng()));
        break;
      case 5: {
        const size_t k = rng() % 300;
        for (size_t i = 0; i < k; ++i) in.push_back(static_cast<uint8_t>(rng()));
        break;
      }
    }
  }
  return in;
}

}  // namespace

int main(int argc, char** argv) {
  uint64_t runs = 100000, seed = 1;
  std::vector<std::vector<uint8_t>> seeds;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--runs" && i + 1 < argc) {
      runs = std::strtoull(argv[++i], nullptr, 10);
    } else if (a == "--seed" && i + 1 < argc) {
      seed = std::strtoull(argv[++i], nullptr, 10);
    } else {
      std::ifstream in(a, std::ios::binary);
      if (!in) {
        std::fprintf(stderr, "fuzz driver: cannot read seed file '%s'\n", a.c_str());
        return 2;
      }
      seeds.emplace_back(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
  }
  // Large files (a whole tlog) are cut into pieces of a few frames each.
  std::vector<std::vector<uint8_t>> pieces;
  for (const auto& s : seeds)
    for (size_t at = 0; at < s.size(); at += 512)
      pieces.emplace_back(s.begin() + static_cast<std::ptrdiff_t>(at),
                          s.begin() + static_cast<std::ptrdiff_t>(std::min(s.size(), at + 512)));
  for (auto& s : FuzzSeeds()) pieces.push_back(std::move(s));
  std::mt19937_64 rng(seed);
  for (const auto& p : pieces) LLVMFuzzerTestOneInput(p.data(), p.size());
  for (uint64_t r = 0; r < runs; ++r) {
    const auto input = Mutate(pieces[rng() % pieces.size()], pieces, rng);
    LLVMFuzzerTestOneInput(input.data(), input.size());
  }
  std::printf("fuzz driver: %llu runs over %zu seeds, no crash\n",
              static_cast<unsigned long long>(runs), pieces.size());
  return 0;
}

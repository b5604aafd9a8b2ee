#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <vector>

#include "bench.h"

namespace cmdash_bench {

std::vector<Case>& registry() {
  static std::vector<Case> cases;
  return cases;
}

std::vector<unsigned char> synthetic_frame(int width, int height) {
  std::vector<unsigned char> f(static_cast<size_t>(width) * height * 3);
  for (int v = 0; v < height; ++v)
    for (int u = 0; u < width; ++u) {
      unsigned char* p = &f[(static_cast<size_t>(v) * width + u) * 3];
      const bool white = (u + 2 * v) % 40 < 3;
      const bool orange = (u - 150) * (u - 150) + (v - 110) * (v - 110) < 64;
      p[0] = white ? 220 : orange ? 150 : 90;
      p[1] = white ? 128 : orange ? 90 : 110;
      p[2] = white ? 128 : orange ? 200 : 110;
    }
  return f;
}

}  // namespace cmdash_bench

// Usage: cmdash_core_bench [filter]. Prints one line per case: name, median items/s over 5 repeats.
int main(int argc, char** argv) {
  using clock = std::chrono::steady_clock;
  const char* filter = argc > 1 ? argv[1] : nullptr;
  unsigned sink = 0;
  for (auto& c : cmdash_bench::registry()) {
    if (filter && c.name.find(filter) == std::string::npos) continue;
    std::vector<double> rates;
    sink += c.run();
    for (int rep = 0; rep < 5; ++rep) {
      long items = 0;
      const auto t0 = clock::now();
      double dt = 0;
      do {
        sink += c.run();
        items += c.batch;
        dt = std::chrono::duration<double>(clock::now() - t0).count();
      } while (dt < 0.2);
      rates.push_back(static_cast<double>(items) / dt);
    }
    std::sort(rates.begin(), rates.end());
    std::printf("%-40s %14.0f items/s\n", c.name.c_str(), rates[2]);
  }
  std::fprintf(stderr, "(checksum %u)\n", sink);
  return 0;
}

// The core's own benchmark: each stage's bench_*.cc registers cases; bench_main runs them all.
#pragma once
#include <functional>
#include <string>
#include <vector>

namespace cmdash_bench {

// A case does `batch` items of work per call and returns a checksum so the work is not elided.
struct Case {
  std::string name;
  int batch;
  std::function<unsigned(void)> run;
};

std::vector<Case>& registry();

struct Register {
  Register(std::string name, int batch, std::function<unsigned(void)> run) {
    registry().push_back(Case{std::move(name), batch, std::move(run)});
  }
};

// A deterministic synthetic YUV frame (a green field with white stripes and an orange blob).
std::vector<unsigned char> synthetic_frame(int width, int height);

}  // namespace cmdash_bench

// Segmentation throughput: classification (with and without the fused correction), runs and
// regions of a 208 x 160 frame, and the runs + regions stage alone from a class map.
#include <cmath>
#include <vector>

#include "bench.h"
#include "cmdash/colortable.h"
#include "cmdash/correction.h"
#include "cmdash/segmentation.h"

namespace {

constexpr int kW = 208, kH = 160;

// A table for the bench frame's colours: green carpet, white lines, orange ball, else none.
cmdash::ColorTable bench_table() {
  std::vector<std::uint8_t> cells(32 * 64 * 64, 0);
  for (int y = 0; y < 32; ++y)
    for (int u = 0; u < 64; ++u)
      for (int v = 0; v < 64; ++v) {
        const int Y = y * 8 + 4, U = u * 4 + 2, V = v * 4 + 2;
        std::uint8_t c = 0;
        if (Y > 180 && std::abs(U - 128) < 20 && std::abs(V - 128) < 20) c = 2;
        else if (Y > 60 && Y < 130 && U < 125 && V < 125) c = 1;
        else if (U < 110 && V > 170) c = 3;
        cells[(static_cast<std::size_t>(y) * 64 + u) * 64 + v] = c;
      }
  cmdash::ColorTable t;
  t.set(cells.data(), 32, 64, 64);
  return t;
}

// A mild vignette: the tables' shape matters for speed, not their values.
cmdash::ColorCorrection bench_correction() {
  cmdash::ColorCorrection c;
  c.width = kW;
  c.height = kH;
  c.radius.resize(static_cast<std::size_t>(kW) * kH);
  int rmax = 0;
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      const int r = static_cast<int>(std::floor(std::hypot(u - (kW - 1) / 2.0, v - (kH - 1) / 2.0) + 0.5));
      c.radius[static_cast<std::size_t>(v) * kW + u] = static_cast<std::uint8_t>(r);
      rmax = r > rmax ? r : rmax;
    }
  c.nradius = rmax + 1;
  for (int ch = 0; ch < 3; ++ch) {
    c.lut[ch].resize(static_cast<std::size_t>(c.nradius) * 256);
    for (int r = 0; r < c.nradius; ++r)
      for (int p = 0; p < 256; ++p) {
        const int q = p + (ch == 0 ? r / 12 : 0);
        c.lut[ch][static_cast<std::size_t>(r) * 256 + p] = static_cast<std::uint8_t>(q > 255 ? 255 : q);
      }
  }
  return c;
}

struct Fixture {
  std::vector<unsigned char> frame = cmdash_bench::synthetic_frame(kW, kH);
  cmdash::ColorTable table = bench_table();
  cmdash::ColorCorrection corr = bench_correction();
  cmdash::Segmenter seg{[] {
    cmdash::SegmenterParams p;
    p.width = kW;
    p.height = kH;
    return p;
  }()};
  std::vector<std::uint8_t> map;
  Fixture() {
    seg.process(cmdash::make_view(frame.data(), kW, kH, 3), table, &corr);
    const auto m = seg.class_map();
    map.assign(m.data, m.data + static_cast<std::size_t>(kW) * kH);
  }
};

Fixture& fixture() {
  static Fixture f;
  return f;
}

const cmdash_bench::Register corrected("segment 208x160 corr+class+runs+regions", 1, [] {
  auto& f = fixture();
  f.seg.process(cmdash::make_view(f.frame.data(), kW, kH, 3), f.table, &f.corr);
  return static_cast<unsigned>(f.seg.num_regions());
});

const cmdash_bench::Register plain("segment 208x160 class+runs+regions", 1, [] {
  auto& f = fixture();
  f.seg.process(cmdash::make_view(f.frame.data(), kW, kH, 3), f.table, nullptr);
  return static_cast<unsigned>(f.seg.num_regions());
});

const cmdash_bench::Register from_map("segment 208x160 runs+regions from class map", 1, [] {
  auto& f = fixture();
  f.seg.process_class_map(cmdash::make_view(f.map.data(), kW, kH, 1));
  return static_cast<unsigned>(f.seg.num_regions());
});

}  // namespace

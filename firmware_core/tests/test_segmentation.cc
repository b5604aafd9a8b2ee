#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <new>
#include <random>
#include <vector>

#include "cmdash/colortable.h"
#include "cmdash/correction.h"
#include "cmdash/segmentation.h"

// Counts heap allocations so a test can show that process() makes none. (GCC flags free() in a
// replaced operator delete as mismatched with new; here new is malloc, so that is the pair.)
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
#endif
namespace {
std::atomic<long> g_allocations{0};
}
void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n == 0 ? 1 : n)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace {

using cmdash::Region;
using cmdash::SegmenterParams;
using cmdash::Segmenter;
using cmdash::SegStatus;

std::vector<std::uint8_t> random_cells(int ny, int nu, int nv, int nclasses, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<std::uint8_t> c(static_cast<std::size_t>(ny) * nu * nv);
  for (auto& x : c) x = static_cast<std::uint8_t>(rng() % static_cast<unsigned>(nclasses));
  return c;
}

std::vector<std::uint8_t> random_frame(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  std::vector<std::uint8_t> f(static_cast<std::size_t>(w) * h * 3);
  for (auto& x : f) x = static_cast<std::uint8_t>(rng());
  return f;
}

// A blocky random class map: cells of random size so regions of every shape appear.
std::vector<std::uint8_t> random_map(int w, int h, int nclasses, double p_change, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uni(0, 1);
  std::vector<std::uint8_t> m(static_cast<std::size_t>(w) * h);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      std::uint8_t c;
      if (uni(rng) < p_change || (u == 0 && v == 0))
        c = static_cast<std::uint8_t>(rng() % static_cast<unsigned>(nclasses));
      else if (v > 0 && uni(rng) < 0.5)
        c = m[static_cast<std::size_t>(v - 1) * w + u];
      else
        c = u > 0 ? m[static_cast<std::size_t>(v) * w + u - 1] : m[static_cast<std::size_t>(v - 1) * w];
      m[static_cast<std::size_t>(v) * w + u] = c;
    }
  return m;
}

struct Component {
  int cls, area, x0, y0, x1, y1;
  double cx, cy;
  bool operator<(const Component& o) const {
    return std::tie(cls, y0, x0, area, x1, y1) < std::tie(o.cls, o.y0, o.x0, o.area, o.x1, o.y1);
  }
};

// Independent oracle: 4-connected flood fill of every pixel of class > 0.
std::vector<Component> flood_fill(const std::vector<std::uint8_t>& m, int w, int h) {
  std::vector<int> seen(m.size(), 0);
  std::vector<Component> out;
  std::vector<int> stack;
  for (int start = 0; start < w * h; ++start) {
    if (seen[start] || m[start] == 0) continue;
    Component c{m[start], 0, w, h, -1, -1, 0, 0};
    stack.assign(1, start);
    seen[start] = 1;
    while (!stack.empty()) {
      const int p = stack.back();
      stack.pop_back();
      const int u = p % w, v = p / w;
      ++c.area;
      c.cx += u;
      c.cy += v;
      c.x0 = std::min(c.x0, u);
      c.x1 = std::max(c.x1, u);
      c.y0 = std::min(c.y0, v);
      c.y1 = std::max(c.y1, v);
      const int nb[4][2] = {{u - 1, v}, {u + 1, v}, {u, v - 1}, {u, v + 1}};
      for (const auto& q : nb) {
        if (q[0] < 0 || q[1] < 0 || q[0] >= w || q[1] >= h) continue;
        const int k = q[1] * w + q[0];
        if (!seen[k] && m[k] == m[start]) {
          seen[k] = 1;
          stack.push_back(k);
        }
      }
    }
    c.cx /= c.area;
    c.cy /= c.area;
    out.push_back(c);
  }
  std::sort(out.begin(), out.end());
  return out;
}

std::vector<Component> segmenter_components(const Segmenter& s) {
  std::vector<Component> out;
  for (int k = 0; k < s.num_regions(); ++k) {
    const Region& g = s.region(k);
    out.push_back({g.cls, g.area, g.x0, g.y0, g.x1, g.y1, g.cx, g.cy});
  }
  std::sort(out.begin(), out.end());
  return out;
}

SegmenterParams params(int w, int h, int max_runs = 0, int max_regions = 0) {
  SegmenterParams p;
  p.width = w;
  p.height = h;
  p.max_runs = max_runs;
  p.max_regions = max_regions;
  return p;
}

void expect_same_components(const std::vector<Component>& a, const std::vector<Component>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].cls, b[i].cls);
    EXPECT_EQ(a[i].area, b[i].area);
    EXPECT_EQ(a[i].x0, b[i].x0);
    EXPECT_EQ(a[i].y0, b[i].y0);
    EXPECT_EQ(a[i].x1, b[i].x1);
    EXPECT_EQ(a[i].y1, b[i].y1);
    EXPECT_NEAR(a[i].cx, b[i].cx, 1e-3);
    EXPECT_NEAR(a[i].cy, b[i].cy, 1e-3);
  }
}

TEST(Segmentation, ClassMapEqualsTableLookup) {
  const int w = 208, h = 160;
  const int dims[][3] = {{16, 64, 64}, {32, 64, 64}, {64, 64, 64}, {8, 16, 4}, {32, 32, 32}, {256, 1, 2}};
  for (const auto& d : dims) {
    const auto cells = random_cells(d[0], d[1], d[2], 7, 11);
    cmdash::ColorTable t;
    ASSERT_EQ(t.set(cells.data(), d[0], d[1], d[2]), cmdash::TableStatus::Ok);
    const auto f = random_frame(w, h, 5);
    Segmenter s(params(w, h, w * h, w * h));
    ASSERT_EQ(s.process(cmdash::make_view(f.data(), w, h, 3), t), SegStatus::Ok);
    const auto map = s.class_map();
    for (int i = 0; i < w * h; ++i) {
      const std::uint8_t* p = &f[static_cast<std::size_t>(i) * 3];
      ASSERT_EQ(map.data[i], t.classify(p[0], p[1], p[2])) << "pixel " << i << " table " << d[0] << "x" << d[1];
    }
  }
}

cmdash::ColorCorrection make_correction(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  cmdash::ColorCorrection c;
  c.width = w;
  c.height = h;
  c.nradius = 1 + static_cast<int>(std::floor(std::hypot((w - 1) / 2.0, (h - 1) / 2.0) + 0.5));
  c.radius.resize(static_cast<std::size_t>(w) * h);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u)
      c.radius[static_cast<std::size_t>(v) * w + u] =
          static_cast<std::uint8_t>(std::floor(std::hypot(u - (w - 1) / 2.0, v - (h - 1) / 2.0) + 0.5));
  for (auto& lut : c.lut) {
    lut.resize(static_cast<std::size_t>(c.nradius) * 256);
    for (auto& x : lut) x = static_cast<std::uint8_t>(rng());
  }
  return c;
}

TEST(Segmentation, FusedCorrectionEqualsCorrectThenLookup) {
  const int w = 208, h = 160;
  const auto cells = random_cells(32, 64, 64, 9, 3);
  cmdash::ColorTable t;
  ASSERT_EQ(t.set(cells.data(), 32, 64, 64), cmdash::TableStatus::Ok);
  const auto corr = make_correction(w, h, 9);
  const auto f = random_frame(w, h, 8);
  Segmenter s(params(w, h));
  ASSERT_EQ(s.process(cmdash::make_view(f.data(), w, h, 3), t, &corr), SegStatus::Ok);
  for (int i = 0; i < w * h; ++i) {
    const std::size_t base = static_cast<std::size_t>(corr.radius[static_cast<std::size_t>(i)]) * 256;
    const std::uint8_t* p = &f[static_cast<std::size_t>(i) * 3];
    const std::uint8_t want = t.classify(corr.lut[0][base + p[0]], corr.lut[1][base + p[1]], corr.lut[2][base + p[2]]);
    ASSERT_EQ(s.class_map().data[i], want) << "pixel " << i;
  }
}

TEST(Segmentation, RegionsEqualFloodFillOnRandomMaps) {
  const int sizes[][2] = {{208, 160}, {1, 1}, {1, 37}, {37, 1}, {9, 13}, {64, 3}};
  unsigned seed = 1;
  for (const auto& sz : sizes)
    for (double p : {0.02, 0.2, 0.7})
      for (int ncls : {2, 4, 9}) {
        const int w = sz[0], h = sz[1];
        const auto m = random_map(w, h, ncls, p, seed++);
        Segmenter s(params(w, h, w * h, w * h));
        ASSERT_EQ(s.process_class_map(cmdash::make_view(m.data(), w, h, 1)), SegStatus::Ok);
        EXPECT_FALSE(s.overflow());
        expect_same_components(segmenter_components(s), flood_fill(m, w, h));
        // The runs cover every pixel exactly once, in raster order, each with its region's class.
        std::vector<std::uint8_t> back(m.size(), 255);
        for (int k = 0; k < s.num_runs(); ++k) {
          const auto& r = s.runs()[k];
          for (int x = r.x0; x <= r.x1; ++x) back[static_cast<std::size_t>(r.y) * w + x] = r.cls;
          if (r.cls != 0) {
            ASSERT_GE(r.region, 0);
            EXPECT_EQ(s.region(r.region).cls, r.cls);
          } else {
            EXPECT_EQ(r.region, -1);
          }
        }
        EXPECT_EQ(back, m);
      }
}

TEST(Segmentation, ClassListsSortedAndFilteredByMinimumArea) {
  const int w = 120, h = 90;
  const auto m = random_map(w, h, 5, 0.05, 77);
  SegmenterParams p = params(w, h, w * h, w * h);
  p.min_area[2] = 10;
  Segmenter s(p);
  ASSERT_EQ(s.process_class_map(cmdash::make_view(m.data(), w, h, 1)), SegStatus::Ok);
  for (int c = 0; c < 5; ++c) {
    int n = 0, last_area = 1 << 30, expected = 0;
    for (int k = 0; k < s.num_regions(); ++k)
      if (s.region(k).cls == c && s.region(k).area >= p.min_area[static_cast<std::size_t>(c)]) ++expected;
    for (int k = s.class_head(c); k >= 0; k = s.region(k).next) {
      EXPECT_EQ(s.region(k).cls, c);
      EXPECT_LE(s.region(k).area, last_area);
      EXPECT_GE(s.region(k).area, p.min_area[static_cast<std::size_t>(c)]);
      last_area = s.region(k).area;
      ++n;
    }
    EXPECT_EQ(n, expected) << "class " << c;
    EXPECT_EQ(s.class_count(c), expected);
  }
  EXPECT_EQ(s.class_head(0), -1);  // class 0 has no regions by default
}

TEST(Segmentation, OverflowIsReportedNeverACrash) {
  const int w = 208, h = 160;
  std::vector<std::uint8_t> checker(static_cast<std::size_t>(w) * h);
  for (int i = 0; i < w * h; ++i) checker[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(1 + ((i % w + i / w) % 2));
  Segmenter few_runs(params(w, h, 100, 50));
  ASSERT_EQ(few_runs.process_class_map(cmdash::make_view(checker.data(), w, h, 1)), SegStatus::Ok);
  EXPECT_TRUE(few_runs.overflow());
  EXPECT_EQ(few_runs.num_runs(), 100);
  EXPECT_EQ(few_runs.runs_dropped(), w * h - 100);
  EXPECT_EQ(few_runs.num_regions(), 50);
  EXPECT_EQ(few_runs.regions_dropped(), 50);
  Segmenter few_regions(params(w, h, w * h, 10));
  ASSERT_EQ(few_regions.process_class_map(cmdash::make_view(checker.data(), w, h, 1)), SegStatus::Ok);
  EXPECT_TRUE(few_regions.overflow());
  EXPECT_EQ(few_regions.runs_dropped(), 0);
  EXPECT_EQ(few_regions.num_regions(), 10);
  EXPECT_EQ(few_regions.regions_dropped(), w * h - 10);
  // The same segmenter then handles a plain frame without overflow.
  std::vector<std::uint8_t> plain(static_cast<std::size_t>(w) * h, 3);
  ASSERT_EQ(few_regions.process_class_map(cmdash::make_view(plain.data(), w, h, 1)), SegStatus::Ok);
  EXPECT_FALSE(few_regions.overflow());
  ASSERT_EQ(few_regions.num_regions(), 1);
  EXPECT_EQ(few_regions.region(0).area, w * h);
}

TEST(Segmentation, BadInputsGiveAStatus) {
  const int w = 32, h = 24;
  Segmenter s(params(w, h));
  cmdash::ColorTable empty;
  const auto f = random_frame(w, h, 1);
  EXPECT_EQ(s.process(cmdash::make_view(f.data(), w, h, 3), empty), SegStatus::NoTable);
  const auto cells = random_cells(16, 64, 64, 3, 2);
  cmdash::ColorTable t;
  ASSERT_EQ(t.set(cells.data(), 16, 64, 64), cmdash::TableStatus::Ok);
  EXPECT_EQ(s.process(cmdash::make_view(f.data(), w - 1, h, 3), t), SegStatus::BadFrame);
  EXPECT_EQ(s.process(cmdash::make_view(f.data(), w, h, 1), t), SegStatus::BadFrame);
  EXPECT_EQ(s.process(cmdash::ImageView{}, t), SegStatus::BadFrame);
  EXPECT_EQ(s.num_runs(), 0);
  EXPECT_EQ(s.num_regions(), 0);
  auto corr = make_correction(w + 2, h, 1);
  EXPECT_EQ(s.process(cmdash::make_view(f.data(), w, h, 3), t, &corr), SegStatus::CorrectionMismatch);
  auto short_lut = make_correction(w, h, 1);
  short_lut.lut[2].resize(10);
  EXPECT_EQ(s.process(cmdash::make_view(f.data(), w, h, 3), t, &short_lut), SegStatus::CorrectionMismatch);
  cmdash::ColorCorrection not_loaded;  // an unloaded correction is simply not applied
  EXPECT_EQ(s.process(cmdash::make_view(f.data(), w, h, 3), t, &not_loaded), SegStatus::Ok);
  EXPECT_STRNE(cmdash::seg_status_name(SegStatus::BadFrame), "ok");
}

TEST(Segmentation, RadiusEntriesBeyondTheTablesAreRefused) {
  const int w = 16, h = 8;
  auto corr = make_correction(w, h, 4);
  for (auto& r : corr.radius) r = 250;  // beyond nradius
  const auto cells = random_cells(16, 64, 64, 3, 2);
  cmdash::ColorTable t;
  ASSERT_EQ(t.set(cells.data(), 16, 64, 64), cmdash::TableStatus::Ok);
  const auto f = random_frame(w, h, 3);
  Segmenter s(params(w, h));
  EXPECT_EQ(s.process(cmdash::make_view(f.data(), w, h, 3), t, &corr), SegStatus::CorrectionMismatch);
  EXPECT_EQ(s.num_runs(), 0);
}

TEST(Segmentation, DensityMergingJoinsNearbyFragments) {
  const int w = 60, h = 40;
  std::vector<std::uint8_t> m(static_cast<std::size_t>(w) * h, 0);
  auto fill = [&](int x0, int y0, int x1, int y1, std::uint8_t c) {
    for (int v = y0; v <= y1; ++v)
      for (int u = x0; u <= x1; ++u) m[static_cast<std::size_t>(v) * w + u] = c;
  };
  fill(10, 10, 19, 19, 1);  // two halves of one blob split by a 1-pixel gap
  fill(21, 10, 30, 19, 1);
  fill(50, 30, 52, 32, 1);  // far away: must stay separate
  SegmenterParams p = params(w, h);
  p.merge_density[1] = 0.75f;
  Segmenter s(p);
  ASSERT_EQ(s.process_class_map(cmdash::make_view(m.data(), w, h, 1)), SegStatus::Ok);
  ASSERT_EQ(s.class_count(1), 2);
  const Region& big = s.region(s.class_head(1));
  EXPECT_EQ(big.area, 200);
  EXPECT_EQ(big.x0, 10);
  EXPECT_EQ(big.x1, 30);
  EXPECT_NEAR(big.cx, 20.0, 1e-4);
  EXPECT_NEAR(big.cy, 14.5, 1e-4);
  const Region& small = s.region(big.next);
  EXPECT_EQ(small.area, 9);
  int merged = 0;
  for (int k = 0; k < s.num_regions(); ++k) merged += s.region(k).merged_into >= 0;
  EXPECT_EQ(merged, 1);
  // Without merging the halves stay apart.
  Segmenter plain(params(w, h));
  ASSERT_EQ(plain.process_class_map(cmdash::make_view(m.data(), w, h, 1)), SegStatus::Ok);
  EXPECT_EQ(plain.class_count(1), 3);
}

TEST(Segmentation, ProcessAllocatesNothing) {
  const int w = 208, h = 160;
  const auto cells = random_cells(16, 64, 64, 4, 1);
  cmdash::ColorTable t;
  ASSERT_EQ(t.set(cells.data(), 16, 64, 64), cmdash::TableStatus::Ok);
  const auto corr = make_correction(w, h, 2);
  const auto f = random_frame(w, h, 2);
  const auto m = random_map(w, h, 6, 0.1, 3);
  SegmenterParams p = params(w, h);
  p.merge_density[2] = 0.5f;
  Segmenter s(p);
  const long before = g_allocations.load();
  for (int i = 0; i < 5; ++i) {
    s.process(cmdash::make_view(f.data(), w, h, 3), t, &corr);
    s.process(cmdash::make_view(f.data(), w, h, 3), t);
    s.process_class_map(cmdash::make_view(m.data(), w, h, 1));
  }
  EXPECT_EQ(g_allocations.load(), before);
  EXPECT_GT(s.memory_bytes(), static_cast<std::size_t>(w * h));
}

}  // namespace

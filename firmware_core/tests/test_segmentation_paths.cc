// The segmentation's run scans (vector, word, scalar) give byte-identical runs and regions, with and
// without the fused correction and the noise filter; the noise filter's rule; merging only listed
// regions.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include "cmdash/colortable.h"
#include "cmdash/correction.h"
#include "cmdash/segmentation.h"

namespace {

using cmdash::RunScan;
using cmdash::Segmenter;
using cmdash::SegmenterParams;
using cmdash::SegStatus;

// Speckle like the real frames': a blocky map with a share of single pixels of random class.
std::vector<std::uint8_t> speckled_map(int w, int h, int ncls, double speckle, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uni(0, 1);
  std::vector<std::uint8_t> m(static_cast<std::size_t>(w) * h);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u) {
      auto c = static_cast<std::uint8_t>(((u / 7) * 3 + (v / 5)) % ncls);
      if (uni(rng) < speckle) c = static_cast<std::uint8_t>(rng() % static_cast<unsigned>(ncls));
      m[static_cast<std::size_t>(v) * w + u] = c;
    }
  return m;
}

SegmenterParams params(int w, int h, RunScan scan, bool noise) {
  SegmenterParams p;
  p.width = w;
  p.height = h;
  p.max_runs = w * h;
  p.max_regions = w * h;
  p.run_scan = scan;
  p.noise.enabled = noise;
  p.merge_density[1] = 0.6f;
  p.min_area[2] = 3;
  return p;
}

// Everything the segmenter outputs, as bytes: runs, regions, class map, lists.
std::vector<std::uint8_t> outputs(const Segmenter& s) {
  std::vector<std::uint8_t> out;
  auto put = [&](const void* p, std::size_t n) {
    const auto* b = static_cast<const std::uint8_t*>(p);
    out.insert(out.end(), b, b + n);
  };
  put(s.runs(), sizeof(cmdash::Run) * static_cast<std::size_t>(s.num_runs()));
  for (int k = 0; k < s.num_regions(); ++k) {
    const auto& g = s.region(k);
    const int f[] = {g.cls, g.area, g.x0, g.y0, g.x1, g.y1, g.next, g.first_run, g.merged_into};
    put(f, sizeof f);
    put(&g.cx, sizeof g.cx);
    put(&g.cy, sizeof g.cy);
  }
  const auto m = s.class_map();
  put(m.data, static_cast<std::size_t>(m.width) * static_cast<std::size_t>(m.height));
  for (int c = 0; c < 8; ++c) {
    const int head = s.class_head(c), count = s.class_count(c);
    put(&head, sizeof head);
    put(&count, sizeof count);
  }
  return out;
}

TEST(SegmentationPaths, RunScansAreByteIdenticalOnRandomClassMaps) {
  const int sizes[][2] = {{208, 160}, {1, 1}, {15, 3}, {16, 4}, {17, 5}, {63, 2}, {64, 7}, {65, 6}, {130, 9}};
  unsigned seed = 3;
  for (const auto& sz : sizes)
    for (double speckle : {0.0, 0.1, 0.5, 1.0})
      for (bool noise : {false, true}) {
        const int w = sz[0], h = sz[1];
        const auto m = speckled_map(w, h, 5, speckle, seed++);
        std::vector<std::uint8_t> want;
        for (RunScan scan : {RunScan::Scalar, RunScan::Word, RunScan::Vector}) {
          Segmenter s(params(w, h, scan, noise));
          ASSERT_EQ(s.process_class_map(cmdash::make_view(m.data(), w, h, 1)), SegStatus::Ok);
          const auto got = outputs(s);
          if (scan == RunScan::Scalar)
            want = got;
          else
            ASSERT_EQ(got, want) << w << "x" << h << " speckle " << speckle << " noise " << noise << " scan "
                                 << static_cast<int>(scan);
        }
      }
}

TEST(SegmentationPaths, RunScansAreByteIdenticalWithTheFusedCorrection) {
  const int w = 208, h = 160;
  std::mt19937 rng(5);
  std::vector<std::uint8_t> cells(16 * 64 * 64), frame(static_cast<std::size_t>(w) * h * 3);
  for (auto& c : cells) c = static_cast<std::uint8_t>(rng() % 4);
  for (auto& x : frame) x = static_cast<std::uint8_t>(rng());
  cmdash::ColorTable t;
  ASSERT_EQ(t.set(cells.data(), 16, 64, 64), cmdash::TableStatus::Ok);
  cmdash::ColorCorrection c;
  c.width = w;
  c.height = h;
  c.nradius = 132;
  c.radius.resize(static_cast<std::size_t>(w) * h);
  for (int v = 0; v < h; ++v)
    for (int u = 0; u < w; ++u)
      c.radius[static_cast<std::size_t>(v) * w + u] =
          static_cast<std::uint8_t>(std::floor(std::hypot(u - 103.5, v - 79.5) + 0.5));
  for (auto& lut : c.lut) {
    lut.resize(132 * 256);
    for (std::size_t i = 0; i < lut.size(); ++i) lut[i] = static_cast<std::uint8_t>((i % 256 + i / 256 / 8) & 0xFF);
  }
  for (const cmdash::ColorCorrection* corr : {static_cast<const cmdash::ColorCorrection*>(nullptr), static_cast<const cmdash::ColorCorrection*>(&c)})
    for (bool noise : {false, true}) {
      std::vector<std::uint8_t> want;
      for (RunScan scan : {RunScan::Scalar, RunScan::Word, RunScan::Vector}) {
        Segmenter s(params(w, h, scan, noise));
        ASSERT_EQ(s.process(cmdash::make_view(frame.data(), w, h, 3), t, corr), SegStatus::Ok);
        if (scan == RunScan::Scalar)
          want = outputs(s);
        else
          ASSERT_EQ(outputs(s), want);
      }
    }
}

// One row through the filter: the filtered class map, as a string of class digits.
std::string filtered(const std::string& row, cmdash::NoiseFilter f = {}) {
  const int w = static_cast<int>(row.size());
  std::vector<std::uint8_t> m(row.size());
  for (std::size_t i = 0; i < row.size(); ++i) m[i] = static_cast<std::uint8_t>(row[i] - '0');
  SegmenterParams p;
  p.width = w;
  p.height = 1;
  p.max_runs = w;
  f.enabled = true;
  p.noise = f;
  Segmenter s(p);
  EXPECT_EQ(s.process_class_map(cmdash::make_view(m.data(), w, 1, 1)), SegStatus::Ok);
  std::string out(row.size(), '?');
  for (int k = 0; k < s.num_runs(); ++k)
    for (int x = s.runs()[k].x0; x <= s.runs()[k].x1; ++x) out[static_cast<std::size_t>(x)] = static_cast<char>('0' + s.runs()[k].cls);
  std::string map_out(row.size(), '?');
  for (int x = 0; x < w; ++x) map_out[static_cast<std::size_t>(x)] = static_cast<char>('0' + s.class_map().data[x]);
  EXPECT_EQ(out, map_out) << "runs and class map disagree";
  for (int k = 1; k < s.num_runs(); ++k) EXPECT_NE(s.runs()[k].cls, s.runs()[k - 1].cls) << "neighbours not joined";
  return out;
}

TEST(SegmentationPaths, NoiseFilterDropsBurstsAndBridgesGaps) {
  // Four tiny runs in a row are a burst, dropped (background included, they join their neighbours).
  EXPECT_EQ(filtered("1111121212111111"), "1111100000111111");
  EXPECT_EQ(filtered("2222213130222222"), "2222200000222222");
  // Three are not a burst.
  EXPECT_EQ(filtered("11111212111111"), "11111212111111");
  // A background gap of up to max_gap pixels between two runs of one class is bridged...
  EXPECT_EQ(filtered("11111000011111"), "11111111111111");
  EXPECT_EQ(filtered("111110000011111"), "111110000011111");  // five pixels: kept
  // ... but not between two classes, nor a gap of another class.
  EXPECT_EQ(filtered("11111000022222"), "11111000022222");
  EXPECT_EQ(filtered("11111333311111"), "11111333311111");
  // Parameters.
  cmdash::NoiseFilter f;
  f.max_gap = 1;
  EXPECT_EQ(filtered("111110011111", f), "111110011111");
  EXPECT_EQ(filtered("11111011111", f), "11111111111");
  f = {};
  f.min_burst = 2;
  f.max_gap = 0;
  EXPECT_EQ(filtered("111112311111", f), "111110011111");
  f.max_gap = 4;  // the dropped burst is then a gap, bridged
  EXPECT_EQ(filtered("111112311111", f), "111111111111");
  // A burst at the end of a row is speckle too.
  EXPECT_EQ(filtered("11111112121"), "11111110000");
}

TEST(SegmentationPaths, NoiseFilteredRegionsAreTheComponentsOfTheFilteredMap) {
  const int w = 120, h = 40;
  const auto m = speckled_map(w, h, 4, 0.3, 9);
  SegmenterParams p = params(w, h, RunScan::Vector, true);
  p.merge_density.fill(0.0f);
  Segmenter s(p);
  ASSERT_EQ(s.process_class_map(cmdash::make_view(m.data(), w, h, 1)), SegStatus::Ok);
  std::vector<std::uint8_t> filtered_map(s.class_map().data, s.class_map().data + w * h);
  EXPECT_NE(filtered_map, m);
  // Segmenting the filtered map without the filter gives the same regions (the filter is a pure
  // rewrite of the class map, then the usual steps).
  SegmenterParams q = p;
  q.noise.enabled = false;
  Segmenter plain(q);
  ASSERT_EQ(plain.process_class_map(cmdash::make_view(filtered_map.data(), w, h, 1)), SegStatus::Ok);
  ASSERT_EQ(plain.num_regions(), s.num_regions());
  for (int k = 0; k < s.num_regions(); ++k) {
    EXPECT_EQ(plain.region(k).area, s.region(k).area);
    EXPECT_EQ(plain.region(k).x0, s.region(k).x0);
    EXPECT_EQ(plain.region(k).y1, s.region(k).y1);
  }
  // Fewer runs than without filtering.
  Segmenter raw(q);
  ASSERT_EQ(raw.process_class_map(cmdash::make_view(m.data(), w, h, 1)), SegStatus::Ok);
  EXPECT_LT(s.num_runs(), raw.num_runs());
}

TEST(SegmentationPaths, MergingTakesOnlyRegionsOfTheMinimumArea) {
  const int w = 40, h = 20;
  std::vector<std::uint8_t> m(static_cast<std::size_t>(w) * h, 0);
  auto fill = [&](int x0, int y0, int x1, int y1) {
    for (int v = y0; v <= y1; ++v)
      for (int u = x0; u <= x1; ++u) m[static_cast<std::size_t>(v) * w + u] = 1;
  };
  fill(5, 5, 14, 14);    // 100 px
  fill(16, 5, 17, 6);    // 4 px beside it: dense enough to merge, but under the minimum area
  SegmenterParams p;
  p.width = w;
  p.height = h;
  p.merge_density[1] = 0.5f;
  Segmenter merges(p);
  ASSERT_EQ(merges.process_class_map(cmdash::make_view(m.data(), w, h, 1)), SegStatus::Ok);
  EXPECT_EQ(merges.class_count(1), 1);
  EXPECT_EQ(merges.region(merges.class_head(1)).area, 104);
  p.min_area[1] = 5;
  Segmenter floor(p);
  ASSERT_EQ(floor.process_class_map(cmdash::make_view(m.data(), w, h, 1)), SegStatus::Ok);
  ASSERT_EQ(floor.class_count(1), 1);
  EXPECT_EQ(floor.region(floor.class_head(1)).area, 100);
  for (int k = 0; k < floor.num_regions(); ++k) EXPECT_EQ(floor.region(k).merged_into, -1);
}

TEST(SegmentationPaths, EachStepPrefixStopsThere) {
  const int w = 64, h = 32;
  const auto m = speckled_map(w, h, 3, 0.2, 4);
  std::vector<std::uint8_t> frame(static_cast<std::size_t>(w) * h * 3);
  for (std::size_t i = 0; i < m.size(); ++i) frame[3 * i] = static_cast<std::uint8_t>(m[i] * 64);
  std::vector<std::uint8_t> cells(4 * 1 * 1);
  for (int y = 0; y < 4; ++y) cells[static_cast<std::size_t>(y)] = static_cast<std::uint8_t>(y);
  cmdash::ColorTable t;
  ASSERT_EQ(t.set(cells.data(), 4, 1, 1), cmdash::TableStatus::Ok);
  Segmenter full(params(w, h, RunScan::Vector, false));
  ASSERT_EQ(full.process(cmdash::make_view(frame.data(), w, h, 3), t), SegStatus::Ok);
  ASSERT_EQ(std::memcmp(full.class_map().data, m.data(), m.size()), 0);
  Segmenter s(params(w, h, RunScan::Vector, false));
  ASSERT_EQ(s.process_until(cmdash::make_view(frame.data(), w, h, 3), t, nullptr, cmdash::SegStep::Classify),
            SegStatus::Ok);
  EXPECT_EQ(s.num_runs(), 0);
  ASSERT_EQ(s.process_until(cmdash::make_view(frame.data(), w, h, 3), t, nullptr, cmdash::SegStep::Runs), SegStatus::Ok);
  EXPECT_EQ(s.num_runs(), full.num_runs());
  EXPECT_EQ(s.num_regions(), 0);
  ASSERT_EQ(s.process_until(cmdash::make_view(frame.data(), w, h, 3), t, nullptr, cmdash::SegStep::Regions),
            SegStatus::Ok);
  EXPECT_EQ(s.num_regions(), full.num_regions());
  EXPECT_EQ(s.class_head(1), -1);
  ASSERT_EQ(s.process_until(cmdash::make_view(frame.data(), w, h, 3), t, nullptr, cmdash::SegStep::Merge), SegStatus::Ok);
  EXPECT_EQ(outputs(s), outputs(full));
}

}  // namespace

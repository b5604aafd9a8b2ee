// CMVision-style colour segmentation (docs/colortable.md):
//   1. classify every pixel through the colour table (fused with the chromatic correction when
//      one is given, so the frame is read once);
//   2. run-length encode each row of the class map;
//   3. merge 4-connected runs of the same class into regions (union-find over runs);
//   4. region statistics (class, area, inclusive bounding box, centroid), per-class lists sorted
//      by area with small regions left out by a per-class minimum, and optional density merging of
//      the listed regions (CMVision's order: minimum area, sort, then merge).
// Step 2 finds a row's class changes many pixels at a time (RunScan), can drop speckle and bridge
// narrow gaps (NoiseFilter, after Tekkotsu's run encoder), and connects each finished row to the
// one above while both are hot in the cache.
//
// All buffers are sized once by the Segmenter's constructor; process() allocates nothing. When a
// frame has more runs or regions than the capacities, the excess is dropped and counted
// (overflow()), never written out of bounds.
//
// Pixel coordinates: u (x) to the right, v (y) down, integer coordinates are pixel centres.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "cmdash/colortable.h"
#include "cmdash/correction.h"
#include "cmdash/image.h"

namespace cmdash {

constexpr int kMaxClasses = 256;  // a class index is one byte

// A horizontal run of pixels of one class in one row: pixels x0..x1 (inclusive) of row y.
struct Run {
  std::uint16_t x0 = 0, x1 = 0;
  std::uint16_t y = 0;
  std::uint8_t cls = 0;
  std::uint8_t reserved = 0;
  // After process(): the index of the run's region in regions(), or -1 (class 0 runs when
  // regions_for_class0 is off, or runs whose region did not fit the region capacity).
  std::int32_t region = -1;
};

// A 4-connected component of one class.
struct Region {
  std::uint8_t cls = 0;
  int area = 0;                    // pixels
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // inclusive bounding box (u0, v0, u1, v1)
  float cx = 0, cy = 0;            // centroid (mean u, mean v of its pixels)
  int next = -1;                   // next region of the same class in its per-class list, -1 ends it
  int first_run = -1;              // its first run in raster order (runs()[first_run].region == this)
  // Density merging: the region that absorbed this one, else -1. Runs keep the index of the region
  // they were found in; follow merged_into to reach the merged region.
  int merged_into = -1;
  std::int64_t sum_x = 0, sum_y = 0;  // sums of u and v over its pixels (centroid = sum / area)
};

// How run boundaries are found. Every choice gives byte-identical runs (tested); they differ only
// in speed. Vector: 16 pixels a compare with SSE2 where the compiler targets it, else Word;
// Word: 8 pixels a compare in a 64-bit integer (little-endian hosts, else Scalar); Scalar: one.
enum class RunScan { Vector = 0, Word, Scalar };

// A noise filter of the kind Tekkotsu's CMVision run encoder has, applied to each row's runs before
// they are connected (docs/colortable.md):
//   1. a burst of at least `min_burst` consecutive runs each at most `max_run` pixels long (any
//      class, background included) is speckle: its runs become class 0;
//   2. a class-0 gap of at most `max_gap` pixels between two runs of the same class is bridged:
//      the three become one run of that class.
// The class map is rewritten to match (the runs still reconstruct it). Off by default.
struct NoiseFilter {
  bool enabled = false;
  int max_run = 4;    // pixels: a run this short or shorter is "tiny" (Tekkotsu: 4)
  int min_burst = 4;  // tiny runs in a row that make a burst (Tekkotsu: 4)
  int max_gap = 4;    // pixels: the widest background gap bridged (Tekkotsu: 4)
};

// process_until() stops after this step (benchmarks time each step as the difference of two
// prefixes); process() runs them all.
enum class SegStep { Classify = 0, Runs, Connect, Regions, Lists, Merge };
constexpr int kSegSteps = 6;

// Thread CPU nanoseconds of each step (indexed by SegStep) of one process_profiled() call.
struct SegStepTimes {
  std::array<std::int64_t, kSegSteps> ns{};
};

struct SegmenterParams {
  int width = 208;
  int height = 160;
  int max_runs = 0;     // 0: width * height / 2 (16,640 for the ERS-7's 208 x 160)
  int max_regions = 0;  // 0: width * height / 8 (4,160)
  // A region of class c enters its class list only when area >= min_area[c] (pixels).
  std::array<int, kMaxClasses> min_area{};
  // CMVision's density merging: two regions of class c are merged when their joint area over the
  // area of their joint bounding box exceeds merge_density[c] (a Tekkotsu .col merge threshold;
  // CMVision disables merging at >= 1). 0 (the default) disables it.
  std::array<float, kMaxClasses> merge_density{};
  // Merging compares pairs among the largest merge_max_regions listed regions of a class (bounded
  // work); only regions of at least min_area[c] take part, as in CMVision.
  int merge_max_regions = 64;
  // Class 0 means "no class"; its runs are always encoded, its regions only when this is set.
  bool regions_for_class0 = false;
  RunScan run_scan = RunScan::Vector;
  NoiseFilter noise;

  SegmenterParams() { min_area.fill(1); }
};

enum class SegStatus {
  Ok = 0,
  NoTable,             // the colour table is not loaded
  BadFrame,            // null data, wrong channel count, or size differs from the params
  CorrectionMismatch,  // the correction is for another image size, its tables are short, or a
                       // radius entry is >= nradius (it would index past the tables)
};

const char* seg_status_name(SegStatus s);

class Segmenter {
 public:
  explicit Segmenter(const SegmenterParams& params);

  // Classifies a Y, U, V frame (channels = 3) through `table`, correcting each pixel first when
  // `corr` is non-null and loaded, then encodes runs and builds regions. On an error status the
  // outputs are cleared (no runs, no regions).
  SegStatus process(const ImageView& yuv, const ColorTable& table, const ColorCorrection* corr = nullptr);

  // The same from an existing class map (channels = 1, class index per pixel): steps 2 to 4.
  SegStatus process_class_map(const ImageView& class_map);

  // process() stopped after step `last` (for measuring each step; the later outputs are empty or
  // stale): Classify leaves only the class map, Runs the unconnected runs, Connect the union-find
  // forest (Run::region holds parents), Regions the region table without lists, Lists the sorted
  // per-class lists without density merging.
  SegStatus process_until(const ImageView& yuv, const ColorTable& table, const ColorCorrection* corr, SegStep last);

  // process() with each step run alone (the fused steps one after another: classify the frame,
  // encode every row, then connect every pair of rows) and timed by the thread's CPU clock, for
  // benchmarks. The outputs equal process()'s (tested). Not for the robot's per-frame path: it
  // reads the clock seven times.
  SegStatus process_profiled(const ImageView& yuv, const ColorTable& table, const ColorCorrection* corr,
                             SegStepTimes& times);

  // The class map of the last frame: width x height, one byte per pixel, owned by the Segmenter.
  ImageView class_map() const { return make_view(map_.data() + kMapFront, params_.width, params_.height, 1); }

  const Run* runs() const { return runs_.data(); }
  int num_runs() const { return num_runs_; }
  // Runs of row v are runs()[row_begin(v)] .. runs()[row_begin(v + 1) - 1].
  int row_begin(int v) const { return row_start_[static_cast<std::size_t>(v)]; }

  // Every region found (class 0 only with regions_for_class0), in raster order of first pixel.
  const Region* regions() const { return regions_.data(); }
  int num_regions() const { return num_regions_; }
  const Region& region(int i) const { return regions_[static_cast<std::size_t>(i)]; }

  // The per-class list: regions of class c with area >= min_area[c] (and not merged away),
  // largest first (ties: raster order). Walk with Region::next from class_head(c); -1 when empty.
  int class_head(int c) const { return class_head_[static_cast<std::size_t>(c & 0xFF)]; }
  int class_count(int c) const { return class_count_[static_cast<std::size_t>(c & 0xFF)]; }

  // Overflow of the last frame: runs and regions that did not fit the capacities.
  bool overflow() const { return runs_dropped_ > 0 || regions_dropped_ > 0; }
  int runs_dropped() const { return runs_dropped_; }
  int regions_dropped() const { return regions_dropped_; }

  const SegmenterParams& params() const { return params_; }
  // Bytes of the buffers this Segmenter owns (class map, runs, regions, lists, scratch).
  std::size_t memory_bytes() const;

 private:
  // The class map's buffer has slack before and after the pixels: run scans read 16 bytes at a
  // time, from one byte before a row's start.
  static constexpr std::size_t kMapFront = 16, kMapBack = 32;
  std::uint8_t* map() { return map_.data() + kMapFront; }

  void clear_outputs();
  SegStatus check_inputs(const ImageView& yuv, const ColorTable& table, const ColorCorrection* corr) const;
  void run_steps(SegStep last);
  void clear_regions();
  void connect_all_rows();
  void encode_runs(bool connect);
  void filter_row_noise(int begin, int& end, int v);
  void connect_rows(int a, int a_end, int b, int b_end);
  void extract_regions();
  void build_lists();
  void merge_by_density();
  bool merge_class(int c, float density);
  void sort_class_list(int c);
  void sort_order(int m);
  int find_root(int i);

  SegmenterParams params_;
  std::vector<std::uint8_t> map_;
  std::vector<Run> runs_;
  std::vector<std::int32_t> parent_;  // union-find over runs
  std::vector<int> row_start_;        // height + 1
  std::vector<std::uint16_t> bounds_;  // one row's class changes, a bit per pixel (RunScan)
  std::vector<Region> regions_;
  std::vector<int> order_, order_tmp_;          // region indices being sorted (radix sort)
  std::vector<std::uint32_t> key_, key_tmp_;    // their sort keys: class, then area descending
  std::array<int, kMaxClasses> class_head_{};
  std::array<int, kMaxClasses> class_count_{};
  int num_runs_ = 0;
  int num_regions_ = 0;
  int runs_dropped_ = 0;
  int regions_dropped_ = 0;
};

}  // namespace cmdash

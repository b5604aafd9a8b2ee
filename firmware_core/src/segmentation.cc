#include "cmdash/segmentation.h"

#include <algorithm>
#include <cstring>

#include "segmentation_steps.h"

namespace cmdash {

const char* seg_status_name(SegStatus s) {
  switch (s) {
    case SegStatus::Ok: return "ok";
    case SegStatus::NoTable: return "no colour table loaded";
    case SegStatus::BadFrame: return "frame is null, has the wrong channel count, or another size than the segmenter's";
    case SegStatus::CorrectionMismatch:
      return "correction tables are for another image size, incomplete, or hold a radius beyond their rows";
  }
  return "unknown status";
}

namespace {

SegmenterParams sanitized(SegmenterParams p) {
  // Run coordinates are 16-bit; sizes outside that range are clamped rather than overflowed.
  p.width = std::clamp(p.width, 1, 65535);
  p.height = std::clamp(p.height, 1, 65535);
  const long pixels = static_cast<long>(p.width) * p.height;
  // A noisy frame (the varied renderer's Y noise of 6-8 levels, real speckle) can make more than
  // W*H/4 runs: the rows past the capacity (the nearest ground, at the image bottom) then lose
  // their regions. W*H/2 runs cover every frame seen so far; regions stay at W*H/8 (runs of real
  // frames come three to a region), since a region costs five times a run.
  if (p.max_runs <= 0) p.max_runs = static_cast<int>(std::max(1L, pixels / 2));
  if (p.max_regions <= 0) p.max_regions = static_cast<int>(std::max(1L, pixels / 8));
  if (p.merge_max_regions < 0) p.merge_max_regions = 0;
  p.noise.max_run = std::max(0, p.noise.max_run);
  p.noise.min_burst = std::max(1, p.noise.min_burst);
  p.noise.max_gap = std::max(0, p.noise.max_gap);
  return p;
}

}  // namespace

Segmenter::Segmenter(const SegmenterParams& params) : params_(sanitized(params)) {
  const std::size_t w = static_cast<std::size_t>(params_.width), h = static_cast<std::size_t>(params_.height);
  map_.assign(kMapFront + w * h + kMapBack, 0);
  runs_.assign(static_cast<std::size_t>(params_.max_runs), Run{});
  row_start_.assign(h + 1, 0);
  bounds_.assign(static_cast<std::size_t>(seg_detail::boundary_words(params_.width)), 0);
  // One spare region past the capacity: extract_regions writes runs without a region there.
  regions_.assign(static_cast<std::size_t>(params_.max_regions) + 1, Region{});
  const std::size_t nreg = static_cast<std::size_t>(params_.max_regions);
  order_.assign(nreg, 0);
  order_tmp_.assign(nreg, 0);
  key_.assign(nreg, 0);
  key_tmp_.assign(nreg, 0);
  clear_outputs();
}

std::size_t Segmenter::memory_bytes() const {
  return map_.size() + runs_.size() * sizeof(Run) + row_start_.size() * sizeof(int) +
         bounds_.size() * sizeof(std::uint16_t) + regions_.size() * sizeof(Region) +
         (order_.size() + order_tmp_.size()) * sizeof(int) +
         (key_.size() + key_tmp_.size()) * sizeof(std::uint32_t) + sizeof(*this);
}

void Segmenter::clear_outputs() {
  num_runs_ = 0;
  num_regions_ = 0;
  runs_dropped_ = 0;
  regions_dropped_ = 0;
  std::fill(row_start_.begin(), row_start_.end(), 0);
  class_head_.fill(-1);
  class_count_.fill(0);
}

SegStatus Segmenter::check_inputs(const ImageView& yuv, const ColorTable& table, const ColorCorrection* corr) const {
  const int w = params_.width, h = params_.height;
  if (!table.loaded()) return SegStatus::NoTable;
  if (yuv.data == nullptr || yuv.channels != 3 || yuv.width != w || yuv.height != h || yuv.stride < 3L * w)
    return SegStatus::BadFrame;
  if (corr != nullptr && corr->loaded()) {
    const std::size_t need = static_cast<std::size_t>(corr->nradius) * 256;
    if (corr->width != w || corr->height != h || corr->nradius > 256 ||
        corr->radius.size() < static_cast<std::size_t>(w) * static_cast<std::size_t>(h) || corr->lut[0].size() < need ||
        corr->lut[1].size() < need || corr->lut[2].size() < need)
      return SegStatus::CorrectionMismatch;
    // One pass over the radius table (it is tiny beside the frame) instead of a clamp per pixel:
    // a radius beyond the tables would read past them.
    const std::uint8_t* r0 = corr->radius.data();
    const std::size_t npx = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
    if (seg_detail::max_byte(r0, npx) >= corr->nradius) return SegStatus::CorrectionMismatch;
  }
  return SegStatus::Ok;
}

SegStatus Segmenter::process(const ImageView& yuv, const ColorTable& table, const ColorCorrection* corr) {
  return process_until(yuv, table, corr, SegStep::Merge);
}

SegStatus Segmenter::process_until(const ImageView& yuv, const ColorTable& table, const ColorCorrection* corr,
                                   SegStep last) {
  const SegStatus s = check_inputs(yuv, table, corr);
  if (s != SegStatus::Ok) {
    clear_outputs();
    return s;
  }
  seg_detail::classify_frame(yuv, table, corr != nullptr && corr->loaded() ? corr : nullptr, map());
  run_steps(last);
  return SegStatus::Ok;
}

SegStatus Segmenter::process_class_map(const ImageView& class_map) {
  const int w = params_.width, h = params_.height;
  if (class_map.data == nullptr || class_map.channels != 1 || class_map.width != w || class_map.height != h ||
      class_map.stride < w) {
    clear_outputs();
    return SegStatus::BadFrame;
  }
  for (int v = 0; v < h; ++v)
    std::memcpy(map() + static_cast<std::size_t>(v) * static_cast<std::size_t>(w), class_map.row(v),
                static_cast<std::size_t>(w));
  run_steps(SegStep::Merge);
  return SegStatus::Ok;
}

void Segmenter::run_steps(SegStep last) {
  if (last < SegStep::Runs) {
    clear_outputs();
    return;
  }
  // Runs and their connection are one pass (each row is connected while it is in the cache).
  encode_runs(last >= SegStep::Connect);
  clear_regions();
  if (last < SegStep::Regions) return;
  extract_regions();
  if (last < SegStep::Lists) return;
  build_lists();
  if (last < SegStep::Merge) return;
  merge_by_density();
}

void Segmenter::clear_regions() {
  num_regions_ = 0;
  regions_dropped_ = 0;
  class_head_.fill(-1);
  class_count_.fill(0);
}

void Segmenter::extract_regions() {
  // One pass over the runs in raster order. A run's parent is an earlier run whose field already
  // holds its component's region index, so the statistics go straight to the region. Written
  // without branches on the run's kind (on speckle, root or not and class 0 or not are coin
  // tosses): runs without a region update the spare region past the capacity instead.
  const bool class0 = params_.regions_for_class0;
  const int cap = params_.max_regions;
  Region* reg = regions_.data();
  Run* runs = runs_.data();
  int n = 0, dropped = 0;
  for (int i = 0; i < num_runs_; ++i) {
    Run& r = runs[i];
    const int parent = r.region;
    // All-ones masks select without branches (the compiler turns ?: back into jumps here).
    const int counted = -static_cast<int>(class0 || r.cls != 0);
    const int root = -static_cast<int>(parent == i);
    const int fits = -static_cast<int>(n < cap);
    const int inherited = runs[parent].region;  // a root reads itself: unused
    const int fresh = (n & fits) | ~fits;       // a new region's index, -1 past the capacity
    const int id = (((fresh & root) | (inherited & ~root)) & counted) | ~counted;
    n -= root & counted & fits;
    dropped -= root & counted & ~fits;
    r.region = id;
    Region& g = reg[id >= 0 ? id : cap];
    const int x0 = r.x0, x1 = r.x1, y = r.y, len = x1 - x0 + 1;
    const std::int64_t root64 = root;
    g.cls = r.cls;
    g.area = (g.area & ~root) + len;
    g.x0 = (x0 & root) | (std::min(g.x0, x0) & ~root);
    g.x1 = (x1 & root) | (std::max(g.x1, x1) & ~root);
    g.y0 = (y & root) | (g.y0 & ~root);
    g.y1 = y;  // runs come in raster order
    // (x0 + x1) * len is even: the sum of u over the run, exactly.
    g.sum_x = (g.sum_x & ~root64) + ((static_cast<std::int64_t>(x0 + x1) * len) >> 1);
    g.sum_y = (g.sum_y & ~root64) + static_cast<std::int64_t>(y) * len;
    g.first_run = (i & root) | (g.first_run & ~root);
  }
  for (int k = 0; k < n; ++k) {
    Region& g = reg[k];
    g.cx = static_cast<float>(static_cast<double>(g.sum_x) / g.area);
    g.cy = static_cast<float>(static_cast<double>(g.sum_y) / g.area);
    g.next = -1;
    g.merged_into = -1;
  }
  num_regions_ = n;
  regions_dropped_ = dropped;
}

void Segmenter::sort_order(int m) {
  // Sort order_[0..m) by key_ (class, then area descending) with a stable LSD radix sort, so
  // equal keys keep raster order; passes whose byte is the same for every key are skipped.
  std::uint32_t* key = key_.data();
  std::uint32_t* key2 = key_tmp_.data();
  int* idx = order_.data();
  int* idx2 = order_tmp_.data();
  for (int shift = 0; shift < 32; shift += 8) {
    int count[257] = {0};
    for (int j = 0; j < m; ++j) ++count[((key[j] >> shift) & 0xFFu) + 1];
    bool constant = false;
    for (int k = 1; k <= 256; ++k)
      if (count[k] == m) constant = true;
    if (constant) continue;
    for (int k = 0; k < 256; ++k) count[k + 1] += count[k];
    for (int j = 0; j < m; ++j) {
      const int slot = count[(key[j] >> shift) & 0xFFu]++;
      key2[slot] = key[j];
      idx2[slot] = idx[j];
    }
    std::swap(key, key2);
    std::swap(idx, idx2);
  }
  if (idx != order_.data()) std::copy(idx, idx + m, order_.data());
}

void Segmenter::build_lists() {
  // Only regions of at least their class's minimum area are listed (and sorted, and merged).
  int m = 0;
  for (int k = 0; k < num_regions_; ++k) {
    const Region& g = regions_[static_cast<std::size_t>(k)];
    if (g.area < params_.min_area[g.cls]) continue;
    const std::uint32_t area = static_cast<std::uint32_t>(std::min(g.area, 0xFFFFFF));
    key_[static_cast<std::size_t>(m)] = (static_cast<std::uint32_t>(g.cls) << 24) | (0xFFFFFFu - area);
    order_[static_cast<std::size_t>(m)] = k;
    ++m;
  }
  sort_order(m);
  int prev = -1;
  for (int j = 0; j < m; ++j) {
    const int k = order_[static_cast<std::size_t>(j)];
    Region& g = regions_[static_cast<std::size_t>(k)];
    g.next = -1;
    if (class_head_[g.cls] < 0)
      class_head_[g.cls] = k;
    else
      regions_[static_cast<std::size_t>(prev)].next = k;
    ++class_count_[g.cls];
    prev = k;
  }
}

void Segmenter::merge_by_density() {
  for (int c = 0; c < kMaxClasses; ++c) {
    const float density = params_.merge_density[static_cast<std::size_t>(c)];
    if (density > 0.0f && class_head_[static_cast<std::size_t>(c)] >= 0 && merge_class(c, density)) sort_class_list(c);
  }
}

bool Segmenter::merge_class(int c, float density) {
  // CMVision's MergeRegions over the sorted list: each region, largest first, absorbs every later
  // one whose joint bounding box with it (as grown so far) stays denser than the threshold, in one
  // scan of the rest of the list. Only the first merge_max_regions listed regions take part.
  const int cap = params_.merge_max_regions;
  bool merged = false;
  int position = 0;
  for (int p = class_head_[static_cast<std::size_t>(c)]; p >= 0 && position < cap;
       p = regions_[static_cast<std::size_t>(p)].next, ++position) {
    Region& gp = regions_[static_cast<std::size_t>(p)];
    bool grew = false;
    int prev = p, inner = position + 1;
    for (int q = gp.next; q >= 0 && inner < cap; ++inner) {
      Region& gq = regions_[static_cast<std::size_t>(q)];
      const int x0 = std::min(gp.x0, gq.x0), y0 = std::min(gp.y0, gq.y0);
      const int x1 = std::max(gp.x1, gq.x1), y1 = std::max(gp.y1, gq.y1);
      const double box = static_cast<double>(x1 - x0 + 1) * static_cast<double>(y1 - y0 + 1);
      const int next = gq.next;
      if (static_cast<double>(gp.area + gq.area) > static_cast<double>(density) * box) {
        gp.area += gq.area;
        gp.sum_x += gq.sum_x;
        gp.sum_y += gq.sum_y;
        gp.x0 = x0;
        gp.y0 = y0;
        gp.x1 = x1;
        gp.y1 = y1;
        regions_[static_cast<std::size_t>(prev)].next = next;
        gq.merged_into = p;
        gq.next = -1;
        --class_count_[static_cast<std::size_t>(c)];
        grew = merged = true;
      } else {
        prev = q;
      }
      q = next;
    }
    if (grew) {
      gp.cx = static_cast<float>(static_cast<double>(gp.sum_x) / gp.area);
      gp.cy = static_cast<float>(static_cast<double>(gp.sum_y) / gp.area);
    }
  }
  return merged;
}

void Segmenter::sort_class_list(int c) {
  // Only the first merge_max_regions regions can have grown, and each is still at least as large
  // as every region after them: a stable insertion sort of that prefix keeps the list largest
  // first (ties in list order), and the rest is spliced back unchanged.
  int head = -1, position = 0, k = class_head_[static_cast<std::size_t>(c)];
  for (; k >= 0 && position < params_.merge_max_regions; ++position) {
    Region& g = regions_[static_cast<std::size_t>(k)];
    const int next = g.next;
    int* link = &head;
    while (*link >= 0 && regions_[static_cast<std::size_t>(*link)].area >= g.area)
      link = &regions_[static_cast<std::size_t>(*link)].next;
    g.next = *link;
    *link = k;
    k = next;
  }
  int* tail = &head;
  while (*tail >= 0) tail = &regions_[static_cast<std::size_t>(*tail)].next;
  *tail = k;
  class_head_[static_cast<std::size_t>(c)] = head;
}

}  // namespace cmdash

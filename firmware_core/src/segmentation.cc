#include "cmdash/segmentation.h"

#include <algorithm>
#include <cstring>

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
  if (p.max_runs <= 0) p.max_runs = static_cast<int>(std::max(1L, pixels / 4));
  if (p.max_regions <= 0) p.max_regions = std::max(1, p.max_runs / 2);
  if (p.merge_max_regions < 0) p.merge_max_regions = 0;
  return p;
}

// The cell index of (y, u, v): compile-time shifts for the common table sizes (the variable-shift
// form is noticeably slower per pixel), run-time shifts otherwise.
struct Shifts {
  int sy, su, sv, uy, uu;
};

template <int SY, int SU, int SV>
struct Fixed {
  static constexpr int uy = (8 - SU) + (8 - SV), uu = 8 - SV;
  unsigned operator()(unsigned y, unsigned u, unsigned v) const {
    return ((y >> SY) << uy) | ((u >> SU) << uu) | (v >> SV);
  }
};

struct Variable {
  Shifts s;
  unsigned operator()(unsigned y, unsigned u, unsigned v) const {
    return ((y >> s.sy) << s.uy) | ((u >> s.su) << s.uu) | (v >> s.sv);
  }
};

// The three bytes of a pixel as one little-endian word (one load instead of three; the callers
// keep the 4-byte read inside the row: the last pixel of a row is read byte by byte).
inline std::uint32_t load_pixel(const std::uint8_t* px) {
  std::uint32_t w;
  std::memcpy(&w, px, 4);
  return w;
}

template <class Index, bool kWordLoads>
void classify_rows(const ImageView& img, const std::uint8_t* cells, Index index, std::uint8_t* map) {
  const int w = img.width;
  for (int v = 0; v < img.height; ++v) {
    const std::uint8_t* px = img.row(v);
    std::uint8_t* out = map + static_cast<std::size_t>(v) * static_cast<std::size_t>(w);
    int x = 0;
    if (kWordLoads)
      for (; x < w - 1; ++x, px += 3) {
        const std::uint32_t p = load_pixel(px);
        out[x] = cells[index(p & 0xFFu, (p >> 8) & 0xFFu, (p >> 16) & 0xFFu)];
      }
    for (; x < w; ++x, px += 3) out[x] = cells[index(px[0], px[1], px[2])];
  }
}

// Through the correction lookups: the pixel's radius picks one row of each channel's table, and
// the corrected values index the colour table. Radii were checked against nradius by the caller.
template <class Index, bool kWordLoads>
void classify_rows_corrected(const ImageView& img, const std::uint8_t* cells, Index index,
                             const ColorCorrection& c, std::uint8_t* map) {
  const int w = img.width;
  const std::uint8_t* ly = c.lut[0].data();
  const std::uint8_t* lu = c.lut[1].data();
  const std::uint8_t* lv = c.lut[2].data();
  for (int v = 0; v < img.height; ++v) {
    const std::uint8_t* px = img.row(v);
    const std::uint8_t* rad = c.radius.data() + static_cast<std::size_t>(v) * static_cast<std::size_t>(w);
    std::uint8_t* out = map + static_cast<std::size_t>(v) * static_cast<std::size_t>(w);
    int x = 0;
    if (kWordLoads)
      for (; x < w - 1; ++x, px += 3) {
        const std::uint32_t p = load_pixel(px);
        const unsigned r = static_cast<unsigned>(rad[x]) << 8;
        out[x] = cells[index(ly[r + (p & 0xFFu)], lu[r + ((p >> 8) & 0xFFu)], lv[r + ((p >> 16) & 0xFFu)])];
      }
    for (; x < w; ++x, px += 3) {
      const unsigned r = static_cast<unsigned>(rad[x]) << 8;
      out[x] = cells[index(ly[r + px[0]], lu[r + px[1]], lv[r + px[2]])];
    }
  }
}

bool little_endian() {
  const std::uint16_t one = 1;
  std::uint8_t first;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

template <class Index>
void classify(const ImageView& img, const std::uint8_t* cells, Index index, const ColorCorrection* c,
              std::uint8_t* map) {
  static const bool le = little_endian();
  if (c != nullptr) {
    if (le)
      classify_rows_corrected<Index, true>(img, cells, index, *c, map);
    else
      classify_rows_corrected<Index, false>(img, cells, index, *c, map);
  } else {
    if (le)
      classify_rows<Index, true>(img, cells, index, map);
    else
      classify_rows<Index, false>(img, cells, index, map);
  }
}

void classify_frame(const ImageView& img, const ColorTable& t, const ColorCorrection* c, std::uint8_t* map) {
  const std::uint8_t* cells = t.cells.data();
  const int key = t.shift_y * 100 + t.shift_u * 10 + t.shift_v;
  switch (key) {
    case 422: classify(img, cells, Fixed<4, 2, 2>{}, c, map); return;  // 16x64x64 (Tekkotsu)
    case 322: classify(img, cells, Fixed<3, 2, 2>{}, c, map); return;  // 32x64x64
    case 222: classify(img, cells, Fixed<2, 2, 2>{}, c, map); return;  // 64x64x64
    case 333: classify(img, cells, Fixed<3, 3, 3>{}, c, map); return;  // 32x32x32
    case 211: classify(img, cells, Fixed<2, 1, 1>{}, c, map); return;  // 64x128x128
    default: classify(img, cells, Variable{{t.shift_y, t.shift_u, t.shift_v, t.ushift_y, t.ushift_u}}, c, map);
  }
}


int lowest_bit(std::uint64_t x) {
#if defined(__GNUC__) || defined(__clang__)
  return __builtin_ctzll(x);
#else
  int n = 0;
  while ((x & 1u) == 0) {
    x >>= 1;
    ++n;
  }
  return n;
#endif
}

}  // namespace

Segmenter::Segmenter(const SegmenterParams& params) : params_(sanitized(params)) {
  const std::size_t w = static_cast<std::size_t>(params_.width), h = static_cast<std::size_t>(params_.height);
  // 8 bytes of slack after the last row: run encoding reads the class map a word at a time.
  map_.assign(w * h + 8, 0);
  runs_.assign(static_cast<std::size_t>(params_.max_runs), Run{});
  row_start_.assign(h + 1, 0);
  regions_.assign(static_cast<std::size_t>(params_.max_regions), Region{});
  const std::size_t nreg = static_cast<std::size_t>(params_.max_regions);
  order_.assign(nreg, 0);
  order_tmp_.assign(nreg, 0);
  key_.assign(nreg, 0);
  key_tmp_.assign(nreg, 0);
  clear_outputs();
}

std::size_t Segmenter::memory_bytes() const {
  return map_.size() + runs_.size() * sizeof(Run) + row_start_.size() * sizeof(int) +
         regions_.size() * sizeof(Region) + (order_.size() + order_tmp_.size()) * sizeof(int) +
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

SegStatus Segmenter::process(const ImageView& yuv, const ColorTable& table, const ColorCorrection* corr) {
  const int w = params_.width, h = params_.height;
  if (!table.loaded()) {
    clear_outputs();
    return SegStatus::NoTable;
  }
  if (yuv.data == nullptr || yuv.channels != 3 || yuv.width != w || yuv.height != h || yuv.stride < 3L * w) {
    clear_outputs();
    return SegStatus::BadFrame;
  }
  const bool use_corr = corr != nullptr && corr->loaded();
  if (use_corr) {
    const std::size_t need = static_cast<std::size_t>(corr->nradius) * 256;
    if (corr->width != w || corr->height != h || corr->nradius > 256 ||
        corr->radius.size() < static_cast<std::size_t>(w) * static_cast<std::size_t>(h) || corr->lut[0].size() < need ||
        corr->lut[1].size() < need || corr->lut[2].size() < need) {
      clear_outputs();
      return SegStatus::CorrectionMismatch;
    }
    // One pass over the radius table (it is tiny beside the frame) instead of a clamp per pixel:
    // a radius beyond the tables would read past them.
    const std::uint8_t* r0 = corr->radius.data();
    const std::size_t npx = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
    if (*std::max_element(r0, r0 + npx) >= corr->nradius) {
      clear_outputs();
      return SegStatus::CorrectionMismatch;
    }
  }
  classify_frame(yuv, table, use_corr ? corr : nullptr, map_.data());
  encode_runs();
  connect_runs();
  extract_regions();
  build_lists();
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
    std::memcpy(map_.data() + static_cast<std::size_t>(v) * static_cast<std::size_t>(w), class_map.row(v),
                static_cast<std::size_t>(w));
  encode_runs();
  connect_runs();
  extract_regions();
  build_lists();
  return SegStatus::Ok;
}

void Segmenter::encode_runs() {
  static const bool word_scan = little_endian();
  const int w = params_.width, h = params_.height, cap = params_.max_runs;
  int n = 0, dropped = 0;
  auto emit = [&](int x0, int x1, int v, std::uint8_t c) {
    if (n < cap) {
      Run& r = runs_[static_cast<std::size_t>(n)];
      r.x0 = static_cast<std::uint16_t>(x0);
      r.x1 = static_cast<std::uint16_t>(x1);
      r.y = static_cast<std::uint16_t>(v);
      r.cls = c;
      r.region = n;  // union-find parent: itself
      ++n;
    } else {
      ++dropped;
    }
  };
  constexpr std::uint64_t kLow7 = 0x7F7F7F7F7F7F7F7Full;
  for (int v = 0; v < h; ++v) {
    row_start_[static_cast<std::size_t>(v)] = n;
    const std::uint8_t* row = map_.data() + static_cast<std::size_t>(v) * static_cast<std::size_t>(w);
    int start = 0;
    if (word_scan) {
      // Eight pixels at a time: XOR with the row shifted by one marks the bytes where the class
      // changes; each marked byte (a set high bit) is a run boundary. Reads stay inside map_'s
      // slack after the last row.
      for (int x = 1; x < w; x += 8) {
        std::uint64_t a, b;
        std::memcpy(&a, row + x, 8);
        std::memcpy(&b, row + x - 1, 8);
        const std::uint64_t d = a ^ b;
        std::uint64_t marks = (((d & kLow7) + kLow7) | d) & ~kLow7;
        if (w - x < 8) marks &= (1ull << (8 * (w - x))) - 1;
        while (marks != 0) {
          const int p = x + (lowest_bit(marks) >> 3);
          emit(start, p - 1, v, row[start]);
          start = p;
          marks &= marks - 1;
        }
      }
    } else {
      for (int x = 1; x < w; ++x)
        if (row[x] != row[x - 1]) {
          emit(start, x - 1, v, row[start]);
          start = x;
        }
    }
    emit(start, w - 1, v, row[start]);
  }
  row_start_[static_cast<std::size_t>(h)] = n;
  num_runs_ = n;
  runs_dropped_ = dropped;
}

int Segmenter::find_root(int i) {
  // Path halving; parents always point to lower indices, so the root is the component's first run.
  while (runs_[static_cast<std::size_t>(i)].region != i) {
    Run& r = runs_[static_cast<std::size_t>(i)];
    r.region = runs_[static_cast<std::size_t>(r.region)].region;
    i = r.region;
  }
  return i;
}

void Segmenter::connect_runs() {
  const bool class0 = params_.regions_for_class0;
  Run* runs = runs_.data();
  for (int v = 1; v < params_.height; ++v) {
    int a = row_start_[static_cast<std::size_t>(v - 1)];
    const int a_end = row_start_[static_cast<std::size_t>(v)];
    int b = a_end;
    const int b_end = row_start_[static_cast<std::size_t>(v + 1)];
    while (a < a_end && b < b_end) {
      const Run& ra = runs[a];
      Run& rb = runs[b];
      // Runs of two consecutive rows that share a column are 4-connected.
      if (ra.cls == rb.cls && (class0 || ra.cls != 0) && ra.x0 <= rb.x1 && rb.x0 <= ra.x1) {
        if (rb.region == b) {
          // First contact of b (a run of this row is still its own parent until then): adopt
          // a's root, no union needed.
          rb.region = find_root(a);
        } else {
          const int pa = find_root(a), pb = find_root(b);
          if (pa < pb)
            runs[pb].region = pa;
          else if (pb < pa)
            runs[pa].region = pb;
        }
      }
      // Advance whichever run ends first (both when they end together); branch-free, since on
      // a speckled frame the comparison is a coin toss for the predictor.
      const int ax1 = ra.x1, bx1 = rb.x1;
      a += static_cast<int>(ax1 <= bx1);
      b += static_cast<int>(bx1 <= ax1);
    }
  }
}

void Segmenter::extract_regions() {
  const bool class0 = params_.regions_for_class0;
  const int cap = params_.max_regions;
  int n = 0, dropped = 0;
  for (int i = 0; i < num_runs_; ++i) {
    Run& r = runs_[static_cast<std::size_t>(i)];
    if (r.cls == 0 && !class0) {
      r.region = -1;
      continue;
    }
    // The parent is an earlier run whose field already holds its component's region index.
    const int parent = r.region;
    int id;
    if (parent == i) {
      if (n >= cap) {
        ++dropped;
        r.region = -1;
        continue;
      }
      id = n++;
      Region& g = regions_[static_cast<std::size_t>(id)];
      g = Region{};
      g.cls = r.cls;
      g.x0 = r.x0;
      g.x1 = r.x1;
      g.y0 = g.y1 = r.y;
      g.first_run = i;
    } else {
      id = runs_[static_cast<std::size_t>(parent)].region;
      if (id < 0) {
        r.region = -1;
        continue;
      }
    }
    r.region = id;
    Region& g = regions_[static_cast<std::size_t>(id)];
    const int len = r.x1 - r.x0 + 1;
    g.area += len;
    g.x0 = std::min<int>(g.x0, r.x0);
    g.x1 = std::max<int>(g.x1, r.x1);
    g.y1 = r.y;  // runs come in raster order
    g.sum_x += static_cast<std::int64_t>(r.x0 + r.x1) * len / 2;
    g.sum_y += static_cast<std::int64_t>(r.y) * len;
  }
  for (int k = 0; k < n; ++k) {
    Region& g = regions_[static_cast<std::size_t>(k)];
    g.cx = static_cast<float>(static_cast<double>(g.sum_x) / g.area);
    g.cy = static_cast<float>(static_cast<double>(g.sum_y) / g.area);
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
  const bool merging = std::any_of(params_.merge_density.begin(), params_.merge_density.end(),
                                   [](float d) { return d > 0.0f; });
  // Density merging sees every region (fragments are what it joins); the area floor applies after.
  for (int pass = merging ? 0 : 1; pass < 2; ++pass) {
    int m = 0;
    for (int k = 0; k < num_regions_; ++k) {
      const Region& g = regions_[static_cast<std::size_t>(k)];
      if (g.merged_into >= 0) continue;
      if (pass == 1 && g.area < params_.min_area[g.cls]) continue;
      const std::uint32_t area = static_cast<std::uint32_t>(std::min(g.area, 0xFFFFFF));
      key_[static_cast<std::size_t>(m)] = (static_cast<std::uint32_t>(g.cls) << 24) | (0xFFFFFFu - area);
      order_[static_cast<std::size_t>(m)] = k;
      ++m;
    }
    sort_order(m);
    class_head_.fill(-1);
    class_count_.fill(0);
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
    if (pass == 0) merge_by_density();
  }
}

void Segmenter::merge_by_density() {
  const int cap = params_.merge_max_regions;
  for (int c = 0; c < kMaxClasses; ++c) {
    const float density = params_.merge_density[static_cast<std::size_t>(c)];
    if (density <= 0.0f) continue;
    // Largest first, as CMVision: each region absorbs later (smaller) ones while the joint bounding
    // box stays denser than the threshold; after a merge the scan restarts behind the grown region,
    // since it may now reach regions it missed. Only the first `cap` regions of the list take part.
    int position = 0;
    for (int p = class_head_[static_cast<std::size_t>(c)]; p >= 0 && position < cap;
         p = regions_[static_cast<std::size_t>(p)].next, ++position) {
      Region& gp = regions_[static_cast<std::size_t>(p)];
      int prev = p, q = gp.next, inner = position + 1;
      while (q >= 0 && inner < cap) {
        Region& gq = regions_[static_cast<std::size_t>(q)];
        const int x0 = std::min(gp.x0, gq.x0), y0 = std::min(gp.y0, gq.y0);
        const int x1 = std::max(gp.x1, gq.x1), y1 = std::max(gp.y1, gq.y1);
        const double box = static_cast<double>(x1 - x0 + 1) * static_cast<double>(y1 - y0 + 1);
        if (static_cast<double>(gp.area + gq.area) > static_cast<double>(density) * box) {
          gp.area += gq.area;
          gp.sum_x += gq.sum_x;
          gp.sum_y += gq.sum_y;
          gp.x0 = x0;
          gp.y0 = y0;
          gp.x1 = x1;
          gp.y1 = y1;
          regions_[static_cast<std::size_t>(prev)].next = gq.next;
          gq.merged_into = p;
          gq.next = -1;
          prev = p;
          q = gp.next;
          inner = position + 1;
        } else {
          prev = q;
          q = gq.next;
          ++inner;
        }
      }
      gp.cx = static_cast<float>(static_cast<double>(gp.sum_x) / gp.area);
      gp.cy = static_cast<float>(static_cast<double>(gp.sum_y) / gp.area);
    }
  }
}

}  // namespace cmdash

// Segmentation steps 2 and 3: run-length encoding of each row of the class map (the row's class
// changes found many pixels at a time), the optional noise filter, and the connection of each
// finished row to the row above (union-find over run indices with path halving).
#include <cstring>

#include "segmentation_steps.h"

#if defined(__SSE2__)
#include <emmintrin.h>
#define CMDASH_SEG_SSE2 1
#endif

namespace cmdash {
namespace seg_detail {
namespace {

bool little_endian() {
  const std::uint16_t one = 1;
  std::uint8_t first;
  std::memcpy(&first, &one, 1);
  return first == 1;
}

void scalar_boundaries(const std::uint8_t* row, int width, std::uint16_t* bits) {
  for (int x = 0; x < width; x += 16) {
    unsigned m = 0;
    const int n = width - x < 16 ? width - x : 16;
    for (int k = 0; k < n; ++k) m |= static_cast<unsigned>(row[x + k] != row[x + k - 1]) << k;
    bits[x >> 4] = static_cast<std::uint16_t>(m);
  }
}

// Eight pixels a step: XOR with the row shifted by one leaves a non-zero byte where the class
// changes; its high bit after the carry trick marks it, and a multiply gathers the eight marks.
void word_boundaries(const std::uint8_t* row, int width, std::uint16_t* bits) {
  constexpr std::uint64_t kLow7 = 0x7F7F7F7F7F7F7F7Full;
  for (int x = 0; x < width; x += 16) {
    unsigned m = 0;
    for (int half = 0; half < 2; ++half) {
      std::uint64_t a, b;
      std::memcpy(&a, row + x + 8 * half, 8);
      std::memcpy(&b, row + x + 8 * half - 1, 8);
      const std::uint64_t d = a ^ b;
      const std::uint64_t marks = ((((d & kLow7) + kLow7) | d) & ~kLow7) >> 7;  // bit 8k: byte k differs
      m |= static_cast<unsigned>((marks * 0x0102040810204080ull) >> 56) << (8 * half);
    }
    bits[x >> 4] = static_cast<std::uint16_t>(m);
  }
}

#if CMDASH_SEG_SSE2
void sse2_boundaries(const std::uint8_t* row, int width, std::uint16_t* bits) {
  for (int x = 0; x < width; x += 16) {
    const __m128i a = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + x));
    const __m128i b = _mm_loadu_si128(reinterpret_cast<const __m128i*>(row + x - 1));
    const int same = _mm_movemask_epi8(_mm_cmpeq_epi8(a, b));
    bits[x >> 4] = static_cast<std::uint16_t>(~same & 0xFFFF);
  }
}
#endif

}  // namespace

RunScan effective_scan(RunScan requested) {
  static const bool le = little_endian();
  if (requested == RunScan::Vector) {
#if CMDASH_SEG_SSE2
    return RunScan::Vector;
#else
    requested = RunScan::Word;
#endif
  }
  if (requested == RunScan::Word && !le) return RunScan::Scalar;
  return requested;
}

void row_boundaries(const std::uint8_t* row, int width, RunScan scan, std::uint16_t* bits) {
  switch (effective_scan(scan)) {
#if CMDASH_SEG_SSE2
    case RunScan::Vector: sse2_boundaries(row, width, bits); break;
#endif
    case RunScan::Word: word_boundaries(row, width, bits); break;
    default: scalar_boundaries(row, width, bits); break;
  }
  // Bits past the row are clear but for the end marker at `width`; bit 0 always starts a run.
  const int last = width >> 4;
  bits[last] = static_cast<std::uint16_t>((bits[last] & ((1u << (width & 15)) - 1u)) | (1u << (width & 15)));
  for (int k = last + 1; k < boundary_words(width); ++k) bits[k] = 0;
  bits[0] = static_cast<std::uint16_t>(bits[0] | 1u);
}

}  // namespace seg_detail

void Segmenter::encode_runs(bool connect) {
  const int w = params_.width, h = params_.height, cap = params_.max_runs;
  const RunScan scan = params_.run_scan;
  const bool noise = params_.noise.enabled;
  std::uint16_t* bits = bounds_.data();
  // The bits are read 64 at a time: one loop exit (a likely mispredicted branch) per 64 pixels.
  const int nwords = (w >> 6) + 1;
  Run* runs = runs_.data();
  int n = 0, dropped = 0;
  for (int v = 0; v < h; ++v) {
    row_start_[static_cast<std::size_t>(v)] = n;
    const std::uint8_t* row = map() + static_cast<std::size_t>(v) * static_cast<std::size_t>(w);
    seg_detail::row_boundaries(row, w, scan, bits);
    // Each set bit after the first ends the run begun at the previous one.
    int start = 0;
    for (int k = 0; k < nwords; ++k) {
      std::uint64_t m = seg_detail::bits64(bits + 4 * k);
      if (k == 0) m &= ~1ull;
      while (m != 0) {
        const int p = (k << 6) + seg_detail::lowest_bit(m);
        m &= m - 1;
        if (n < cap) {
          Run& r = runs[n];
          r.x0 = static_cast<std::uint16_t>(start);
          r.x1 = static_cast<std::uint16_t>(p - 1);
          r.y = static_cast<std::uint16_t>(v);
          r.cls = row[start];
          r.reserved = 0;
          r.region = n;  // union-find parent: itself
          ++n;
        } else {
          ++dropped;
        }
        start = p;
      }
    }
    const int begin = row_start_[static_cast<std::size_t>(v)];
    if (noise) filter_row_noise(begin, n, v);
    if (connect && v > 0) connect_rows(row_start_[static_cast<std::size_t>(v - 1)], begin, begin, n);
  }
  row_start_[static_cast<std::size_t>(h)] = n;
  num_runs_ = n;
  runs_dropped_ = dropped;
}

void Segmenter::filter_row_noise(int begin, int& end, int v) {
  const NoiseFilter& f = params_.noise;
  Run* runs = runs_.data();
  auto len = [&](int i) { return runs[i].x1 - runs[i].x0 + 1; };
  // 1. Bursts of tiny runs become background (`reserved` marks runs whose pixels change).
  for (int i = begin; i < end;) {
    if (len(i) > f.max_run) {
      ++i;
      continue;
    }
    int j = i;
    while (j < end && len(j) <= f.max_run) ++j;
    if (j - i >= f.min_burst)
      for (int k = i; k < j; ++k)
        if (runs[k].cls != 0) {
          runs[k].cls = 0;
          runs[k].reserved = 1;
        }
    i = j;
  }
  // 2. Neighbours of one class join (background beside dropped speckle), and a narrow background
  //    gap between two runs of one class is bridged.
  int out = begin;
  for (int k = begin; k < end; ++k) {
    const Run r = runs[k];
    if (out > begin && runs[out - 1].cls == r.cls) {
      runs[out - 1].x1 = r.x1;
      runs[out - 1].reserved = static_cast<std::uint8_t>(runs[out - 1].reserved | r.reserved);
      continue;
    }
    if (out - 1 > begin && r.cls != 0 && runs[out - 1].cls == 0 && runs[out - 2].cls == r.cls &&
        runs[out - 1].x1 - runs[out - 1].x0 + 1 <= f.max_gap) {
      Run& left = runs[out - 2];
      left.x1 = r.x1;
      left.reserved = 1;
      --out;
      continue;
    }
    runs[out] = r;
    runs[out].region = out;
    ++out;
  }
  end = out;
  // The class map follows the runs.
  std::uint8_t* row = map() + static_cast<std::size_t>(v) * static_cast<std::size_t>(params_.width);
  for (int k = begin; k < end; ++k)
    if (runs[k].reserved != 0) {
      std::memset(row + runs[k].x0, runs[k].cls, static_cast<std::size_t>(runs[k].x1 - runs[k].x0 + 1));
      runs[k].reserved = 0;
    }
}

int Segmenter::find_root(int i) {
  // Path halving; parents always point to lower indices, so the root is the component's first run.
  Run* runs = runs_.data();
  while (runs[i].region != i) {
    Run& r = runs[i];
    r.region = runs[r.region].region;
    i = r.region;
  }
  return i;
}

void Segmenter::connect_rows(int a, int a_end, int b, int b_end) {
  // The two rows are walked together; the current pair always shares a column (each row's runs
  // tile it from x = 0, and the run that ends first is the one replaced), checked anyway.
  const bool class0 = params_.regions_for_class0;
  Run* runs = runs_.data();
  while (a < a_end && b < b_end) {
    const Run& ra = runs[a];
    Run& rb = runs[b];
    const bool match = (ra.cls == rb.cls) & (class0 | (rb.cls != 0)) & (ra.x0 <= rb.x1) & (rb.x0 <= ra.x1);
    // First contact of b (it is still its own parent): a becomes its parent, without finding a's
    // root (path halving shortens the chain later). Selected without a branch: on speckle whether
    // two runs match is a coin toss for the predictor.
    const bool first = rb.region == b;
    const int adopt = -static_cast<int>(match & first);
    rb.region = (a & adopt) | (rb.region & ~adopt);
    if (match & !first) {
      // b already belongs to a component: join it with a's (the lower root stays the root, so a
      // component's root is its first run in raster order).
      const int pa = find_root(a), pb = find_root(b);
      if (pa < pb)
        runs[pb].region = pa;
      else if (pb < pa)
        runs[pa].region = pb;
    }
    const int ax1 = ra.x1, bx1 = rb.x1;
    a += static_cast<int>(ax1 <= bx1);
    b += static_cast<int>(bx1 <= ax1);
  }
}

}  // namespace cmdash

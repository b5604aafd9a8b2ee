// The segmentation's steps shared between its source files (not a public header).
#pragma once
#include <cstddef>
#include <cstdint>

#include "cmdash/colortable.h"
#include "cmdash/correction.h"
#include "cmdash/image.h"
#include "cmdash/segmentation.h"

namespace cmdash {
namespace seg_detail {

// Step 1: the class of every pixel of `img` into `map` (width x height, rows packed), through the
// correction when `c` is non-null (its radii already checked against its rows).
void classify_frame(const ImageView& img, const ColorTable& t, const ColorCorrection* c, std::uint8_t* map);

// Where a row's class changes: bit x of `bits` (16 bits a word, least significant first) is set
// when row[x] != row[x - 1], bit 0 always, and bit `width` too (the end of the last run); bits past
// `width` are clear. Reads row[-1] and up to 15 bytes past row[width - 1] (the caller's slack);
// `bits` holds boundary_words(width) words. Every `scan` gives the same bits.
void row_boundaries(const std::uint8_t* row, int width, RunScan scan, std::uint16_t* bits);

// The scan that `requested` runs on this build and host (Vector without SIMD is Word; Word on a
// big-endian host is Scalar).
RunScan effective_scan(RunScan requested);

// Index of the lowest set bit of x != 0.
inline int lowest_bit(std::uint64_t x) {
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

// The largest of n bytes (16 at a time where SSE2 is there: the radius check runs every frame).
std::uint8_t max_byte(const std::uint8_t* p, std::size_t n);

// Words of row_boundaries' output for a row of `width` pixels: whole 64-bit groups past the end
// marker, so it is read 64 bits at a time (bits64).
inline int boundary_words(int width) { return 4 * ((width >> 6) + 1); }

// Four 16-bit words of boundary bits as one 64-bit word, the first word lowest.
inline std::uint64_t bits64(const std::uint16_t* w) {
  return static_cast<std::uint64_t>(w[0]) | static_cast<std::uint64_t>(w[1]) << 16 |
         static_cast<std::uint64_t>(w[2]) << 32 | static_cast<std::uint64_t>(w[3]) << 48;
}

}  // namespace seg_detail
}  // namespace cmdash

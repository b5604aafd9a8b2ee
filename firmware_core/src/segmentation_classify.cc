// Segmentation step 1: every pixel's class through the colour table, fused with the chromatic
// correction when one is given (the frame is read once; no corrected frame is stored).
#include <cstring>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "segmentation_steps.h"

namespace cmdash {
namespace seg_detail {
namespace {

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

}  // namespace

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

std::uint8_t max_byte(const std::uint8_t* p, std::size_t n) {
  std::size_t i = 0;
  std::uint8_t m = 0;
#if defined(__SSE2__)
  __m128i acc = _mm_setzero_si128();
  for (; i + 16 <= n; i += 16) acc = _mm_max_epu8(acc, _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + i)));
  alignas(16) std::uint8_t lanes[16];
  _mm_store_si128(reinterpret_cast<__m128i*>(lanes), acc);
  for (std::uint8_t x : lanes) m = x > m ? x : m;
#endif
  for (; i < n; ++i) m = p[i] > m ? p[i] : m;
  return m;
}

}  // namespace seg_detail
}  // namespace cmdash

// Chromatic-distortion correction: four lookups per pixel (radius, then Y, U, V tables).
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

#include "cmdash/image.h"
#include "cmdash/table.h"

namespace cmdash {

// The correction for one image size. `radius` holds floor(r + 0.5) per pixel (H*W, row-major);
// `lut[c]` holds, for channel c in (Y, U, V), the corrected value at index radius * 256 + observed.
// Sized once at load; apply() allocates nothing.
struct ColorCorrection {
  int width = 0;
  int height = 0;
  int nradius = 0;
  std::vector<std::uint8_t> radius;
  std::vector<std::uint8_t> lut[3];

  bool loaded() const { return nradius > 0; }

  // Loads the radius table and the three correction tables from their file buffers. On any error,
  // nothing is kept (loaded() stays false) and the status says what was wrong; `which` (if given)
  // is set to the failing table: 0 radius, 1..3 the Y, U, V tables.
  TableStatus load(const std::uint8_t* radius_buf, std::size_t radius_len, const std::uint8_t* const lut_bufs[3],
                   const std::size_t lut_lens[3], int* which = nullptr);

  // Builds the same tables at boot from the 18 coefficients (per channel a0 a1 a2 b0 b1 b2, see
  // cmdash_tools/chroma/model.py), bit-identical to the tables Python writes.
  void build_from_coefficients(const double coeffs[18], int image_width, int image_height);

  // Corrects `in` into `out` (same size; out may alias in for in-place correction).
  void apply(const ImageView& in, const MutableImageView& out) const;
};

}  // namespace cmdash

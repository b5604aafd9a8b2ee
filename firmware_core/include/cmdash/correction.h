// Chromatic-distortion correction: four lookups per pixel (radius, then Y, U, V tables).
//
// The model (docs/chroma.md, cmdash_tools/chroma/model.py), per channel c in (Y, U, V):
//   observed - true = Radial_c(r) * Intensity_c(observed),
//   Radial_c(r) = a0 + a1 r + a2 r^2, Intensity_c(p) = b0 + b1 p + b2 p^2, Intensity_c(128) = 1,
// with r the integer pixel radius floor(hypot(u - (W-1)/2, v - (H-1)/2) + 0.5). The correction table
// of channel c holds, at [r][p], floor(p - Radial_c(r) * Intensity_c(p) + 0.5) clamped to [0, 255].
#pragma once
#include <cstddef>
#include <cstdint>
#include <vector>

#include "cmdash/image.h"
#include "cmdash/table.h"

namespace cmdash {

// The correction for one image size. `radius` holds floor(r + 0.5) per pixel (H*W, row-major);
// `lut[c]` holds, for channel c in (Y, U, V), the corrected value at index radius * 256 + observed.
// Sized once at load; apply() allocates nothing. Every radius entry is < nradius (load checks it).
struct ColorCorrection {
  int width = 0;
  int height = 0;
  int nradius = 0;
  std::vector<std::uint8_t> radius;
  std::vector<std::uint8_t> lut[3];

  bool loaded() const { return nradius > 0; }

  // Loads the radius table and the three correction tables from their file buffers. On any error,
  // nothing is kept (loaded() stays false, a previous correction is dropped) and the status says
  // what was wrong; `which` (if given) is set to the failing table: 0 radius, 1..3 the Y, U, V
  // tables, -1 on success. Rules beyond the container's: the radius table has dims (H, W, 1); the
  // three correction tables have dims (R, 256, 1) with the same R, and R > every radius entry
  // (all BadDimensions otherwise).
  TableStatus load(const std::uint8_t* radius_buf, std::size_t radius_len, const std::uint8_t* const lut_bufs[3],
                   const std::size_t lut_lens[3], int* which = nullptr);

  // Builds the same tables at boot from the 18 coefficients (per channel a0 a1 a2 b0 b1 b2, rows
  // Y, U, V; see cmdash_tools/chroma/model.py), bit-identical to the tables Python writes. Returns
  // false, keeping nothing, when the size is not positive, the image's largest radius exceeds
  // 255 (an 8-bit radius table cannot hold it), or a coefficient is not finite.
  bool build_from_coefficients(const double coeffs[18], int image_width, int image_height);

  // Corrects `in` into `out` (same size; out may alias in for in-place correction). Returns false,
  // writing nothing, when no correction is loaded, a view is null, has channels != 3, or its size
  // differs from the tables' width x height.
  bool apply(const ImageView& in, const MutableImageView& out) const;

  // Drops the tables (loaded() becomes false).
  void clear();
};

}  // namespace cmdash

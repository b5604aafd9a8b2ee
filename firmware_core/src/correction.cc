#include "cmdash/correction.h"

#include <cmath>
#include <cstring>

namespace cmdash {
namespace {

constexpr std::uint32_t kValues = 256;

// floor(v + 0.5) clamped to [0, 255], as NumPy's clip(floor(v + 0.5), 0, 255) gives it.
std::uint8_t round_clamp(double v) {
  const double f = std::floor(v + 0.5);
  if (!(f > 0.0)) return 0;  // also NaN, which finite coefficients never produce
  if (f >= 255.0) return 255;
  return static_cast<std::uint8_t>(f);
}

// One row of `n` pixels. Each pixel is read whole before it is written, so dst may equal src.
void correct_row(const std::uint8_t* src, std::uint8_t* dst, const std::uint8_t* rrow, int n,
                 const std::uint8_t* ly, const std::uint8_t* lu, const std::uint8_t* lv) {
  int u = 0;
  // Two pixels per step with all loads before the stores, so the lookups of both overlap.
  for (; u + 2 <= n; u += 2) {
    const std::size_t r0 = static_cast<std::size_t>(rrow[u]) * kValues;
    const std::size_t r1 = static_cast<std::size_t>(rrow[u + 1]) * kValues;
    const std::uint8_t y0 = ly[r0 + src[0]], u0 = lu[r0 + src[1]], v0 = lv[r0 + src[2]];
    const std::uint8_t y1 = ly[r1 + src[3]], u1 = lu[r1 + src[4]], v1 = lv[r1 + src[5]];
    dst[0] = y0; dst[1] = u0; dst[2] = v0;
    dst[3] = y1; dst[4] = u1; dst[5] = v1;
    src += 6;
    dst += 6;
  }
  for (; u < n; ++u) {
    const std::size_t r0 = static_cast<std::size_t>(rrow[u]) * kValues;
    const std::uint8_t y0 = ly[r0 + src[0]], u0 = lu[r0 + src[1]], v0 = lv[r0 + src[2]];
    dst[0] = y0; dst[1] = u0; dst[2] = v0;
    src += 3;
    dst += 3;
  }
}

}  // namespace

void ColorCorrection::clear() {
  width = height = nradius = 0;
  radius.clear();
  for (auto& l : lut) l.clear();
}

TableStatus ColorCorrection::load(const std::uint8_t* radius_buf, std::size_t radius_len,
                                  const std::uint8_t* const lut_bufs[3], const std::size_t lut_lens[3], int* which) {
  clear();
  if (which) *which = 0;
  TableHeader rh;
  const std::uint8_t* rp = nullptr;
  TableStatus s = parse_table(radius_buf, radius_len, TableKind::Radius, &rh, &rp);
  if (s != TableStatus::Ok) return s;
  if (rh.dims[2] != 1 || rh.dims[0] > 0x7FFFu || rh.dims[1] > 0x7FFFu) return TableStatus::BadDimensions;
  const std::size_t npix = static_cast<std::size_t>(rh.dims[0]) * rh.dims[1];
  std::uint32_t max_r = 0;
  for (std::size_t i = 0; i < npix; ++i) max_r = rp[i] > max_r ? rp[i] : max_r;

  const std::uint8_t* lp[3] = {nullptr, nullptr, nullptr};
  std::uint32_t rows = 0;
  for (int c = 0; c < 3; ++c) {
    if (which) *which = c + 1;
    TableHeader lh;
    s = parse_table(lut_bufs ? lut_bufs[c] : nullptr, lut_lens ? lut_lens[c] : 0, TableKind::Correction, &lh, &lp[c]);
    if (s != TableStatus::Ok) return s;
    if (lh.dims[1] != kValues || lh.dims[2] != 1 || lh.dims[0] > 256u) return TableStatus::BadDimensions;
    if (c == 0) rows = lh.dims[0];
    if (lh.dims[0] != rows) return TableStatus::BadDimensions;
    if (rows <= max_r) {
      if (which) *which = 0;  // the radius table names rows the correction tables do not have
      return TableStatus::BadDimensions;
    }
  }

  // Everything checked: only now keep the tables.
  height = static_cast<int>(rh.dims[0]);
  width = static_cast<int>(rh.dims[1]);
  radius.assign(rp, rp + npix);
  for (int c = 0; c < 3; ++c) lut[c].assign(lp[c], lp[c] + static_cast<std::size_t>(rows) * kValues);
  nradius = static_cast<int>(rows);
  if (which) *which = -1;
  return TableStatus::Ok;
}

bool ColorCorrection::build_from_coefficients(const double coeffs[18], int image_width, int image_height) {
  clear();
  if (coeffs == nullptr || image_width <= 0 || image_height <= 0 || image_width > 0x7FFF || image_height > 0x7FFF)
    return false;
  for (int i = 0; i < 18; ++i)
    if (!std::isfinite(coeffs[i])) return false;

  // The same expressions, in the same order, as chroma.model.radius_table and correction_table
  // (the library is compiled with -ffp-contract=off, so no fused multiply-add changes a rounding).
  const double cu = (image_width - 1) / 2.0;
  const double cv = (image_height - 1) / 2.0;
  const double rmax = std::floor(std::hypot(cu, cv) + 0.5);
  if (rmax > 255.0) return false;
  const std::size_t npix = static_cast<std::size_t>(image_width) * static_cast<std::size_t>(image_height);
  radius.resize(npix);
  int max_r = 0;
  for (int v = 0; v < image_height; ++v)
    for (int u = 0; u < image_width; ++u) {
      const double r = std::floor(std::hypot(static_cast<double>(u) - cu, static_cast<double>(v) - cv) + 0.5);
      const int ri = static_cast<int>(r);
      radius[static_cast<std::size_t>(v) * image_width + u] = static_cast<std::uint8_t>(ri);
      max_r = ri > max_r ? ri : max_r;
    }
  const int rows = max_r + 1;
  for (int c = 0; c < 3; ++c) {
    const double* k = coeffs + 6 * c;
    lut[c].resize(static_cast<std::size_t>(rows) * kValues);
    for (int ri = 0; ri < rows; ++ri) {
      const double r = static_cast<double>(ri);
      const double rad = k[0] + k[1] * r + k[2] * (r * r);
      for (std::uint32_t pi = 0; pi < kValues; ++pi) {
        const double p = static_cast<double>(pi);
        const double inten = k[3] + k[4] * p + k[5] * (p * p);
        lut[c][static_cast<std::size_t>(ri) * kValues + pi] = round_clamp(p - rad * inten);
      }
    }
  }
  width = image_width;
  height = image_height;
  nradius = rows;
  return true;
}

bool ColorCorrection::apply(const ImageView& in, const MutableImageView& out) const {
  if (!loaded() || in.data == nullptr || out.data == nullptr) return false;
  if (in.channels != 3 || out.channels != 3) return false;
  if (in.width != width || in.height != height || out.width != width || out.height != height) return false;
  // Everything the loop needs in locals: the byte stores may alias any byte in memory, members too,
  // so reading them inside the loop would reload them after every store.
  const std::uint8_t* const ly = lut[0].data();
  const std::uint8_t* const lu = lut[1].data();
  const std::uint8_t* const lv = lut[2].data();
  const std::uint8_t* const rad = radius.data();
  const int w = width, h = height;
  for (int v = 0; v < h; ++v)
    correct_row(in.row(v), out.row(v), rad + static_cast<std::size_t>(v) * w, w, ly, lu, lv);
  return true;
}

}  // namespace cmdash

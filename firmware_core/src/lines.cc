// The line detector: its buffers, the class map's preparation, and detect() composing the steps (docs/vision.md).
#include "lines_internal.h"

namespace cmdash {

const char* line_status_name(LineStatus s) {
  switch (s) {
    case LineStatus::Ok: return "ok";
    case LineStatus::NotInitialised: return "not initialised";
    case LineStatus::BadImage: return "class map has the wrong size or channel count";
    case LineStatus::BadClass: return "class index outside 0..255";
  }
  return "unknown";
}

bool projected_line_width(const Camera& cam, double u, double v, double tu, double tv, double width_mm,
                          double* width_px) {
  double gx, gy, hx, hy;
  if (!ground(cam, u, v, &gx, &gy)) return false;
  // The line's direction on the ground, from a nearby pixel along its image direction.
  if (!ground(cam, u + 2 * tu, v + 2 * tv, &hx, &hy)) {
    if (!ground(cam, u - 2 * tu, v - 2 * tv, &hx, &hy)) return false;
    hx = 2 * gx - hx;
    hy = 2 * gy - hy;
  }
  double dx = hx - gx, dy = hy - gy;
  const double len = len2(dx, dy);
  if (len < 1e-9) return false;
  dx /= len;
  dy /= len;
  const double h = 0.5 * width_mm;
  double u1, v1, u2, v2;
  if (!project_ground(cam, gx - dy * h, gy + dx * h, &u1, &v1)) return false;
  if (!project_ground(cam, gx + dy * h, gy - dx * h, &u2, &v2)) return false;
  *width_px = std::fabs(-(u2 - u1) * tv + (v2 - v1) * tu);
  return true;
}

LineDetector::LineDetector(const LineParams& params) : p_(params) {}
bool LineDetector::init(int width, int height) {
  if (width <= 0 || height <= 0 || width > 16000 || height > 16000) return false;
  width_ = width;
  height_ = height;
  stride_ = width + 2;
  const int npts = p_.max_points > 0 ? p_.max_points : width * height;
  code_.assign(static_cast<std::size_t>(stride_) * (height + 2), kVoid);
  visited_.assign(static_cast<std::size_t>(width) * height, 0);
  vmark_.assign(static_cast<std::size_t>(npts), 0);
  stack_.assign(static_cast<std::size_t>(2 * npts + 8), 0);
  points_.assign(static_cast<std::size_t>(npts), Point{0, 0, 0, 0});
  contours_.assign(static_cast<std::size_t>(std::max(p_.max_contours, 1)), Contour{0, 0});
  pieces_.assign(static_cast<std::size_t>(std::max(p_.max_pieces, 1)), Piece{});
  pairs_.assign(static_cast<std::size_t>(std::max(p_.max_pairs, 1)), Pair{});
  cands_.assign(static_cast<std::size_t>(std::max(p_.max_pairs, 1)), Cand{});
  arcs_.assign(static_cast<std::size_t>(std::max(p_.max_arcs, 1)), Arc{});
  lines_.assign(static_cast<std::size_t>(std::max(p_.max_lines, 1)), LinePercept{});
  lid_.assign(static_cast<std::size_t>(std::max(p_.max_lines, 1)), -1);
  lparent_.assign(static_cast<std::size_t>(std::max(p_.max_lines, 1)), -1);
  corners_.assign(static_cast<std::size_t>(std::max(p_.max_corners, 1)), CornerPercept{});
  row_lo_.assign(static_cast<std::size_t>(height), 0);
  row_hi_.assign(static_cast<std::size_t>(height), 0);
  pgeo_.assign(static_cast<std::size_t>(std::max(p_.max_pieces, 1)) * 4, 0.0);
  pvalid_.assign(static_cast<std::size_t>(std::max(p_.max_pieces, 1)), 0);
  pnorm_.assign(static_cast<std::size_t>(std::max(p_.max_pieces, 1)) * 2, 0.f);
  pnorm_ok_.assign(static_cast<std::size_t>(std::max(p_.max_pieces, 1)), 0);
  pbox_.assign(static_cast<std::size_t>(std::max(p_.max_pieces, 1)) * 3, 0.f);
  gpt_.assign(static_cast<std::size_t>(npts) * 2, 0.f);
  gsc_.assign(static_cast<std::size_t>(npts) * 4, 0.f);
  chains_.assign(static_cast<std::size_t>(std::max(p_.max_pieces, 1)), Chain{});
  ridge_.assign(static_cast<std::size_t>(width) * height, 0);
  tsamp_.assign(static_cast<std::size_t>(width) * height * 3, 0.f);
  slot_.assign(static_cast<std::size_t>(std::max(width, height) + 1) * 2 * (kMaxChainGap + 2), -8);
  tplane_.assign(static_cast<std::size_t>(width) * height, 0);
  colpk_.assign(static_cast<std::size_t>(width) * height, 0);
  col_n_.assign(static_cast<std::size_t>(width), 0);
  tflag_.assign(static_cast<std::size_t>(std::max(width, height) + 1), 0);
  tnext_.assign(static_cast<std::size_t>(width) * height, -1);
  tpts_.assign(static_cast<std::size_t>(std::max(width, height) + 8) * 3, 0.f);
  pw_.assign(static_cast<std::size_t>(std::max(p_.max_pairs, 1)) * 3, 0.f);
  return true;
}

void LineDetector::piece(int i, float out[5]) const {
  if (i < 0 || i >= n_pieces_) {
    for (int k = 0; k < 5; ++k) out[k] = 0;
    return;
  }
  const Piece& pc = pieces_[i];
  out[0] = static_cast<float>(pc.cx + pc.s0 * pc.tx);
  out[1] = static_cast<float>(pc.cy + pc.s0 * pc.ty);
  out[2] = static_cast<float>(pc.cx + pc.s1 * pc.tx);
  out[3] = static_cast<float>(pc.cy + pc.s1 * pc.ty);
  out[4] = static_cast<float>(pc.kind);
}

LineStatus LineDetector::prepare(const ImageView& cm, const LineClasses& cls, const Camera& cam) {
  const int green = cls.green, white = cls.white, unknown = cls.unknown;
  stats_ = LineStats();
  n_points_ = n_contours_ = n_pieces_ = n_pairs_ = n_cands_ = n_arcs_ = n_lines_ = n_corners_ = 0;
  circle_ = CirclePercept();
  paint_mm_ = p_.line_width_mm;
  if (!initialised()) return LineStatus::NotInitialised;
  if (cm.data == nullptr || cm.width != width_ || cm.height != height_ || cm.channels != 1 ||
      cm.stride < cm.width)
    return LineStatus::BadImage;
  if (green > 255 || white > 255 || unknown > 255) return LineStatus::BadClass;
  std::uint8_t lut[256];
  std::memset(lut, kOther, sizeof lut);
  if (unknown >= 0) lut[unknown] = kUnknown;
  if (green >= 0) lut[green] = kGreen;
  if (white >= 0 && white != green) lut[white] = kWhite;
  // Ground pixels: below the horizon by the margin. below_horizon is affine in (u, v), so each row's
  // ground pixels are one interval.
  std::memset(code_.data(), kVoid, code_.size());
  const double m = p_.horizon_margin_px;
  for (int v = 0; v < height_; ++v) {
    const double f0 = cam.below_horizon(0, v), f1 = cam.below_horizon(1, v);
    const double a = f1 - f0;
    int lo = 0, hi = 0;
    if (std::fabs(a) < 1e-9) {
      if (f0 >= m) hi = width_;
    } else {
      const double us = (m - f0) / a;
      if (a > 0) {
        lo = static_cast<int>(std::ceil(std::max(us, -1.0)));
        hi = width_;
      } else {
        hi = static_cast<int>(std::floor(std::min(us, static_cast<double>(width_)))) + 1;
      }
    }
    lo = std::clamp(lo, 0, width_);
    hi = std::clamp(hi, lo, width_);
    row_lo_[v] = static_cast<std::int16_t>(lo);
    row_hi_[v] = static_cast<std::int16_t>(hi);
    const std::uint8_t* src = cm.row(v);
    std::uint8_t* dst = &code_[static_cast<std::size_t>(v + 1) * stride_ + 1];
    for (int u = lo; u < hi; ++u) dst[u] = lut[src[u]];
  }
  return LineStatus::Ok;
}

LineStatus LineDetector::detect(const ImageView& classmap, const LineClasses& classes, const Camera& cam,
                                const ImageBox* occluders, int n_occluders, const ImageView* luma) {
  const LineStatus s = prepare(classmap, classes, cam);
  luma_ = nullptr;
  occ_ = occluders;
  n_occ_ = occluders != nullptr ? n_occluders : 0;
  if (s != LineStatus::Ok) return s;
  cm_ = classmap;
  cls_ = classes;
  if (luma != nullptr) {
    if (luma->data == nullptr || luma->width != width_ || luma->height != height_ || luma->channels < 1 ||
        luma->stride < static_cast<std::ptrdiff_t>(luma->width) * luma->channels)
      return LineStatus::BadImage;
    luma_ = luma;
  }
  if (classes.white < 0) return s;
  trace_contours();
  for (int c = 0; c < n_contours_; ++c) split_contour(c, cam);
  stats_.contours = n_contours_;
  stats_.points = n_points_;
  stats_.pieces = n_pieces_;
  for (int i = 0; i < n_pieces_; ++i) {
    stats_.straight += pieces_[i].kind == 0;
    stats_.curved += pieces_[i].kind == 1;
  }
  pair_pieces(cam);
  build_lines(cam, occluders, n_occluders);
  find_circle(cam);
  drop_ring_pieces(cam);
  find_corners(cam);
  add_x_corners(cam);
  split_hidden(cam, occluders, n_occluders);
  continue_past_robots(cam, occluders, n_occluders);
  return LineStatus::Ok;
}

LineStatus LineDetector::detect_from_borders(const ImageView& classmap, const LineClasses& classes,
                                             const Camera& cam, const BorderSegment* borders, int n,
                                             const ImageBox* occluders, int n_occluders) {
  const LineStatus s = prepare(classmap, classes, cam);
  luma_ = nullptr;
  occ_ = occluders;
  n_occ_ = occluders != nullptr ? n_occluders : 0;
  if (s != LineStatus::Ok) return s;
  const int cap = static_cast<int>(pieces_.size());
  for (int k = 0; k < n; ++k) {
    if (n_pieces_ >= cap) {
      stats_.overflow_pieces = true;
      break;
    }
    const BorderSegment& b = borders[k];
    double tx = b.u2 - b.u1, ty = b.v2 - b.v1;
    const double len = len2(tx, ty);
    if (!(len > 1e-6)) continue;
    tx /= len;
    ty /= len;
    Piece& pc = pieces_[n_pieces_++];
    pc.contour = -1;
    pc.i0 = pc.i1 = 0;
    pc.cx = 0.5 * (b.u1 + b.u2);
    pc.cy = 0.5 * (b.v1 + b.v2);
    pc.tx = tx;
    pc.ty = ty;
    pc.nx = ty;
    pc.ny = -tx;
    pc.c = pc.nx * pc.cx + pc.ny * pc.cy;
    pc.s0 = -0.5 * len;
    pc.s1 = 0.5 * len;
    pc.rms = 0;
    pc.kind = len >= p_.min_piece_px ? 0 : 3;
    measure_sides(pc);
    if (pc.voidf >= 0.5f) pc.kind = 2;
  }
  stats_.pieces = n_pieces_;
  for (int i = 0; i < n_pieces_; ++i) stats_.straight += pieces_[i].kind == 0;
  pair_pieces(cam);
  build_lines(cam, occluders, n_occluders);
  find_corners(cam);
  split_hidden(cam, occluders, n_occluders);
  continue_past_robots(cam, occluders, n_occluders);
  return LineStatus::Ok;
}

}  // namespace cmdash

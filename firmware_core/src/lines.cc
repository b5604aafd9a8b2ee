#include "cmdash/lines.h"

#include <algorithm>
#include <cmath>
#include <cstring>

namespace cmdash {

namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

// Pixel codes in the padded buffer.
constexpr std::uint8_t kVoid = 0, kWhite = 1, kGreen = 2, kOther = 3, kUnknown = 4;

// The most scanlines a thin-line chain may skip (LineParams::thin_max_gap is clamped to it).
constexpr int kMaxChainGap = 3;

// Crack directions: 0 +u, 1 +v, 2 -u, 3 -v. White is on the right-hand side of every traced crack
// (rotate the direction by +90 degrees in image coordinates, v down).
constexpr int kStepX[4] = {1, 0, -1, 0};
constexpr int kStepY[4] = {0, 1, 0, -1};
// The two pixels ahead of corner (i, j) heading d (corner (i, j) is pixel (i, j)'s top-left corner):
// front-left, which is also the outside pixel of the crack (i, j, d), and front-right, its white pixel.
constexpr int kFLx[4] = {0, 0, -1, -1}, kFLy[4] = {-1, 0, 0, -1};
constexpr int kFRx[4] = {0, -1, -1, 0}, kFRy[4] = {0, 0, -1, -1};
// Twice the crack's midpoint relative to (2i, 2j).
constexpr int kMidX[4] = {0, -1, -2, -1}, kMidY[4] = {-1, 0, -1, -2};

// sqrt(x^2 + y^2) without libm hypot's overflow care (slow, and the values here are small).
inline double len2(double x, double y) { return std::sqrt(x * x + y * y); }

// An unwrapped contour index (0 <= k <= 2n) into 0..n-1.
inline int wrap_index(int k, int n) { return k < n ? k : k < 2 * n ? k - n : k - 2 * n; }

struct Sums {
  double n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
  void add(double x, double y) {
    n += 1;
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
    syy += y * y;
  }
  void add(const Sums& o) {
    n += o.n;
    sx += o.sx;
    sy += o.sy;
    sxx += o.sxx;
    sxy += o.sxy;
    syy += o.syy;
  }
};

// Total-least-squares line of a point cloud: centroid, unit direction, RMS residual.
void fit_line(const Sums& s, double* mx, double* my, double* dx, double* dy, double* rms) {
  const double n = std::max(s.n, 1.0);
  *mx = s.sx / n;
  *my = s.sy / n;
  const double cxx = s.sxx / n - *mx * *mx, cxy = s.sxy / n - *mx * *my, cyy = s.syy / n - *my * *my;
  const double th = 0.5 * std::atan2(2 * cxy, cxx - cyy);
  *dx = std::cos(th);
  *dy = std::sin(th);
  const double h = 0.5 * (cxx + cyy), q = std::sqrt(0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy);
  *rms = std::sqrt(std::max(h - q, 0.0));
}

double angle_between(double ax, double ay, double bx, double by) {
  return std::atan2(ax * by - ay * bx, ax * bx + ay * by);
}

bool ground(const Camera& cam, double u, double v, double* x, double* y) { return cam.ground_point(u, v, x, y); }

// (u, v) inside box B grown by `margin` px on every side.
bool inside(const ImageBox& B, double u, double v, double margin = 0.0) {
  return u >= B.u0 - margin && u <= B.u1 + margin && v >= B.v0 - margin && v <= B.v1 + margin;
}

// (u, v) inside any of the n boxes (grown by `margin`).
bool inside_any(const ImageBox* boxes, int n, double u, double v, double margin = 0.0) {
  for (int q = 0; q < n; ++q)
    if (inside(boxes[q], u, v, margin)) return true;
  return false;
}

bool project_ground(const Camera& cam, double x, double y, double* u, double* v) {
  const double p[3] = {x, y, 0.0};
  return cam.project(p, u, v);
}

// End k of percept P at image point (u, v), with its ground point (P.has_robot cleared when off the ground).
void set_line_end(const Camera& cam, LinePercept& P, int k, double u, double v) {
  P.image[k][0] = static_cast<float>(u);
  P.image[k][1] = static_cast<float>(v);
  double x = 0, y = 0;
  if (!cam.ground_point(u, v, &x, &y)) P.has_robot = false;
  P.robot[k][0] = static_cast<float>(x);
  P.robot[k][1] = static_cast<float>(y);
}

}  // namespace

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

void LineDetector::trace_contours() {
  std::memset(visited_.data(), 0, visited_.size());
  const int cap = static_cast<int>(points_.size());
  const int ccap = static_cast<int>(contours_.size());
  std::ptrdiff_t off_fl[4], off_fr[4], off_step[4];
  for (int d = 0; d < 4; ++d) {
    off_fl[d] = static_cast<std::ptrdiff_t>(kFLy[d]) * stride_ + kFLx[d];
    off_fr[d] = static_cast<std::ptrdiff_t>(kFRy[d]) * stride_ + kFRx[d];
    off_step[d] = static_cast<std::ptrdiff_t>(kStepY[d]) * stride_ + kStepX[d];
  }
  for (int v = 0; v < height_; ++v) {
    const std::uint8_t* row = &code_[static_cast<std::size_t>(v + 1) * stride_ + 1];
    const std::uint8_t* up = row - stride_;
    for (int u = row_lo_[v]; u < row_hi_[v]; ++u) {
      if (row[u] != kWhite || up[u] == kWhite || visited_[static_cast<std::size_t>(v) * width_ + u]) continue;
      if (n_contours_ >= ccap) {
        stats_.overflow_contours = true;
        return;
      }
      // Follow the crack boundary with white on the right; a white pixel diagonal to the path joins
      // (8-connected white), so thin diagonal lines stay one region.
      const int begin = n_points_;
      int i = u, j = v, d = 0;
      std::size_t at = static_cast<std::size_t>(j + 1) * stride_ + (i + 1);  // pixel (i, j) in code_
      bool full = false;
      while (true) {
        if (n_points_ >= cap) {
          full = true;
          break;
        }
        points_[n_points_++] = Point{static_cast<std::int16_t>(2 * i + kMidX[d]),
                                     static_cast<std::int16_t>(2 * j + kMidY[d]), static_cast<std::uint8_t>(d),
                                     code_[at + off_fl[d]]};
        if (d == 0) visited_[static_cast<std::size_t>(j) * width_ + i] = 1;
        i += kStepX[d];
        j += kStepY[d];
        at += off_step[d];
        d = code_[at + off_fl[d]] == kWhite ? (d + 3) & 3 : code_[at + off_fr[d]] == kWhite ? d : (d + 1) & 3;
        if (i == u && j == v && d == 0) break;
      }
      if (full) {
        n_points_ = begin;
        stats_.overflow_points = true;
        return;
      }
      const int n = n_points_ - begin;
      if (n < p_.min_contour_edges) {
        n_points_ = begin;
        continue;
      }
      contours_[n_contours_++] = Contour{begin, n};
    }
  }
}

bool LineDetector::in_box(double u, double v) const { return inside_any(occ_, n_occ_, u, v, 0.5); }

void LineDetector::measure_sides(Piece& pc) const {
  // Samples beyond the outer border. Walking outwards (a white pixel of the border's jitter and unknown
  // mixed pixels at a thin line's edge are passed over), the first pixel that decides must be green and
  // so must the green_run_px - 1 pixels after it: carpet, not a speckle of green in a white-and-green mess
  // (or, inside a robot's box, two carpet pixels and then the robot's white: a leg beside the line).
  const double len = pc.s1 - pc.s0;
  const int ns = std::max(1, std::min(32, static_cast<int>(len)));
  int green = 0, voids = 0;
  for (int k = 0; k < ns; ++k) {
    const double s = pc.s0 + (k + 0.5) * len / ns;
    const double bx = pc.cx + s * pc.tx, by = pc.cy + s * pc.ty;
    int verdict = kOther;
    for (double o = 0.7; o <= p_.green_search_px + 1e-9; o += 1.0) {
      const std::uint8_t c = code_at(bx + o * pc.nx, by + o * pc.ny);
      if (c == kUnknown || (c == kWhite && o < 2.0)) continue;
      if (c == kGreen) {
        verdict = kGreen;
        for (int r = 1; r < p_.green_run_px && verdict == kGreen; ++r) {
          const double qx = bx + (o + r) * pc.nx, qy = by + (o + r) * pc.ny;
          const std::uint8_t c2 = code_at(qx, qy);
          if (c2 == kGreen || c2 == kVoid) continue;
          // Two carpet pixels and then a robot's white, in its box: the carpet runs up to a leg standing
          // beside the line (a line seen between legs), not into more white of a white object.
          if (r >= 2 && c2 == kWhite && in_box(qx, qy)) break;
          verdict = kOther;
        }
      } else if (c == kVoid) {
        verdict = kVoid;
      }
      break;
    }
    if (verdict == kGreen) ++green;
    if (verdict == kVoid) ++voids;
  }
  pc.voidf = static_cast<float>(voids) / static_cast<float>(ns);
  pc.green = ns > voids ? static_cast<float>(green) / static_cast<float>(ns - voids) : 0.f;
}

void LineDetector::split_contour(int ci, const Camera& cam) {
  const Contour& C = contours_[ci];
  const int n = C.n;
  Point* P = &points_[C.begin];
  // Initial split of the closed contour at its leftmost point and the point farthest from it. The
  // contour is rotated to start at the leftmost point, so that index ranges need no wrapping.
  {
    int lm = 0;
    for (int k = 1; k < n; ++k)
      if (P[k].x2 < P[lm].x2 || (P[k].x2 == P[lm].x2 && P[k].y2 < P[lm].y2)) lm = k;
    std::rotate(P, P + lm, P + n);
  }
  const int ia = 0;
  int ib = ia;
  long best = -1;
  for (int k = 0; k < n; ++k) {
    const long dx = P[k].x2 - P[ia].x2, dy = P[k].y2 - P[ia].y2;
    if (dx * dx + dy * dy > best) {
      best = dx * dx + dy * dy;
      ib = k;
    }
  }
  std::uint8_t* mark = &vmark_[C.begin];
  std::memset(mark, 0, static_cast<std::size_t>(n));
  mark[ia] = 1;
  mark[ib] = 1;
  auto at = [P, n](int k) -> const Point& { return P[k < n ? k : k - n]; };
  // Recursive splitting (Douglas-Peucker) with an explicit stack of unwrapped index ranges.
  const double tol2x = 2.0 * p_.split_tolerance_px;  // tolerance in doubled coordinates
  int sp = 0;
  stack_[sp++] = ia;
  stack_[sp++] = ib;
  stack_[sp++] = ib;
  stack_[sp++] = ia + n;
  const int scap = static_cast<int>(stack_.size()) - 4;
  while (sp > 0) {
    const int e = stack_[--sp], s = stack_[--sp];
    if (e - s < 2) continue;
    const Point& A = at(s);
    const Point& B = at(e);
    const int dx = B.x2 - A.x2, dy = B.y2 - A.y2;
    // Compare |cross| against tol * |AB| in integers of the doubled coordinates.
    long dmax = -1;
    int kmax = -1;
    if (dx != 0 || dy != 0) {
      for (int k = s + 1; k < e; ++k) {
        const Point& Q = P[k];
        const long cr = std::labs(static_cast<long>(Q.x2 - A.x2) * dy - static_cast<long>(Q.y2 - A.y2) * dx);
        if (cr > dmax) {
          dmax = cr;
          kmax = k;
        }
      }
    } else {
      for (int k = s + 1; k < e; ++k) {
        const long qx = P[k].x2 - A.x2, qy = P[k].y2 - A.y2;
        if (qx * qx + qy * qy > dmax) {
          dmax = qx * qx + qy * qy;
          kmax = k;
        }
      }
    }
    const double L = len2(dx, dy);
    const bool split = L > 0 ? static_cast<double>(dmax) > tol2x * L : static_cast<double>(dmax) > tol2x * tol2x;
    if (split && kmax > s && sp < scap) {
      mark[kmax] = 1;
      stack_[sp++] = s;
      stack_[sp++] = kmax;
      stack_[sp++] = kmax;
      stack_[sp++] = e;
    }
  }
  // Walk the polygon's edges from ia, merging neighbours that one straight line fits.
  const int first_piece = n_pieces_;
  const int pcap = static_cast<int>(pieces_.size());
  const double cos_merge = std::cos(p_.merge_angle_deg * kDeg);
  Sums cur;
  int cur0 = ia;
  double cdx = 0, cdy = 0;  // direction of the current run (first to last point)
  bool have = false;
  auto emit = [&](int i0, int i1, const Sums& s) {
    if (n_pieces_ >= pcap) {
      stats_.overflow_pieces = true;
      return;
    }
    Piece& pc = pieces_[n_pieces_];
    pc.contour = ci;
    pc.i0 = i0;
    pc.i1 = i1;
    double mx, my, tx, ty, rms;
    fit_line(s, &mx, &my, &tx, &ty, &rms);
    const Point& A = at(i0);
    const Point& B = at(i1);
    const double ax = 0.5 * A.x2, ay = 0.5 * A.y2, bx = 0.5 * B.x2, by = 0.5 * B.y2;
    if ((bx - ax) * tx + (by - ay) * ty < 0) {
      tx = -tx;
      ty = -ty;
    }
    pc.cx = mx;
    pc.cy = my;
    pc.tx = tx;
    pc.ty = ty;
    pc.nx = ty;
    pc.ny = -tx;
    pc.c = pc.nx * mx + pc.ny * my;
    pc.s0 = (ax - mx) * tx + (ay - my) * ty;
    pc.s1 = (bx - mx) * tx + (by - my) * ty;
    pc.rms = rms;
    pc.kind = (pc.s1 - pc.s0 >= p_.min_piece_px) ? 0 : 3;
    measure_sides(pc);
    if (pc.voidf >= 0.5f) pc.kind = 2;
    pvalid_[n_pieces_] = 0;
    ++n_pieces_;
  };
  int k = ia;
  const int end = ia + n;
  while (k < end) {
    int k2 = k + 1;
    while (k2 < end && !mark[k2]) ++k2;
    // The polygon edge [k, k2].
    Sums s;
    for (int q = k; q <= k2; ++q) s.add(0.5 * at(q).x2, 0.5 * at(q).y2);
    const double ex = at(k2).x2 - at(k).x2, ey = at(k2).y2 - at(k).y2;
    const double el = len2(ex, ey);
    bool merged = false;
    if (have && el > 1e-9) {
      const double cl = len2(cdx, cdy);
      const double cosang = cl > 1e-9 ? (cdx * ex + cdy * ey) / (cl * el) : -1;
      if (cosang >= cos_merge) {
        Sums m = cur;
        m.add(s);
        double mx, my, tx, ty, rms;
        fit_line(m, &mx, &my, &tx, &ty, &rms);
        if (rms <= p_.merge_rms_px) {
          cur = m;
          cdx = at(k2).x2 - at(cur0).x2;
          cdy = at(k2).y2 - at(cur0).y2;
          merged = true;
        }
      }
    }
    if (!merged) {
      if (have) emit(cur0, k, cur);
      cur = s;
      cur0 = k;
      cdx = ex;
      cdy = ey;
      have = true;
    }
    k = k2;
  }
  if (have) emit(cur0, end, cur);
  // The last piece may continue into the first one around the start point.
  if (n_pieces_ - first_piece >= 2) {
    Piece& F = pieces_[first_piece];
    Piece& Lp = pieces_[n_pieces_ - 1];
    if (F.tx * Lp.tx + F.ty * Lp.ty >= cos_merge) {
      Sums m;
      for (int q = Lp.i0; q <= F.i1 + n; ++q) m.add(0.5 * P[q % n].x2, 0.5 * P[q % n].y2);  // wraps twice
      double mx, my, tx, ty, rms;
      fit_line(m, &mx, &my, &tx, &ty, &rms);
      if (rms <= p_.merge_rms_px) {
        const int i0 = Lp.i0, i1 = F.i1 + n;
        // Drop both and emit the joined piece in the first one's place.
        n_pieces_ -= 1;
        const int keep = n_pieces_;
        for (int q = first_piece; q + 1 < keep; ++q) pieces_[q] = pieces_[q + 1];
        n_pieces_ = keep - 1;
        emit(i0, i1, m);
      }
    }
  }
  find_arcs(ci, first_piece, cam);
}

void LineDetector::find_arcs(int ci, int first_piece, const Camera& cam) {
  const int m = n_pieces_ - first_piece;
  if (m < 2) return;
  const Contour& C = contours_[ci];
  const int n = C.n;
  const double R = p_.circle_radius_mm, hw = 0.5 * p_.line_width_mm;
  const double rmin = (R - hw) * (1 - p_.circle_radius_tol), rmax = (R + hw) * (1 + p_.circle_radius_tol);
  const double maxr2 = p_.max_range_mm * p_.max_range_mm;
  // Ground ends of each piece.
  for (int q = 0; q < m; ++q) {
    const Piece& pc = pieces_[first_piece + q];
    double* g = &pgeo_[static_cast<std::size_t>(first_piece + q) * 4];
    const Point& A = pt(C, pc.i0);
    const Point& B = pt(C, pc.i1);
    bool ok = pc.kind != 2 && ground(cam, 0.5 * A.x2, 0.5 * A.y2, &g[0], &g[1]) &&
              ground(cam, 0.5 * B.x2, 0.5 * B.y2, &g[2], &g[3]);
    ok = ok && g[0] * g[0] + g[1] * g[1] < maxr2 && g[2] * g[2] + g[3] * g[3] < maxr2;
    pvalid_[first_piece + q] = ok ? 1 : 0;
  }
  // Turn on the ground at the junction after piece q (0 when the junction cannot be judged).
  auto gturn = [&](int q) -> double {
    const int a = first_piece + q, b = first_piece + (q + 1) % m;
    if (!pvalid_[a] || !pvalid_[b]) return 0;
    const double* ga = &pgeo_[static_cast<std::size_t>(a) * 4];
    const double* gb = &pgeo_[static_cast<std::size_t>(b) * 4];
    return angle_between(ga[2] - ga[0], ga[3] - ga[1], gb[2] - gb[0], gb[3] - gb[1]);
  };
  const double smooth_max = 50 * kDeg, smooth_min = 1 * kDeg;
  auto smooth = [&](double t) { return std::fabs(t) < smooth_max && std::fabs(t) > smooth_min; };
  // Start after a junction that is not smooth (else the contour is one closed run).
  int start = -1;
  for (int q = 0; q < m; ++q)
    if (!smooth(gturn(q))) {
      start = (q + 1) % m;
      break;
    }
  const bool closed = start < 0;
  if (closed) start = 0;
  int q = 0;
  while (q < m) {
    // A run of pieces joined by smooth junctions turning the same way.
    const int r0 = q;
    double sign = 0;
    while (q + 1 < m) {
      const double t = gturn((start + q) % m);
      if (!smooth(t)) break;
      if (sign != 0 && (t > 0) != (sign > 0)) break;
      sign = t;
      ++q;
    }
    const int r1 = q;  // run is pieces start+r0 .. start+r1
    ++q;
    if (r1 - r0 < 1) continue;
    const int pa = first_piece + (start + r0) % m, pb = first_piece + (start + r1) % m;
    int i0 = pieces_[pa].i0, i1 = pieces_[pb].i1;
    while (i1 <= i0) i1 += n;
    // Circle fit (algebraic, Kasa) on the ground, points centred for conditioning.
    const int cnt = i1 - i0 + 1;
    const int step = std::max(1, cnt / 96);
    double ox = 0, oy = 0;
    {
      const double* ga = &pgeo_[static_cast<std::size_t>(pa) * 4];
      ox = ga[0];
      oy = ga[1];
    }
    double sxx = 0, sxy = 0, syy = 0, sx = 0, sy = 0, sn = 0, sxz = 0, syz = 0, sz = 0;
    for (int k = i0; k <= i1; k += step) {
      const Point& Q = pt(C, k);
      double x, y;
      if (!ground(cam, 0.5 * Q.x2, 0.5 * Q.y2, &x, &y) || x * x + y * y > maxr2) continue;
      x -= ox;
      y -= oy;
      const double z = x * x + y * y;
      sxx += x * x;
      sxy += x * y;
      syy += y * y;
      sx += x;
      sy += y;
      sn += 1;
      sxz += x * z;
      syz += y * z;
      sz += z;
    }
    if (sn < 6) continue;
    // Solve [sxx sxy sx; sxy syy sy; sx sy sn] [D E F]' = -[sxz syz sz]'.
    const double a11 = sxx, a12 = sxy, a13 = sx, a22 = syy, a23 = sy, a33 = sn;
    const double det = a11 * (a22 * a33 - a23 * a23) - a12 * (a12 * a33 - a23 * a13) + a13 * (a12 * a23 - a22 * a13);
    if (std::fabs(det) < 1e-12) continue;
    const double b1 = -sxz, b2 = -syz, b3 = -sz;
    const double D = (b1 * (a22 * a33 - a23 * a23) - a12 * (b2 * a33 - a23 * b3) + a13 * (b2 * a23 - a22 * b3)) / det;
    const double E = (a11 * (b2 * a33 - a23 * b3) - b1 * (a12 * a33 - a23 * a13) + a13 * (a12 * b3 - b2 * a13)) / det;
    const double F = (a11 * (a22 * b3 - b2 * a23) - a12 * (a12 * b3 - b2 * a13) + b1 * (a12 * a23 - a22 * a13)) / det;
    const double gx = -D / 2, gy = -E / 2, r2 = gx * gx + gy * gy - F;
    if (r2 <= 0) continue;
    const double r = std::sqrt(r2);
    if (r < rmin || r > rmax) continue;
    double ss = 0, sc = 0;
    double e1x = 0, e1y = 0, e2x = 0, e2y = 0;
    bool have1 = false;
    for (int k = i0; k <= i1; k += step) {
      const Point& Q = pt(C, k);
      double x, y;
      if (!ground(cam, 0.5 * Q.x2, 0.5 * Q.y2, &x, &y) || x * x + y * y > maxr2) continue;
      const double dr = len2(x - ox - gx, y - oy - gy) - r;
      ss += dr * dr;
      sc += 1;
      if (!have1) {
        e1x = x;
        e1y = y;
        have1 = true;
      }
      e2x = x;
      e2y = y;
    }
    const double rms = std::sqrt(ss / std::max(sc, 1.0));
    if (rms > 0.12 * r) continue;
    {
      // An arc, not a straight border: a line fits the ground points much worse than the circle, and
      // the run bends visibly in the image (over 1.5 px from the chord of its ends).
      Sums gs;
      gs.n = sn;
      gs.sx = sx;
      gs.sy = sy;
      gs.sxx = sxx;
      gs.sxy = sxy;
      gs.syy = syy;
      double lmx, lmy, ltx, lty, lrms;
      fit_line(gs, &lmx, &lmy, &ltx, &lty, &lrms);
      if (lrms < 2.5 * rms) continue;
      const Point& A0 = pt(C, i0);
      const Point& A1 = pt(C, i1);
      const double cx0 = 0.5 * A0.x2, cy0 = 0.5 * A0.y2, cdx = 0.5 * (A1.x2 - A0.x2), cdy = 0.5 * (A1.y2 - A0.y2);
      const double cl = std::max(len2(cdx, cdy), 1e-9);
      double sag = 0;
      for (int k = i0; k <= i1; k += step) {
        const Point& Q = pt(C, k);
        sag = std::max(sag, std::fabs((0.5 * Q.x2 - cx0) * cdy - (0.5 * Q.y2 - cy0) * cdx) / cl);
      }
      if (sag < 1.5) continue;
    }
    const double cxg = gx + ox, cyg = gy + oy;
    const double span = std::fabs(angle_between(e1x - cxg, e1y - cyg, e2x - cxg, e2y - cyg));
    if (span < 40 * kDeg && !closed) continue;
    // Which side is white: the centre lies on the white side of the outer border only.
    const Piece& mid = pieces_[first_piece + (start + (r0 + r1) / 2) % m];
    double wx, wy, mx2, my2;
    const double pmx = mid.cx, pmy = mid.cy;
    bool inner = false;
    if (ground(cam, pmx, pmy, &mx2, &my2) && ground(cam, pmx - 2 * mid.nx, pmy - 2 * mid.ny, &wx, &wy))
      inner = (wx - mx2) * (cxg - mx2) + (wy - my2) * (cyg - my2) < 0;
    if (n_arcs_ >= static_cast<int>(arcs_.size())) {
      stats_.overflow_arcs = true;
      return;
    }
    Arc& A = arcs_[n_arcs_++];
    A.contour = ci;
    A.i0 = i0;
    A.i1 = i1;
    A.gx = cxg;
    A.gy = cyg;
    A.r = r;
    A.rms = rms;
    A.inner = inner;
    A.e1[0] = e1x;
    A.e1[1] = e1y;
    A.e2[0] = e2x;
    A.e2[1] = e2y;
    // Apex: the arc point farthest from the chord of its ends.
    double ux = e2x - e1x, uy = e2y - e1y;
    const double ul = std::max(len2(ux, uy), 1e-9);
    ux /= ul;
    uy /= ul;
    double best = -1;
    A.apex[0] = e1x;
    A.apex[1] = e1y;
    for (int k = i0; k <= i1; k += step) {
      const Point& Q = pt(C, k);
      double x, y;
      if (!ground(cam, 0.5 * Q.x2, 0.5 * Q.y2, &x, &y)) continue;
      const double dd = std::fabs((x - e1x) * uy - (y - e1y) * ux);
      if (dd > best) {
        best = dd;
        A.apex[0] = x;
        A.apex[1] = y;
      }
    }
    // Closed ends: the pieces either side are straight and meet the arc at a sharp ground corner.
    A.closed_ends = false;
    if (!closed && m >= 3) {
      const int before = (start + r0 - 1 + m) % m, after = (start + r1 + 1) % m;
      const Piece& Pb = pieces_[first_piece + before];
      const Piece& Pa = pieces_[first_piece + after];
      const double t0 = std::fabs(gturn(before)), t1 = std::fabs(gturn((start + r1) % m));
      A.closed_ends = Pb.kind == 0 && Pa.kind == 0 && t0 > 50 * kDeg && t0 < 135 * kDeg && t1 > 50 * kDeg &&
                      t1 < 135 * kDeg;
    }
    for (int k = r0; k <= r1; ++k) pieces_[first_piece + (start + k) % m].kind = 1;
    ++stats_.arcs;
  }
}

bool LineDetector::gap_bridgeable(double ax, double ay, double bx, double by) const {
  const double len = len2(bx - ax, by - ay);
  const int n = std::max(1, static_cast<int>(len));
  int bad = 0;
  for (int k = 0; k <= n; ++k) {
    const double t = static_cast<double>(k) / n;
    const std::uint8_t c = code_at(ax + t * (bx - ax), ay + t * (by - ay));
    if (c == kOther || c == kVoid) ++bad;
  }
  return bad == 0;
}

void LineDetector::pair_pieces(const Camera& cam) {
  const double cos_pair = std::cos(p_.pair_angle_deg * kDeg);
  const float gmin = static_cast<float>(p_.min_green_fraction);
  const int cap = static_cast<int>(pairs_.size());
  for (int a = 0; a < n_pieces_; ++a) {
    const Piece& A = pieces_[a];
    if (A.kind != 0 || A.green < gmin) continue;
    for (int b = a + 1; b < n_pieces_; ++b) {
      const Piece& B = pieces_[b];
      if (B.kind != 0 || B.green < gmin) continue;
      const double dot = A.tx * B.tx + A.ty * B.ty;
      if (dot > -cos_pair) continue;
      // B's extent on A's axis, and the overlap.
      const double b0 = (B.cx + B.s0 * B.tx - A.cx) * A.tx + (B.cy + B.s0 * B.ty - A.cy) * A.ty;
      const double b1 = (B.cx + B.s1 * B.tx - A.cx) * A.tx + (B.cy + B.s1 * B.ty - A.cy) * A.ty;
      const double lo = std::max(A.s0, std::min(b0, b1)), hi = std::min(A.s1, std::max(b0, b1));
      const double ov = hi - lo;
      const double lmin = std::min(A.s1 - A.s0, B.s1 - B.s0);
      if (ov < p_.min_overlap_px || ov < 0.25 * lmin) continue;
      // Widths across the white between them, at both ends and the middle of the overlap.
      double err = 0;
      bool ok = true;
      for (int e = 0; e < 3 && ok; ++e) {
        const double s = e == 0 ? lo : e == 1 ? hi : 0.5 * (lo + hi);
        const double px = A.cx + s * A.tx, py = A.cy + s * A.ty;
        const double d = B.c - (B.nx * px + B.ny * py);  // > 0: A lies on B's white side
        const double d2 = A.c - (A.nx * (px + d * B.nx) + A.ny * (py + d * B.ny));
        if (d <= 0 || d2 < -0.5) {
          ok = false;
          break;
        }
        double w;
        if (!projected_line_width(cam, px - 0.5 * d * A.nx, py - 0.5 * d * A.ny, A.tx, A.ty, p_.line_width_mm,
                                  &w)) {
          ok = false;
          break;
        }
        const double tol = std::max(p_.width_tolerance_px, p_.width_tolerance_rel * w);
        if (std::fabs(d - w) > tol) ok = false;
        if (e == 2) err = std::fabs(d - w) / std::max(w, 1.0);
      }
      if (!ok) continue;
      {
        // The white between the two borders is solid: a painted line, not white speckle on the carpet.
        const int ns = std::max(2, std::min(24, static_cast<int>(hi - lo)));
        int white = 0, total = 0;
        for (int k = 0; k < ns; ++k) {
          const double s = lo + (k + 0.5) * (hi - lo) / ns;
          const double px = A.cx + s * A.tx, py = A.cy + s * A.ty;
          const double d = B.c - (B.nx * px + B.ny * py);
          for (const double f : {0.5, 0.25, 0.75}) {
            if (f != 0.5 && d < 4) continue;
            const std::uint8_t cde = code_at(px - f * d * A.nx, py - f * d * A.ny);
            if (cde == kVoid) continue;  // out of view
            ++total;
            white += cde == kWhite;
          }
        }
        if (total == 0 || white < p_.min_interior_white * total) continue;
      }
      if (n_pairs_ >= cap) {
        stats_.overflow_pairs = true;
        break;
      }
      Pair& P = pairs_[n_pairs_++];
      P.a = a;
      P.b = b;
      P.lo = lo;
      P.hi = hi;
      P.score = err + (1 + dot) * 10;
    }
  }
  stats_.pairs = n_pairs_;
}

bool LineDetector::ridge_near(double u, double v) const {
  if (luma_ == nullptr) return false;
  const int x = static_cast<int>(std::lround(u)), y = static_cast<int>(std::lround(v));
  for (int yy = std::max(y - 1, 0); yy <= std::min(y + 1, height_ - 1); ++yy)
    for (int xx = std::max(x - 1, 0); xx <= std::min(x + 1, width_ - 1); ++xx)
      if (ridge_[static_cast<std::size_t>(yy) * width_ + xx]) return true;
  return false;
}

void LineDetector::thin_candidates(const Camera& cam, const ImageBox* occluders, int n_occluders) {
  // A line 1-2 px wide or less: the class map shows it broken or not at all (its pixels are mixed), but
  // the Y channel shows a ridge. Along every column (and row), a ridge sample is a local maximum of Y
  // standing out of the carpet's noise, with green (or unknown) carpet thin_background_px either side;
  // its integrated excess over the brighter side is the white-green contrast times the line's width along
  // the scan. Samples link across neighbouring scanlines into chains, split where they bend; a straight
  // run whose mean excess matches the line width projected there (between thin_excess_lo and _hi times)
  // is a line candidate, merged with the border pairs' candidates in build_lines.
  if (luma_ == nullptr || p_.thin_lines == 0) return;
  const ImageView& Y = *luma_;
  const int ch = Y.channels;
  std::memset(ridge_.data(), 0, ridge_.size());
  // One pass over the ground: Y laid out by rows and by columns (so that both scans below read memory in
  // order), each column's ground rows, the carpet's mean and noise (the mean absolute difference of
  // vertically adjacent green pixels, 2 sigma / sqrt(pi) for Gaussian noise), and the white pixels'
  // brightness (above the horizon white also labels walls and barriers, dim and unlit).
  std::uint8_t* yrows = &tplane_[0];
  double sg = 0, sd = 0;
  long ng = 0, nd = 0;
  int hist_all[256] = {0}, hist_rob[256] = {0};
  long nall = 0, nrob = 0;
  for (int v = 0; v < height_; ++v) {
    const std::uint8_t* cr = &code_[static_cast<std::size_t>(v + 1) * stride_ + 1];
    const std::uint8_t* yr = Y.row(v);
    const std::uint8_t* yn = v + 1 < height_ ? Y.row(v + 1) : yr;
    std::uint8_t* yrow = yrows + static_cast<std::size_t>(v) * width_;
    const int lo = row_lo_[v], hi = row_hi_[v];
    for (int u = lo; u < hi; ++u) {
      const std::uint8_t yy = yr[u * ch];
      yrow[u] = yy;
    }
    // The statistics from every other row (plenty of pixels; half the time).
    for (int u = lo; u < hi && (v & 1) == 0; ++u) {
      const std::uint8_t yy = yrow[u];
      if (cr[u] == kGreen) {
        sg += yy;
        ++ng;
        if (cr[u + stride_] == kGreen) {
          sd += std::abs(static_cast<int>(yy) - static_cast<int>(yn[u * ch]));
          ++nd;
        }
      } else if (cr[u] == kWhite) {
        if (inside_any(occluders, n_occluders, u, v)) {  // a robot's white, often in its own shade, is no paint
          ++hist_rob[yy];
          ++nrob;
          continue;
        }
        ++hist_all[yy];
        ++nall;
      }
    }
  }
  // The paint's brightness: the middle of the lines the border pairs found at least 2.5 px wide (pure
  // paint there), outside the robots' boxes. White also labels walls, barriers and robots, dim or shaded: without a wide line, the
  // brightest tenth of the ground's white pixels.
  int hline[256] = {0};
  long nl = 0;
  for (int i = 0; i < n_cands_; ++i) {
    const Cand& X = cands_[i];
    if (X.width < 2.5) continue;
    for (int k = 0; k < 8; ++k) {
      const double sk = X.s0 + (k + 0.5) * (X.s1 - X.s0) / 8;
      const double px = sk * X.tx + X.c * X.nx, py = sk * X.ty + X.c * X.ny;
      const int xi = static_cast<int>(std::lround(px)), yi = static_cast<int>(std::lround(py));
      if (xi < 0 || yi < 0 || xi >= width_ || yi >= height_ || code_at(px, py) != kWhite) continue;
      // Not on a robot: its white body and legs in their own shade are no paint.
      if (inside_any(occluders, n_occluders, xi, yi)) continue;
      ++hline[Y.row(yi)[xi * ch]];
      ++nl;
    }
  }
  // Last resort, when the ground shows no white but the robots': the brightest twentieth of theirs (the
  // lit tops of their white parts; their shaded undersides are as dark as the carpet).
  const int src = nl >= 8 ? 0 : nall >= 8 ? 1 : 2;
  const int* hw = src == 0 ? hline : src == 1 ? hist_all : hist_rob;
  const long nh = src == 0 ? nl : src == 1 ? nall : nrob;
  if (nh < 8 || ng < 8 || nd < 8) return;
  long acc = 0;
  int yw = 255;
  const int frac = src == 0 ? 2 : src == 1 ? 10 : 20;
  for (int k = 255; k >= 0; --k) {
    acc += hw[k];
    if (frac * acc >= nh) {
      yw = k;
      break;
    }
  }
  const double C = yw - sg / static_cast<double>(ng);
  const double sigma = sd / static_cast<double>(nd) * 0.8862;
  stats_.thin_contrast = static_cast<float>(C);
  stats_.thin_noise = static_cast<float>(sigma);
  if (C < 4.0 * sigma || C < 4.0) return;  // white hardly brighter than the noise: no width to measure
  const int cap = static_cast<int>(chains_.size());
  const int scap = static_cast<int>(tnext_.size());
  int n_chains = 0, n_samples = 0;
  // The peak is measured against the brighter of two noisy background samples.
  const double min_peak = std::max(p_.thin_min_peak * C, p_.thin_noise_k * 1.4142 * sigma);
  const double min_excess = std::max(p_.thin_min_excess * C, min_peak);
  const int min_peak_i = static_cast<int>(std::ceil(min_peak));
  const double max_excess = (p_.thin_max_width_px + 1.0) * C;
  auto carpet = [](std::uint8_t c) { return c == kGreen || c == kUnknown; };
  // Background samples B px either side of the peak: clear of a line up to about 2 (B - 1) px wide.
  const int B = std::clamp(p_.thin_background_px, 2, 4);
  // Column peaks, found row by row so that memory is read in order: for each column, the rows of its
  // peaks, increasing. Rows out of the ground hold stale Y; their codes (void) reject what they flag.
  const int H = height_, W = width_;
  for (int u = 0; u < W; ++u) col_n_[u] = 0;
  for (int v = B; v < H - B; ++v) {
    const std::uint8_t* r0 = yrows + static_cast<std::size_t>(v) * W;
    const std::uint8_t* rm1 = r0 - W;
    const std::uint8_t* rp1 = r0 + W;
    const std::uint8_t* rmb = r0 - static_cast<std::ptrdiff_t>(B) * W;
    const std::uint8_t* rpb = r0 + static_cast<std::ptrdiff_t>(B) * W;
    const int lo = row_lo_[v], hi = row_hi_[v];
    std::uint8_t* flag = &tflag_[0];
    for (int u = lo; u < hi; ++u) {
      const int y0 = r0[u];
      const int bgm = std::max(rmb[u], rpb[u]);
      flag[u] = static_cast<std::uint8_t>((y0 >= rm1[u]) & (y0 > rp1[u]) & (y0 - bgm >= min_peak_i));
    }
    for (int u = lo; u < hi; ++u) {
      if (!flag[u]) {
        std::uint64_t word;
        while (u + 8 < hi && (std::memcpy(&word, flag + u, 8), word == 0)) u += 8;
        if (!flag[u]) continue;
      }
      colpk_[static_cast<std::size_t>(u) * H + col_n_[u]++] = static_cast<std::int16_t>(v);
    }
  }
  // One peak at (scanline a, position b): checked, then linked to a chain.
  const int gap = std::clamp(p_.thin_max_gap, 0, kMaxChainGap), rows = gap + 2;  // slot_ rows in use
  auto peak = [&](int scan, int a, int b, int nb, const std::uint8_t* yp, std::ptrdiff_t ystep) {
    const std::ptrdiff_t cstep = scan == 0 ? stride_ : 1;
    const int bg = std::max(yp[-B * ystep], yp[B * ystep]);
    const int x = scan == 0 ? a : b, y = scan == 0 ? b : a;
    const std::uint8_t* cp = &code_[static_cast<std::size_t>(y + 1) * stride_ + (x + 1)];
    const std::uint8_t c0 = *cp;
    if (c0 != kWhite && !carpet(c0)) return;
    if (!carpet(cp[-B * cstep]) || !carpet(cp[B * cstep])) return;
    bool clear = true;
    for (int k = 1; k < B && clear; ++k)
      clear = cp[-k * cstep] != kOther && cp[k * cstep] != kOther && cp[-k * cstep] != kVoid &&
              cp[k * cstep] != kVoid;
    if (!clear) return;
    double e = 0, m = 0;
    for (int k = 1 - B; k < B; ++k) {
      const double ek = std::max(0, yp[k * ystep] - bg);
      e += ek;
      m += k * ek;
    }
    if (e < min_excess || e > max_excess) return;
    const double c = b + m / e;
    ridge_[static_cast<std::size_t>(y) * width_ + x] = 1;
    ++stats_.thin_ridges;
    // Chains that had a sample within 2 px of this one on the previous gap + 1 scanlines.
    int best = -1;
    double bestd = 1.0;
    const int bc = static_cast<int>(std::lround(c));
    for (int back = 1; back <= gap + 1 && a - back >= 0; ++back) {
      const int* row = &slot_[static_cast<std::size_t>((a - back) % rows) * 2 * (nb + 1)];
      for (int pb = std::max(bc - 2, 0); pb <= std::min(bc + 2, nb - 1); ++pb) {
        if (row[2 * pb + 1] != a - back) continue;
        const int ki = row[2 * pb];
        const Chain& K = chains_[ki];
        if (K.last_a == a) continue;
        const double slope =
            K.last_a > K.first_a ? (K.last_c - K.first_c) / static_cast<double>(K.last_a - K.first_a) : 0.0;
        const double d = std::fabs(c - (K.last_c + slope * (a - K.last_a)));
        if (d <= bestd) {
          bestd = d;
          best = ki;
        }
      }
    }
    if (best < 0) {
      if (n_chains >= cap) {
        stats_.overflow_pieces = true;
        return;
      }
      best = n_chains++;
      Chain& K = chains_[best];
      K = Chain{0, -1, -1, a, a, static_cast<float>(c), static_cast<float>(c), static_cast<std::uint8_t>(scan)};
    }
    {
      int* cell = &slot_[static_cast<std::size_t>(a % rows) * 2 * (nb + 1) + 2 * std::clamp(bc, 0, nb - 1)];
      cell[0] = best;
      cell[1] = a;
    }
    if (n_samples >= scap) {
      stats_.overflow_points = true;
      return;
    }
    Chain& K = chains_[best];
    const int si = n_samples++;
    tsamp_[3 * si] = static_cast<float>(scan == 0 ? a : c);
    tsamp_[3 * si + 1] = static_cast<float>(scan == 0 ? c : a);
    tsamp_[3 * si + 2] = static_cast<float>(e);
    tnext_[si] = -1;
    if (K.n == 0)
      K.head = si;
    else
      tnext_[K.tail] = si;
    K.tail = si;
    K.n += 1;
    K.last_a = a;
    K.last_c = static_cast<float>(c);
  };
  for (int scan = 0; scan < 2; ++scan) {
    const int na = scan == 0 ? W : H, nb = scan == 0 ? H : W;
    // A chain survives thin_max_gap scanlines without a sample (noise; a far line seen or rendered as
    // dashes of whole pixels); then it ends. slot_ holds (chain, scanline) pairs, so that stale
    // entries need no clearing.
    std::fill(slot_.begin(), slot_.end(), -8);
    for (int a = 0; a < na; ++a) {
      if (scan == 0) {
        const std::int16_t* pk = &colpk_[static_cast<std::size_t>(a) * H];
        for (int j = 0; j < col_n_[a]; ++j) peak(0, a, pk[j], nb, yrows + static_cast<std::size_t>(pk[j]) * W + a, W);
        continue;
      }
      const std::uint8_t* ys = yrows + static_cast<std::size_t>(a) * W;
      // The row's ground, B px in from its ends (the background samples are ground too).
      const int blo = row_lo_[a] + B, bhi = row_hi_[a] - B;
      // Peaks first, without branches (most of the carpet is noise; the compiler vectorises this).
      std::uint8_t* flag = &tflag_[0];
      for (int b = blo; b < bhi; ++b) {
        const int y0 = ys[b];
        const int bgm = std::max(ys[b - B], ys[b + B]);
        flag[b] = static_cast<std::uint8_t>((y0 >= ys[b - 1]) & (y0 > ys[b + 1]) & (y0 - bgm >= min_peak_i));
      }
      for (int b = blo; b < bhi; ++b) {
        if (!flag[b]) {
          // Skip runs of no peak a word at a time.
          std::uint64_t word;
          while (b + 8 < bhi && (std::memcpy(&word, flag + b, 8), word == 0)) b += 8;
          if (!flag[b]) continue;
        }
        peak(1, a, b, nb, ys + b, 1);
      }
    }
  }
  stats_.thin_chains = n_chains;
  float* q = tpts_.data();
  for (int i = 0; i < n_chains; ++i) {
    const Chain& K = chains_[i];
    if (K.n < p_.thin_min_samples) continue;
    // The chain's samples in order; split where they stray from the chord (a corner, a curve).
    int m = 0;
    for (int si = K.head; si >= 0 && m < static_cast<int>(tpts_.size()) / 3; si = tnext_[si], ++m)
      for (int k = 0; k < 3; ++k) q[3 * m + k] = tsamp_[3 * si + k];
    int sp = 0;
    stack_[sp++] = 0;
    stack_[sp++] = m - 1;
    while (sp >= 2) {
      const int j1 = stack_[--sp], j0 = stack_[--sp];
      if (j1 - j0 + 1 < p_.thin_min_samples) continue;
      const double dx = q[3 * j1] - q[3 * j0], dy = q[3 * j1 + 1] - q[3 * j0 + 1];
      const double dl = std::max(len2(dx, dy), 1e-9);
      double dmax = 0;
      int jm = -1;
      for (int j = j0 + 1; j < j1; ++j) {
        const double dd = std::fabs((q[3 * j] - q[3 * j0]) * dy - (q[3 * j + 1] - q[3 * j0 + 1]) * dx) / dl;
        if (dd > dmax) {
          dmax = dd;
          jm = j;
        }
      }
      if (dmax > p_.split_tolerance_px && jm > 0 && sp + 4 <= static_cast<int>(stack_.size())) {
        stack_[sp++] = j0;
        stack_[sp++] = jm;
        stack_[sp++] = jm;
        stack_[sp++] = j1;
        continue;
      }
      if (!thin_segment(cam, C, q + 3 * j0, j1 - j0 + 1, K.scan)) break;
    }
  }
}

bool LineDetector::seen_wide(const Camera& cam, double nx, double ny, double c, double s, double* w) const {
  const double tx = -ny, ty = nx;
  return projected_line_width(cam, s * tx + c * nx, s * ty + c * ny, tx, ty, p_.line_width_mm, w) &&
         *w >= p_.thin_min_width_px;
}

double LineDetector::wide_to(const Camera& cam, double nx, double ny, double c, double lo, double hi,
                             int iterations) const {
  for (int it = 0; it < iterations; ++it) {
    const double mid = 0.5 * (lo + hi);
    double w;
    (seen_wide(cam, nx, ny, c, mid, &w) ? lo : hi) = mid;
  }
  return lo;
}

bool LineDetector::thin_segment(const Camera& cam, double C, const float* q, int n, int scan) {
  // One straight run of ridge samples (x, y, excess) -> a line candidate, when it is solid, straight, and
  // as bright as a painted line of the projected width. False when the candidates are full.
  const int ia = scan == 0 ? 0 : 1;
  const double span = std::fabs(q[3 * (n - 1) + ia] - q[ia]) + 1;
  if (n < 0.7 * span) return true;
  Sums sm;
  double excess = 0;
  for (int j = 0; j < n; ++j) {
    sm.add(q[3 * j], q[3 * j + 1]);
    excess += q[3 * j + 2];
  }
  {
    double mx, my, tx, ty, rms;
    fit_line(sm, &mx, &my, &tx, &ty, &rms);
    if (rms > p_.thin_max_rms_px) return true;
    // Each scan sees the lines that cross it at under 45 degrees or so; the other scan sees the rest.
    const double along = scan == 0 ? std::fabs(tx) : std::fabs(ty);
    const double across = scan == 0 ? std::fabs(ty) : std::fabs(tx);
    if (across > 1.1 * along) return true;
    const double nx = ty, ny = -tx, cc = nx * mx + ny * my;
    // Ends: the first and last samples, half a pixel beyond.
    double s0 = tx * q[0] + ty * q[1], s1 = tx * q[3 * (n - 1)] + ty * q[3 * (n - 1) + 1];
    if (s0 > s1) std::swap(s0, s1);
    s0 -= 0.5;
    s1 += 0.5;
    auto width_at = [&](double sa, double* wa) { return seen_wide(cam, nx, ny, cc, sa, wa); };
    auto visible_to = [&](double lo, double hi, int iterations) { return wide_to(cam, nx, ny, cc, lo, hi, iterations); };
    double smid = tx * mx + ty * my;
    double w;
    if (!width_at(smid, &w)) {
      // The chain runs on past where the line gets too thin to count (its ridge may still show): keep the
      // part from the end that is wide enough, up to where it is not.
      double w0, w1;
      const bool ok0 = width_at(s0, &w0), ok1 = width_at(s1, &w1);
      if (ok0 == ok1) return true;  // neither end (or, oddly, both but not the middle)
      (ok0 ? s1 : s0) = visible_to(ok0 ? s0 : s1, smid, 10);
      smid = 0.5 * (s0 + s1);
      if (!width_at(smid, &w)) return true;
    }
    {
      // Where the line is projected under thin_min_width_px wide it is not seen reliably (the data
      // contract's visibility limit): the ends are clipped there.
      for (int e = 0; e < 2; ++e) {
        double& se = e == 0 ? s0 : s1;
        double we;
        if (!width_at(se, &we)) se = visible_to(smid, se, 8);
      }
    }
    if (s1 - s0 < 0.5 * p_.min_line_px) return true;
    const double wscan = w / std::max(along, 0.3);  // the width along the scan
    if (wscan > p_.thin_max_width_px) return true;
    const double ratio = excess / n / (C * wscan);
    if (ratio < p_.thin_excess_lo || ratio > p_.thin_excess_hi) return true;
    Cand* L = new_cand(nx, ny, cc, s0, s1);
    if (L == nullptr) return false;
    L->width = excess / n / C * along;
    L->wexp = w;
    L->green[0] = L->green[1] = 1.f;
    L->thin = 1;
    ++stats_.thin_candidates;
  }
  return true;
}

bool LineDetector::ring_partner(const Camera& cam, double gx, double gy, const Cand& X) const {
  // Whether a short, flat-looking thin piece X at ground point (gx, gy) is shown to be part of the centre
  // circle's ring: an arc traced nearby has it on its fitted circle, or the ring's other half is where
  // the camera puts it. Seen from afar the ring is a thin ellipse, its near and far halves two parallel
  // thin curves; with the piece as the far half (centre R nearer along the ray) or the near half (R
  // farther), the other half shows white or ridge samples at half of its judged points (in view, at least
  // 0.5 px wide, not hidden, not on X's own line nor on another line; at least 4 of them). Without such
  // evidence the piece is taken for the field line it looks like.
  const double R = p_.circle_radius_mm;
  // An arc of the ring traced nearby: the piece is on its fitted circle (within a quarter radius).
  for (int a = 0; a < n_arcs_; ++a)
    if (std::fabs(len2(gx - arcs_[a].gx, gy - arcs_[a].gy) - arcs_[a].r) < 0.25 * R) return true;
  const double cxr = cam.T[0][3], cyr = cam.T[1][3];
  double rx = gx - cxr, ry = gy - cyr;
  const double rl = len2(rx, ry);
  if (rl < 1e-6) return true;
  rx /= rl;
  ry /= rl;
  for (int hyp = 0; hyp < 2; ++hyp) {
    const double sgn = hyp == 0 ? -1.0 : 1.0;  // 0: the piece is the far half (centre nearer)
    const double ox = gx + sgn * R * rx, oy = gy + sgn * R * ry;
    int judged = 0, seen = 0;
    int flank_judged[2] = {0, 0}, flank_seen[2] = {0, 0};  // the outer samples either side (k <= -3, k >= 3)
    for (int k = -4; k <= 4; ++k) {
      // The other half: around the direction from the centre back towards the piece's opposite side.
      const double a = std::atan2(sgn * ry, sgn * rx) + k * (kPi / 12);
      const double px = ox + R * std::cos(a), py = oy + R * std::sin(a);
      double u, v;
      if (!project_ground(cam, px, py, &u, &v) || u < 0.5 || v < 0.5 || u > width_ - 1.5 || v > height_ - 1.5)
        continue;
      {
        // Too thin there to be seen (the visibility limit): not judged.
        const double h = 0.5 * p_.line_width_mm;
        double u1, v1, u2, v2;
        if (!project_ground(cam, ox + (R - h) * std::cos(a), oy + (R - h) * std::sin(a), &u1, &v1) ||
            !project_ground(cam, ox + (R + h) * std::cos(a), oy + (R + h) * std::sin(a), &u2, &v2) ||
            len2(u2 - u1, v2 - v1) < p_.thin_min_width_px)
          continue;
      }
      const int xi = static_cast<int>(std::lround(u)), yi = static_cast<int>(std::lround(v));
      bool white = false, other = false;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int xx = xi + dx, yy = yi + dy;
          if (xx < 0 || yy < 0 || xx >= width_ || yy >= height_) continue;
          const std::uint8_t c = code_at(xx, yy);
          white = white || c == kWhite || ridge_[static_cast<std::size_t>(yy) * width_ + xx] != 0;
          other = other || c == kOther || c == kVoid;
        }
      if (other && !white) continue;  // hidden: not judged
      // White on the piece's own line, where it goes on, or on another line explains nothing.
      if (std::fabs(X.nx * u + X.ny * v - X.c) < std::max(1.5, X.wexp + 1.0)) continue;
      bool explained = false;
      for (int j = 0; j < n_cands_ && !explained; ++j) {
        const Cand& Y = cands_[j];
        if (&Y == &X || !Y.alive) continue;
        const double t = Y.tx * u + Y.ty * v;
        explained = t > Y.s0 - 2.0 && t < Y.s1 + 2.0 &&
                    std::fabs(Y.nx * u + Y.ny * v - Y.c) < std::max(1.5, 0.5 * Y.wexp + 1.0);
      }
      if (explained) continue;
      ++judged;
      seen += white;
      if (k <= -3 || k >= 3) {
        ++flank_judged[k > 0];
        flank_seen[k > 0] += white;
      }
    }
    // Where the half's flanks are judged, each shows it: the half bends there, which a straight far line
    // lying along the half's middle does not.
    if (p_.ring_partner_flanks != 0 && flank_judged[0] > 0 && flank_judged[1] > 0 &&
        (flank_seen[0] == 0 || flank_seen[1] == 0))
      continue;
    if (judged >= 4 && 2 * seen >= judged) return true;
  }
  return false;
}

LineDetector::Cand* LineDetector::new_cand(double nx, double ny, double c, double s0, double s1) {
  if (n_cands_ >= static_cast<int>(cands_.size())) {
    stats_.overflow_lines = true;
    return nullptr;
  }
  Cand& L = cands_[n_cands_++];
  L.nx = nx;
  L.ny = ny;
  L.c = c;
  L.tx = -ny;
  L.ty = nx;
  L.s0 = s0;
  L.s1 = s1;
  L.weight = std::max(s1 - s0, 1.0);
  L.pieces = 1;
  L.thin = 0;
  L.alive = true;
  // The centre segment as a uniform mass of its length: joint fits weigh pieces by length.
  const double x0 = s0 * L.tx + c * nx, y0 = s0 * L.ty + c * ny;
  const double x1 = s1 * L.tx + c * nx, y1 = s1 * L.ty + c * ny;
  const double W = std::max(s1 - s0, 0.5), mxs = 0.5 * (x0 + x1), mys = 0.5 * (y0 + y1);
  const double dx = x1 - x0, dy = y1 - y0;
  L.sn = W;
  L.sx = W * mxs;
  L.sy = W * mys;
  L.sxx = W * (mxs * mxs + dx * dx / 12);
  L.sxy = W * (mxs * mys + dx * dy / 12);
  L.syy = W * (mys * mys + dy * dy / 12);
  return &L;
}

void LineDetector::edge_candidates(const Camera& cam) {
  // A line running out along the image edge shows one border: its other border lies beyond the edge.
  // Such a line is a straight border with carpet outside, in no accepted pair, with solid white inside
  // that reaches the image edge (not the horizon) within the projected line width but no nearer than
  // about half of it (the centre line is in view); its centre lies half the projected width inside the
  // border. Its white region borders no robot's or ball's colours (a robot's white leg or body cut by
  // the image edge looks the same), and it is outside the robots' boxes.
  const float gmin = static_cast<float>(p_.min_green_fraction);
  for (int a = 0; a < n_pieces_; ++a) {
    const Piece& A = pieces_[a];
    const double len = A.s1 - A.s0;
    if (A.kind != 0 || A.green < gmin || len < p_.min_line_px) continue;
    bool paired = false;
    for (int k = 0; k < n_pairs_ && !paired; ++k) paired = pairs_[k].score >= 0 && (pairs_[k].a == a || pairs_[k].b == a);
    if (paired) continue;
    const double mx = A.cx + 0.5 * (A.s0 + A.s1) * A.tx, my = A.cy + 0.5 * (A.s0 + A.s1) * A.ty;
    if (in_box(mx, my)) continue;
    double w;
    if (!projected_line_width(cam, mx, my, A.tx, A.ty, p_.line_width_mm, &w) ||
        !projected_line_width(cam, mx - 0.5 * w * A.nx, my - 0.5 * w * A.ny, A.tx, A.ty, p_.line_width_mm, &w))
      continue;
    if (w < p_.thin_max_width_px) continue;  // too thin to tell a cut line's white from a border's jitter
    const double reach = w + std::max(p_.width_tolerance_px, p_.width_tolerance_rel * w);
    const int ns = std::max(4, std::min(24, static_cast<int>(len)));
    int cut = 0, white = 0, total = 0;
    for (int k = 0; k < ns; ++k) {
      const double s = A.s0 + (k + 0.5) * len / ns;
      const double bx = A.cx + s * A.tx, by = A.cy + s * A.ty;
      for (double o = 0.5; o <= reach + 1e-9; o += 1.0) {
        const double px = bx - o * A.nx, py = by - o * A.ny;
        const std::uint8_t c = code_at(px, py);
        if (c == kVoid) {
          const bool beyond = px < -0.5 || py < -0.5 || px > width_ - 0.5 || py > height_ - 0.5;
          cut += beyond && o >= 0.5 * w - 1.0;
          break;
        }
        ++total;
        white += c == kWhite;
        if (c != kWhite && c != kUnknown) break;
      }
    }
    if (cut < 0.9 * ns || white < p_.min_interior_white * total) continue;
    {
      const Contour& K = contours_[A.contour];
      int other = 0;
      for (int q = 0; q < K.n; ++q) other += points_[K.begin + q].out == kOther;
      if (10 * other > K.n) continue;
    }
    // The centre line's middle in view (the truth of a line is where its centre line is seen).
    const double cu = mx - 0.5 * w * A.nx, cv = my - 0.5 * w * A.ny;
    if (cu < -0.5 || cv < -0.5 || cu > width_ - 0.5 || cv > height_ - 0.5) continue;
    const double e0 = (A.cx + A.s0 * A.tx) * (-A.ny) + (A.cy + A.s0 * A.ty) * A.nx;
    const double e1 = (A.cx + A.s1 * A.tx) * (-A.ny) + (A.cy + A.s1 * A.ty) * A.nx;
    Cand* L = new_cand(A.nx, A.ny, A.c - 0.5 * w, std::min(e0, e1), std::max(e0, e1));
    if (L == nullptr) return;
    L->width = w;
    L->wexp = w;
    L->green[0] = A.green;
    L->green[1] = 0.f;  // beyond the image edge
  }
}

void LineDetector::build_lines(const Camera& cam, const ImageBox* occluders, int n_occluders) {
  // Best pairs first; a border takes part in several pairs only over distinct stretches (a T's bar).
  std::sort(pairs_.begin(), pairs_.begin() + n_pairs_, [](const Pair& x, const Pair& y) { return x.score < y.score; });
  for (int k = 0; k < n_pairs_; ++k) {
    const Pair& P = pairs_[k];
    const Piece& A = pieces_[P.a];
    const Piece& B = pieces_[P.b];
    // Reject a pair whose stretch of A or B another accepted pair already uses.
    bool clash = false;
    for (int q = 0; q < k && !clash; ++q) {
      const Pair& Q = pairs_[q];
      if (Q.score < 0) continue;  // a rejected pair
      if (Q.a == P.a || Q.b == P.b || Q.a == P.b || Q.b == P.a) {
        const int shared = (Q.a == P.a || Q.b == P.a) ? P.a : P.b;
        const Piece& S = pieces_[shared];
        auto span_on = [&](const Pair& X, double* l, double* h) {
          // X's overlap mapped onto S's axis.
          const Piece& XA = pieces_[X.a];
          const double ax0 = XA.cx + X.lo * XA.tx, ay0 = XA.cy + X.lo * XA.ty;
          const double ax1 = XA.cx + X.hi * XA.tx, ay1 = XA.cy + X.hi * XA.ty;
          const double s0 = (ax0 - S.cx) * S.tx + (ay0 - S.cy) * S.ty;
          const double s1 = (ax1 - S.cx) * S.tx + (ay1 - S.cy) * S.ty;
          *l = std::min(s0, s1);
          *h = std::max(s0, s1);
        };
        double pl, ph, ql, qh;
        span_on(P, &pl, &ph);
        span_on(Q, &ql, &qh);
        const double ov = std::min(ph, qh) - std::max(pl, ql);
        if (ov > 0.25 * (ph - pl)) clash = true;
      }
    }
    if (clash) {
      pairs_[k].score = -1;
      continue;
    }
    double nx = A.nx - B.nx, ny = A.ny - B.ny;
    const double nl = len2(nx, ny);
    nx /= nl;
    ny /= nl;
    const double tx = -ny, ty = nx;
    // Each end: the mean of both borders' ends where they end together (a cap, a corner, the image
    // edge), else where the shorter one stops (a T's bar seen from the stem side).
    const double a0 = (A.cx + A.s0 * A.tx) * tx + (A.cy + A.s0 * A.ty) * ty;
    const double a1 = (A.cx + A.s1 * A.tx) * tx + (A.cy + A.s1 * A.ty) * ty;
    const double bh = (B.cx + B.s0 * B.tx) * tx + (B.cy + B.s0 * B.ty) * ty;
    const double bl = (B.cx + B.s1 * B.tx) * tx + (B.cy + B.s1 * B.ty) * ty;
    const double mx = A.cx + 0.5 * (P.lo + P.hi) * A.tx, my = A.cy + 0.5 * (P.lo + P.hi) * A.ty;
    const double d = B.c - (B.nx * mx + B.ny * my);
    double w = d;
    projected_line_width(cam, mx - 0.5 * d * A.nx, my - 0.5 * d * A.ny, A.tx, A.ty, p_.line_width_mm, &w);
    const double tol = w + 2.0;
    Cand* L = new_cand(nx, ny, (A.c - B.c) / nl, std::fabs(a0 - bl) <= tol ? 0.5 * (a0 + bl) : std::max(a0, bl),
                       std::fabs(a1 - bh) <= tol ? 0.5 * (a1 + bh) : std::min(a1, bh));
    if (L == nullptr) break;
    L->width = d;
    L->wexp = w;
    L->weight = std::max(P.hi - P.lo, 1.0);
    L->green[0] = A.green;
    L->green[1] = B.green;
  }
  if (p_.edge_lines != 0) edge_candidates(cam);
  thin_candidates(cam, occluders, n_occluders);
  stats_.line_candidates = n_cands_;
  // Merge collinear candidates: a line broken by a crossing, a T, a thin line's mixed pixels, or noise.
  // Two merge when one line fits both (all four ends near the joint least-squares line) and the gap
  // between them is small, or only green or unknown pixels lie in a longer gap.
  bool changed = true;
  while (changed) {
    changed = false;
    for (int i = 0; i < n_cands_; ++i) {
      if (!cands_[i].alive) continue;
      for (int j = i + 1; j < n_cands_; ++j) {
        Cand& X = cands_[i];
        Cand& Y = cands_[j];
        if (!Y.alive) continue;
        Sums m;
        m.n = X.sn + Y.sn;
        m.sx = X.sx + Y.sx;
        m.sy = X.sy + Y.sy;
        m.sxx = X.sxx + Y.sxx;
        m.sxy = X.sxy + Y.sxy;
        m.syy = X.syy + Y.syy;
        double mx, my, tx, ty, rms;
        fit_line(m, &mx, &my, &tx, &ty, &rms);
        if (tx * X.tx + ty * X.ty < 0) {
          tx = -tx;
          ty = -ty;
        }
        const double nx = ty, ny = -tx, cc = nx * mx + ny * my;
        double ex[4], ey[4];
        ex[0] = X.s0 * X.tx + X.c * X.nx;
        ey[0] = X.s0 * X.ty + X.c * X.ny;
        ex[1] = X.s1 * X.tx + X.c * X.nx;
        ey[1] = X.s1 * X.ty + X.c * X.ny;
        ex[2] = Y.s0 * Y.tx + Y.c * Y.nx;
        ey[2] = Y.s0 * Y.ty + Y.c * Y.ny;
        ex[3] = Y.s1 * Y.tx + Y.c * Y.nx;
        ey[3] = Y.s1 * Y.ty + Y.c * Y.ny;
        const double wmax = std::max(X.wexp, Y.wexp);
        const double tol = std::max(p_.line_merge_offset_px, 0.5 * wmax);
        bool near = true;
        double s[4];
        for (int k = 0; k < 4; ++k) {
          near = near && std::fabs(nx * ex[k] + ny * ey[k] - cc) <= tol;
          s[k] = tx * ex[k] + ty * ey[k];
        }
        if (!near) continue;
        {
          // A candidate shorter than the line is wide (a fragment of a junction, where borders of two
          // lines meet) joins only a line it runs along; else it would turn the joint fit.
          const Cand& S = X.s1 - X.s0 < Y.s1 - Y.s0 ? X : Y;
          if (S.s1 - S.s0 < S.wexp && std::fabs(X.tx * Y.tx + X.ty * Y.ty) < std::cos(p_.merge_angle_deg * kDeg))
            continue;
        }
        const double xlo = std::min(s[0], s[1]), xhi = std::max(s[0], s[1]);
        const double ylo = std::min(s[2], s[3]), yhi = std::max(s[2], s[3]);
        const double gap = std::max(ylo - xhi, xlo - yhi);
        if (gap > p_.line_merge_gap_widths * wmax + 4.0) {
          // A longer gap: bridged only when short on the ground and nothing but green or unknown is in it.
          const double g0 = ylo > xhi ? xhi : yhi, g1 = ylo > xhi ? ylo : xlo;
          const double ax = g0 * tx + cc * nx, ay = g0 * ty + cc * ny, bx = g1 * tx + cc * nx, by = g1 * ty + cc * ny;
          double gax, gay, gbx, gby;
          if (!ground(cam, ax, ay, &gax, &gay) || !ground(cam, bx, by, &gbx, &gby)) continue;
          if (len2(gbx - gax, gby - gay) > p_.line_merge_gap_mm) continue;
          if (!gap_bridgeable(ax, ay, bx, by)) continue;
        }
        const double wx = X.weight, wy = Y.weight;
        X.nx = nx;
        X.ny = ny;
        X.c = cc;
        X.tx = tx;
        X.ty = ty;
        X.s0 = std::min(xlo, ylo);
        X.s1 = std::max(xhi, yhi);
        X.sn = m.n;
        X.sx = m.sx;
        X.sy = m.sy;
        X.sxx = m.sxx;
        X.sxy = m.sxy;
        X.syy = m.syy;
        X.width = (wx * X.width + wy * Y.width) / (wx + wy);
        X.wexp = (wx * X.wexp + wy * Y.wexp) / (wx + wy);
        X.green[0] = std::min(X.green[0], Y.green[0]);
        X.green[1] = std::min(X.green[1], Y.green[1]);
        X.weight = wx + wy;
        X.pieces += Y.pieces;
        X.thin += Y.thin;
        Y.alive = false;
        changed = true;
      }
    }
  }
  // A merged line is checked again along its whole length: carpet on both sides and white along its
  // middle for most of it (collinear dashes of a far line pass; dashes of white speckle lined up by
  // chance do not). Where a robot or the ball stands beside it the carpet is hidden, not missing: those
  // samples are not judged (the line is cut where they hide its middle, step 11), unless they are most.
  for (int i = 0; i < n_cands_; ++i) {
    Cand& X = cands_[i];
    if (!X.alive || X.pieces < 2) continue;
    const double len = X.s1 - X.s0;
    const int ns = std::max(4, std::min(48, static_cast<int>(len)));
    // The line's half width along it: perspective changes it (a near line is many times wider at its
    // near end), so the measured mean is scaled by the projected width at each end, interpolated.
    double we[2] = {X.wexp, X.wexp};
    for (int e = 0; e < 2; ++e) {
      const double se = e == 0 ? X.s0 : X.s1;
      double w;
      if (projected_line_width(cam, se * X.tx + X.c * X.nx, se * X.ty + X.c * X.ny, X.tx, X.ty, p_.line_width_mm, &w))
        we[e] = w;
    }
    const double wscale = X.width / std::max(X.wexp, 0.5);
    int green[2] = {0, 0}, judged[2] = {0, 0}, hidden[2] = {0, 0}, white = 0;
    for (int k = 0; k < ns; ++k) {
      const double f = (k + 0.5) / ns, s = X.s0 + f * len;
      const double hwid = 0.5 * std::max(wscale * (we[0] + f * (we[1] - we[0])), 1.0);
      const double px = s * X.tx + X.c * X.nx, py = s * X.ty + X.c * X.ny;
      white += code_at(px, py) == kWhite || ridge_near(px, py);
      for (int side = 0; side < 2; ++side) {
        const double sg = side == 0 ? 1 : -1;
        for (double o = hwid + 0.2; o <= hwid + p_.green_search_px + 1e-9; o += 1.0) {
          const std::uint8_t cde = code_at(px + sg * o * X.nx, py + sg * o * X.ny);
          if (cde == kUnknown || (cde == kWhite && o < hwid + 1.5)) continue;
          if (cde == kVoid) break;
          // A robot or the ball standing beside the line hides the carpet there (inside a robot's box, its
          // white legs too: the same carpet-up-to-a-leg the border check allows, step 5).
          if (cde == kOther ||
              (cde == kWhite && in_box(px + sg * o * X.nx, py + sg * o * X.ny))) {
            ++hidden[side];
            break;
          }
          ++judged[side];
          bool run = cde == kGreen;
          for (int r = 1; r < p_.green_run_px && run; ++r) {
            const std::uint8_t c2 = code_at(px + sg * (o + r) * X.nx, py + sg * (o + r) * X.ny);
            run = c2 == kGreen || c2 == kVoid;
          }
          green[side] += run;
          break;
        }
      }
    }
    for (int side = 0; side < 2; ++side) {
      if (judged[side] > 0 && green[side] < p_.min_green_fraction * judged[side]) X.alive = false;
      if (2 * hidden[side] > ns) X.alive = false;  // mostly hidden: nothing to judge it by
    }
    if (white < 0.5 * ns) X.alive = false;
  }
  // Lines lying mostly inside a robot's box are its white legs and body.
  for (int i = 0; i < n_cands_ && n_occluders > 0; ++i) {
    Cand& X = cands_[i];
    if (!X.alive) continue;
    const int ns = 16;
    const double len = X.s1 - X.s0;
    for (int q = 0; q < n_occluders && X.alive; ++q) {
      // A leg is shorter than its robot is tall; a field line seen behind a robot usually crosses it.
      // Legs stand roughly upright in the image (within about 25 degrees: the camera's roll and the
      // legs' lean; a line at 55 degrees between them is no leg).
      const ImageBox& B = occluders[q];
      if (len > B.v1 - B.v0 + 1 || std::fabs(X.ty) < 0.9) continue;
      // A leg stands in its robot's box (the box holds the feet): a line running on below it is none.
      const double vlow = std::max(X.s0 * X.ty + X.c * X.ny, X.s1 * X.ty + X.c * X.ny);
      if (vlow > B.v1 + std::max(3.0, X.wexp)) continue;
      int n_in = 0;
      for (int k = 0; k < ns; ++k) {
        const double s = X.s0 + (k + 0.5) * len / ns;
        n_in += inside(B, s * X.tx + X.c * X.nx, s * X.ty + X.c * X.ny, 1.0);
      }
      if (n_in < p_.occluded_fraction * ns) continue;
      // A leg stands upright at one distance: it is as wide at its top as at its foot. A line on the
      // ground widens towards the camera as perspective says: when its two ends' white widths follow the
      // projected ones (a clear ratio of 1.5 or more), it is a line seen past the robot.
      double wp[2], wm[2];
      bool ok = true;
      for (int e = 0; e < 2 && ok; ++e) {
        const double se = e == 0 ? X.s0 + 0.15 * len : X.s1 - 0.15 * len;
        const double px = se * X.tx + X.c * X.nx, py = se * X.ty + X.c * X.ny;
        ok = projected_line_width(cam, px, py, X.tx, X.ty, p_.line_width_mm, &wp[e]);
        int run[2] = {0, 0};  // white from the centre line outwards, each side
        for (int side = 0; side < 2 && ok; ++side) {
          const double sg = side == 0 ? 1.0 : -1.0;
          while (run[side] < 64 &&
                 code_at(px + sg * (run[side] + 1) * X.nx, py + sg * (run[side] + 1) * X.ny) == kWhite)
            ++run[side];
        }
        wm[e] = run[0] + run[1] + 1.0;
      }
      if (ok) {
        const double rp = std::max(wp[0], wp[1]) / std::max(std::min(wp[0], wp[1]), 0.5);
        const double rm = (wp[0] > wp[1] ? wm[0] / std::max(wm[1], 1.0) : wm[1] / std::max(wm[0], 1.0));
        if (rp >= 1.5 && rm >= 1.0 + 0.6 * (rp - 1.0)) continue;
      }
      X.alive = false;
    }
  }
  for (int i = 0; i < n_cands_; ++i) {
    Cand& X = cands_[i];
    X.keep = 0;
    if (!X.alive) continue;
    {
      // Where the line is projected under thin_min_width_px wide it is not seen (the visibility limit;
      // an aliased far line still shows there as a row of whole pixels): an end beyond it is clipped
      // back to it, a line beyond it at both ends is dropped.
      double w;
      const bool w0 = seen_wide(cam, X.nx, X.ny, X.c, X.s0, &w), w1 = seen_wide(cam, X.nx, X.ny, X.c, X.s1, &w);
      if (!w0 && !w1) {
        X.alive = false;
        continue;
      }
      if (!w0) X.s0 = wide_to(cam, X.nx, X.ny, X.c, X.s1, X.s0, 10);
      if (!w1) X.s1 = wide_to(cam, X.nx, X.ny, X.c, X.s0, X.s1, 10);
    }
    // A line under a pixel wide needs more length to stand out from chance alignments of speckle.
    const double min_len = X.wexp < 1.0 ? p_.thin_line_length_factor * p_.min_line_px : p_.min_line_px;
    const double len = X.s1 - X.s0;
    if (len < min_len && (p_.min_collinear_px <= 0 || len < p_.min_collinear_px)) continue;
    if (len < X.wexp) continue;  // shorter than wide: a patch of white, not a piece of a line
    if (len < min_len) {
      // A short piece narrower than the visibility limit at both ends is too faint to count on.
      double w0 = 0, w1 = 0;
      projected_line_width(cam, X.s0 * X.tx + X.c * X.nx, X.s0 * X.ty + X.c * X.ny, X.tx, X.ty, p_.line_width_mm, &w0);
      projected_line_width(cam, X.s1 * X.tx + X.c * X.nx, X.s1 * X.ty + X.c * X.ny, X.tx, X.ty, p_.line_width_mm, &w1);
      if (std::max(w0, w1) < p_.thin_min_width_px) continue;
    }
    bool ringlike = false;
    if (X.thin == X.pieces) {
      // Made of thin runs alone: far away, where the centre circle's ring looks flat in the image too.
      // Shorter on the ground than the ring's outer diameter, it may be a piece of it.
      double gx0, gy0, gx1, gy1;
      const double dmin = p_.thin_min_ground_factor * 2 * (p_.circle_radius_mm + 0.5 * p_.line_width_mm);
      ringlike = !ground(cam, X.s0 * X.tx + X.c * X.nx, X.s0 * X.ty + X.c * X.ny, &gx0, &gy0) ||
                 !ground(cam, X.s1 * X.tx + X.c * X.nx, X.s1 * X.ty + X.c * X.ny, &gx1, &gy1) ||
                 (len2(gx1 - gx0, gy1 - gy0) < dmin &&
                  (p_.thin_ring_partner == 0 || ring_partner(cam, 0.5 * (gx0 + gx1), 0.5 * (gy0 + gy1), X)));
    }
    // A possible ring piece is kept only as the continuation of a line (no field line is tangent to the
    // ring, so a ring piece is never collinear with one), never alone nor as a corner's arm.
    X.keep = ringlike ? 4 : len >= min_len ? 1 : 2;
  }
  // A short line is kept when it continues a line long enough alone: on its centre line (both ends
  // within the merge tolerance), in its direction. It is a piece of that line seen past an occluder (a
  // robot's legs) that the merge could not bridge; speckle lined up with a real line by chance is rare.
  const double cos_merge = std::cos(p_.merge_angle_deg * kPi / 180.0);
  for (int i = 0; i < n_cands_; ++i) {
    Cand& X = cands_[i];
    if (X.keep != 2 && X.keep != 4) continue;
    const bool ringlike = X.keep == 4;
    X.keep = 0;
    const double ex[2] = {X.s0 * X.tx + X.c * X.nx, X.s1 * X.tx + X.c * X.nx};
    const double ey[2] = {X.s0 * X.ty + X.c * X.ny, X.s1 * X.ty + X.c * X.ny};
    for (int j = 0; j < n_cands_; ++j) {
      const Cand& Y = cands_[j];
      if (Y.keep != 1 || std::fabs(X.tx * Y.tx + X.ty * Y.ty) < cos_merge) continue;
      const double tol = std::max(p_.line_merge_offset_px, 0.5 * std::max(X.wexp, Y.wexp));
      if (std::fabs(Y.nx * ex[0] + Y.ny * ey[0] - Y.c) <= tol && std::fabs(Y.nx * ex[1] + Y.ny * ey[1] - Y.c) <= tol) {
        X.keep = 3;
        X.parent = j;
        break;
      }
    }
    if (X.keep == 0 && !ringlike && p_.short_corner_lines != 0) {
      // ...or when it makes a field corner with one (an L's or T's short arm, cut by the image edge or
      // seen end-on): a right angle on the ground, the centre lines meeting at an end of at least one of
      // them and within reach of the other, on white.
      double gx0, gy0, gx1, gy1;
      if (!ground(cam, ex[0], ey[0], &gx0, &gy0) || !ground(cam, ex[1], ey[1], &gx1, &gy1)) continue;
      const double ang_tol = p_.corner_ground_angle_tol_deg * kDeg;
      for (int j = 0; j < n_cands_ && X.keep == 0; ++j) {
        const Cand& Y = cands_[j];
        if (Y.keep != 1) continue;
        const double fx[2] = {Y.s0 * Y.tx + Y.c * Y.nx, Y.s1 * Y.tx + Y.c * Y.nx};
        const double fy[2] = {Y.s0 * Y.ty + Y.c * Y.ny, Y.s1 * Y.ty + Y.c * Y.ny};
        double hx0, hy0, hx1, hy1;
        if (!ground(cam, fx[0], fy[0], &hx0, &hy0) || !ground(cam, fx[1], fy[1], &hx1, &hy1)) continue;
        const double ga = std::fabs(angle_between(gx1 - gx0, gy1 - gy0, hx1 - hx0, hy1 - hy0));
        if (std::fabs(ga - kPi / 2) > ang_tol) continue;
        // Where the other's centre line crosses each, along its own axis.
        const double den = X.tx * Y.ty - X.ty * Y.tx;
        if (std::fabs(den) < 0.1) continue;
        // Intersection p with nX . p = cX and nY . p = cY.
        const double det = X.nx * Y.ny - X.ny * Y.nx;
        const double px = (X.c * Y.ny - Y.c * X.ny) / det, py = (X.nx * Y.c - Y.nx * X.c) / det;
        if (px < -0.5 || py < -0.5 || px > width_ - 0.5 || py > height_ - 0.5) continue;
        const double sin_img = std::fabs(den);
        auto where = [&](const Cand& L, const Cand& O) {
          const double t = px * L.tx + py * L.ty;
          const double over = std::max(p_.corner_end_px, L.wexp + 1.0);
          const double shortd = over + 2.0 * O.wexp / std::max(sin_img, 0.25) + 2.0;
          if (t < L.s0 - shortd || t > L.s1 + shortd) return -1;
          return t <= L.s0 + over || t >= L.s1 - over ? 0 : 1;
        };
        const int wx = where(X, Y), wy = where(Y, X);
        if (wx < 0 || wy < 0 || (wx == 1 && wy == 1)) continue;
        bool white = false;
        for (int dy = -1; dy <= 1 && !white; ++dy)
          for (int dx = -1; dx <= 1 && !white; ++dx) white = code_at(px + dx, py + dy) == kWhite;
        if (white) {
          X.keep = 3;
          X.parent = j;
        }
      }
    }
    if (X.keep == 0 && !ringlike && p_.short_occluded_lines != 0 && X.thin < X.pieces) {
      // ...or when a line the border pairs saw ends at a robot the robot stage found: it comes out from
      // under the robot's box (one end in it, the other out), or just past one end, on its centre line, a
      // pixel of the robot (neither white, carpet nor void) in its box. The line goes on under the robot;
      // its visible stub is what there is. Without the robots' boxes no stub is kept for this.
      const double reach = std::max(3.0, X.wexp + 1.0);
      for (int e = 0; e < 2 && X.keep == 0; ++e) {
        const double sgn = e == 0 ? -1.0 : 1.0;
        int hit = 0;
        // The stub comes out from under the robot: this end in its box, the other out of it.
        for (int q = 0; q < n_occluders && hit == 0; ++q)
          hit = inside(occluders[q], ex[e], ey[e], 1.0) && !inside(occluders[q], ex[1 - e], ey[1 - e], 1.0);
        for (double r = 1.0; r <= reach && hit == 0; r += 1.0) {
          const double px = ex[e] + sgn * r * X.tx, py = ey[e] + sgn * r * X.ty;
          if (code_at(px, py) != kOther) continue;
          hit = inside_any(occluders, n_occluders, px, py, 1.0);
        }
        if (hit) X.keep = 3, X.parent = -1;
      }
    }
  }
  const int lcap = static_cast<int>(lines_.size());
  for (int i = 0; i < n_cands_; ++i) {
    const Cand& X = cands_[i];
    if (X.keep != 1 && X.keep != 3) continue;
    if (n_lines_ >= lcap) {
      stats_.overflow_lines = true;
      break;
    }
    lid_[n_lines_] = i;
    lparent_[n_lines_] = X.keep == 3 ? X.parent : -1;
    LinePercept& L = lines_[n_lines_++];
    const double e[2][2] = {{X.s0 * X.tx + X.c * X.nx, X.s0 * X.ty + X.c * X.ny},
                            {X.s1 * X.tx + X.c * X.nx, X.s1 * X.ty + X.c * X.ny}};
    L.has_robot = true;
    for (int k = 0; k < 2; ++k) set_line_end(cam, L, k, e[k][0], e[k][1]);
    L.width_px = static_cast<float>(X.width);
    L.expected_width_px = static_cast<float>(X.wexp);
    L.green[0] = X.green[0];
    L.green[1] = X.green[1];
    L.pieces = X.pieces;
  }
}

void LineDetector::find_corners(const Camera& cam) {
  const int cap = static_cast<int>(corners_.size());
  const double ang_tol = p_.corner_ground_angle_tol_deg * kDeg;
  for (int i = 0; i < n_lines_; ++i) {
    for (int j = i + 1; j < n_lines_; ++j) {
      LinePercept& A = lines_[i];
      LinePercept& B = lines_[j];
      if (!A.has_robot || !B.has_robot) continue;
      // Right angle on the ground.
      const double ax = A.robot[1][0] - A.robot[0][0], ay = A.robot[1][1] - A.robot[0][1];
      const double bx = B.robot[1][0] - B.robot[0][0], by = B.robot[1][1] - B.robot[0][1];
      const double ga = std::fabs(angle_between(ax, ay, bx, by));
      if (std::fabs(ga - kPi / 2) > ang_tol) continue;
      // Intersection of the centre lines in the image.
      const double p1x = A.image[0][0], p1y = A.image[0][1], d1x = A.image[1][0] - p1x, d1y = A.image[1][1] - p1y;
      const double p2x = B.image[0][0], p2y = B.image[0][1], d2x = B.image[1][0] - p2x, d2y = B.image[1][1] - p2y;
      const double den = d1x * d2y - d1y * d2x;
      const double l1 = len2(d1x, d1y), l2 = len2(d2x, d2y);
      if (std::fabs(den) < 0.1 * l1 * l2) continue;  // under ~6 degrees apart in the image
      const double ta = ((p2x - p1x) * d2y - (p2y - p1y) * d2x) / den;
      const double tb = ((p2x - p1x) * d1y - (p2y - p1y) * d1x) / den;
      const double X = p1x + ta * d1x, Y = p1y + ta * d1y;
      if (X < -0.5 || Y < -0.5 || X > width_ - 0.5 || Y > height_ - 0.5) continue;
      // Where the intersection falls on each segment: at an end, inside, or beyond. A segment may stop
      // short of the junction by about twice the other line's width seen at this angle (the inner border
      // ends first, and the blob where the arms merge is no border at all), and overshoot it by about
      // its own width.
      const double sin_img = std::fabs(den) / (l1 * l2);
      auto where = [&](double t, double len, double wown, double wother, int* end) {
        const double over = std::max(p_.corner_end_px, wown + 1.0) / std::max(len, 1e-9);
        const double shortf =
            (std::max(p_.corner_end_px, wown + 1.0) + 2.0 * wother / std::max(sin_img, 0.25) + 2.0) /
            std::max(len, 1e-9);
        if (t < -shortf || t > 1 + shortf) return -1;  // beyond: the lines do not meet in view
        if (t <= over) {
          *end = 0;
          return 0;
        }
        if (t >= 1 - over) {
          *end = 1;
          return 0;
        }
        return 1;  // inside
      };
      int ea = -1, eb = -1;
      const int wa = where(ta, l1, A.expected_width_px, B.expected_width_px, &ea);
      const int wb = where(tb, l2, B.expected_width_px, A.expected_width_px, &eb);
      if (wa < 0 || wb < 0 || (wa == 1 && wb == 1)) continue;
      // The junction itself is white (a thin line's crossing may sit beside it by a pixel).
      bool white = false;
      for (int dy = -1; dy <= 1 && !white; ++dy)
        for (int dx = -1; dx <= 1 && !white; ++dx) white = code_at(X + dx, Y + dy) == kWhite;
      if (!white) continue;
      double gx, gy;
      if (!ground(cam, X, Y, &gx, &gy)) continue;
      bool dup = false;
      for (int k = 0; k < n_corners_ && !dup; ++k)
        dup = len2(corners_[k].image[0] - X, corners_[k].image[1] - Y) < 4.0;
      if (dup) continue;
      if (n_corners_ >= cap) {
        stats_.overflow_corners = true;
        return;
      }
      CornerPercept& K = corners_[n_corners_++];
      K.image[0] = static_cast<float>(X);
      K.image[1] = static_cast<float>(Y);
      K.robot[0] = static_cast<float>(gx);
      K.robot[1] = static_cast<float>(gy);
      K.has_robot = true;
      auto arm = [&](const LinePercept& L, int end, double* ux, double* uy) {
        // From the corner towards the segment's far end, on the ground.
        const double fx = L.robot[1 - end][0] - gx, fy = L.robot[1 - end][1] - gy;
        const double fl = std::max(len2(fx, fy), 1e-9);
        *ux = fx / fl;
        *uy = fy / fl;
      };
      auto snap = [&](LinePercept& L, int end) {
        L.image[end][0] = static_cast<float>(X);
        L.image[end][1] = static_cast<float>(Y);
        L.robot[end][0] = static_cast<float>(gx);
        L.robot[end][1] = static_cast<float>(gy);
      };
      if (wa == 0 && wb == 0) {
        double ux, uy, vx, vy;
        arm(A, ea, &ux, &uy);
        arm(B, eb, &vx, &vy);
        K.type = 'L';
        K.heading = static_cast<float>(std::atan2(uy + vy, ux + vx));
        K.line_a = i;
        K.line_b = j;
        snap(A, ea);
        snap(B, eb);
      } else {
        const bool a_stem = wa == 0;
        LinePercept& S = a_stem ? A : B;
        const int es = a_stem ? ea : eb;
        double ux, uy;
        arm(S, es, &ux, &uy);
        K.type = 'T';
        K.heading = static_cast<float>(std::atan2(uy, ux));
        K.line_a = a_stem ? j : i;  // bar
        K.line_b = a_stem ? i : j;  // stem
        snap(S, es);
      }
    }
  }
}

namespace {

// The pixel quantisation (+-0.5 px) as a ground distance (mm) along the unit ground direction (rx, ry) at
// ground point (px, py): depth and lateral scales of a camera at ground position (ox, oy), height h.
double ground_sigma(double px, double py, double rx, double ry, double ox, double oy, double h, double f) {
  const double vx = px - ox, vy = py - oy;
  const double rho2 = vx * vx + vy * vy, rho = std::sqrt(std::max(rho2, 1.0));
  const double along = (rx * vx + ry * vy) / rho;
  const double sd = 0.5 * (rho2 + h * h) / (f * std::max(h, 1.0));
  const double sl = 0.5 * std::sqrt(rho2 + h * h) / f;
  return std::sqrt(along * along * sd * sd + (1 - along * along) * sl * sl + 25.0);
}

}  // namespace

int LineDetector::circle_evidence(const Camera& cam, double cx, double cy, double heading, bool split,
                                  int counts[2][6], int* in_view) const {
  // counts[half]: [0] ring samples seen (in the image, at least min_ring_px wide, not hidden by
  // another object), [1] white ones, [2] judged inside, [3] green inside, [4] judged outside,
  // [5] green outside. A robot or the ball in front of the ring hides a sample: it is neither for nor
  // against. Without `split` everything goes to half 0. `in_view`: samples in the image at least half
  // a pixel wide (the data contract's "visible").
  const double R = p_.circle_radius_mm, hw = 0.5 * p_.line_width_mm;
  for (int s = 0; s < 2; ++s)
    for (int k = 0; k < 6; ++k) counts[s][k] = 0;
  int total = 0, view = 0;
  const int K = 72;
  for (int k = 0; k < K; ++k) {
    const double phi = 2 * kPi * k / K, cs = std::cos(phi), sn = std::sin(phi);
    double u, v, ui, vi, uo, vo;
    if (!project_ground(cam, cx + R * cs, cy + R * sn, &u, &v)) continue;
    if (!project_ground(cam, cx + (R - hw) * cs, cy + (R - hw) * sn, &ui, &vi)) continue;
    if (!project_ground(cam, cx + (R + hw) * cs, cy + (R + hw) * sn, &uo, &vo)) continue;
    if (u < 0 || v < 0 || u > width_ - 1 || v > height_ - 1) continue;
    const std::uint8_t c0 = code_at(u, v);
    if (c0 == kVoid) continue;
    double ex = uo - ui, ey = vo - vi;
    const double w = len2(ex, ey);
    if (c0 == kOther) continue;  // hidden by a robot or the ball
    if (w >= 0.5) ++view;
    if (w < p_.circle_min_ring_px) continue;
    if (u < 0.5 || v < 0.5 || u > width_ - 1.5 || v > height_ - 1.5) continue;
    ex /= w;
    ey /= w;
    const int half = split ? (std::sin(phi - heading) >= 0 ? 0 : 1) : 0;
    int* cnt = counts[half];
    ++cnt[0];
    ++total;
    bool white = false;
    for (const double o : {0.0, -0.5, 0.5}) white = white || code_at(u + o * ex, v + o * ey) == kWhite;
    if (white) ++cnt[1];
    const std::uint8_t ci = code_at(ui - 1.5 * ex, vi - 1.5 * ey), co = code_at(uo + 1.5 * ex, vo + 1.5 * ey);
    if (ci != kOther && ci != kVoid) {
      ++cnt[2];
      cnt[3] += ci == kGreen;
    }
    if (co != kOther && co != kVoid) {
      ++cnt[4];
      cnt[5] += co == kGreen;
    }
  }
  if (in_view) *in_view = view;
  return total;
}

bool LineDetector::refine_circle(const Camera& cam, double* cx, double* cy) const {
  // Known radii: inner borders (green towards the centre) at R - w/2, outer ones at R + w/2. Weighted
  // Gauss-Newton on the ground, each point weighted by its pixel quantisation seen on the ground.
  const double R = p_.circle_radius_mm, hw = 0.5 * p_.line_width_mm;
  (void)cam;
  for (int it = 0; it < 4; ++it) {
    double a11 = 0, a12 = 0, a22 = 0, b1 = 0, b2 = 0;
    int used = 0;
    for (int q = 0; q < n_pieces_; ++q) {
      const Piece& pc = pieces_[q];
      if (pc.kind == 2 || pc.contour < 0 || !pnorm_ok_[q]) continue;
      // Skip pieces whose ground extent cannot reach the ring.
      const float* bb = &pbox_[3 * q];
      const double dc = len2(bb[0] - *cx, bb[1] - *cy);
      if (dc + bb[2] < R - hw - 120 || dc - bb[2] > R + hw + 120) continue;
      const Contour& C = contours_[pc.contour];
      const double gnx = pnorm_[2 * q], gny = pnorm_[2 * q + 1];
      for (int k = pc.i0; k < pc.i1; ++k) {
        const int idx = C.begin + wrap_index(k, C.n);
        const float px = gpt_[2 * idx], py = gpt_[2 * idx + 1];
        if (!(px == px)) continue;  // NaN: not on the ground
        double rx = px - *cx, ry = py - *cy;
        const double d = len2(rx, ry);
        if (d < 1e-6) continue;
        rx /= d;
        ry /= d;
        const double side = gnx * rx + gny * ry;
        if (std::fabs(side) < 0.5) continue;
        const double e = d - (side < 0 ? R - hw : R + hw);
        const float* g = &gsc_[4 * idx];
        const double along = rx * g[0] + ry * g[1];
        const double s2 = along * along * g[2] + (1 - along * along) * g[3] + 25.0;
        if (e * e > (it == 0 ? 9 * s2 + 3600.0 : 9 * s2 + 400.0)) continue;
        const double w = 1.0 / s2;
        a11 += w * rx * rx;
        a12 += w * rx * ry;
        a22 += w * ry * ry;
        b1 += w * e * rx;
        b2 += w * e * ry;
        ++used;
      }
    }
    if (used < 8) return false;
    const double det = a11 * a22 - a12 * a12;
    if (det <= 1e-12 * (a11 + a22) * (a11 + a22)) return false;  // the points constrain one direction only
    const double dx = (a22 * b1 - a12 * b2) / det, dy = (a11 * b2 - a12 * b1) / det;
    *cx += dx;
    *cy += dy;
    if (len2(dx, dy) < 0.5) break;
  }
  return true;
}

void LineDetector::find_circle(const Camera& cam) {
  const double R = p_.circle_radius_mm, hw = 0.5 * p_.line_width_mm, Rin = R - hw;
  // 1. Hypotheses for the centre (ground, robot frame): from two half-disc triangles (the report's
  // construction: each half-disc's boundary gives its two ends on the halfway line and its apex), and
  // from every arc alone (its border's known radius from its middle towards its fitted centre).
  constexpr int kMaxHyp = 16;
  double hx[kMaxHyp], hy[kMaxHyp];
  int nh = 0;
  auto add_hyp = [&](double x, double y) {
    for (int k = 0; k < nh; ++k)
      if (len2(hx[k] - x, hy[k] - y) < 40.0) return;
    if (nh < kMaxHyp) {
      hx[nh] = x;
      hy[nh] = y;
      ++nh;
    }
  };
  for (int a = 0; a < n_arcs_; ++a) {
    const Arc& A = arcs_[a];
    if (!A.inner || !A.closed_ends) continue;
    for (int b = a + 1; b < n_arcs_; ++b) {
      const Arc& B = arcs_[b];
      if (!B.inner || !B.closed_ends) continue;
      ++stats_.triangles;
      auto tri = [&](const Arc& T, double* ux, double* uy, double* L, double* h, double* apex_angle) {
        double dx = T.e2[0] - T.e1[0], dy = T.e2[1] - T.e1[1];
        *L = len2(dx, dy);
        if (*L < 1e-9) return false;
        *ux = dx / *L;
        *uy = dy / *L;
        *h = (T.apex[0] - T.e1[0]) * -*uy + (T.apex[1] - T.e1[1]) * *ux;  // signed apex height
        const double p1x = T.e1[0] - T.apex[0], p1y = T.e1[1] - T.apex[1];
        const double p2x = T.e2[0] - T.apex[0], p2y = T.e2[1] - T.apex[1];
        *apex_angle = std::fabs(angle_between(p1x, p1y, p2x, p2y));
        return true;
      };
      double ax, ay, La, ha, aa, bx, by, Lb, hb, ab;
      if (!tri(A, &ax, &ay, &La, &ha, &aa) || !tri(B, &bx, &by, &Lb, &hb, &ab)) continue;
      if (std::fabs(ax * by - ay * bx) > std::sin(15 * kDeg)) continue;  // parallel sides
      const double Lexp = 2 * std::sqrt(std::max(Rin * Rin - hw * hw, 1.0));
      bool shape = true;
      for (const double L : {La, Lb}) shape = shape && L > 0.6 * Lexp && L < 1.4 * Lexp;
      for (const double h : {std::fabs(ha), std::fabs(hb)}) shape = shape && h > 0.55 * (Rin - hw) && h < 1.5 * Rin;
      for (const double g : {aa, ab}) shape = shape && g > 60 * kDeg && g < 130 * kDeg;
      if (!shape || std::fabs(aa - ab) > 30 * kDeg) continue;  // consistent angles
      const double mbx = 0.5 * (B.e1[0] + B.e2[0]), mby = 0.5 * (B.e1[1] + B.e2[1]);
      const double max_ = 0.5 * (A.e1[0] + A.e2[0]), may = 0.5 * (A.e1[1] + A.e2[1]);
      const double nax = -ay, nay = ax, sa = ha > 0 ? 1 : -1;
      const double off = ((mbx - max_) * nax + (mby - may) * nay) * sa;  // close sides, apexes apart
      if (off > 0.5 * hw || off < -(2 * p_.line_width_mm + 40)) continue;
      const double apb = ((B.apex[0] - max_) * nax + (B.apex[1] - may) * nay) * sa;
      if (apb > -0.5 * Rin) continue;
      const double cax = max_ - sa * nax * hw, cay = may - sa * nay * hw;
      const double cbx = mbx + sa * nax * hw, cby = mby + sa * nay * hw;
      if (len2(cax - cbx, cay - cby) > p_.circle_max_center_disagreement_mm) continue;
      add_hyp(0.5 * (cax + cbx), 0.5 * (cay + cby));
    }
  }
  for (int a = 0; a < n_arcs_; ++a) {
    const Arc& A = arcs_[a];
    const Contour& C = contours_[A.contour];
    const Point& M = pt(C, (A.i0 + A.i1) / 2);
    double mx, my;
    if (!ground(cam, 0.5 * M.x2, 0.5 * M.y2, &mx, &my)) continue;
    double ux = A.gx - mx, uy = A.gy - my;
    const double ul = len2(ux, uy);
    if (ul < 1e-6) continue;
    const double rb = A.inner ? R - hw : R + hw;
    add_hyp(mx + ux / ul * rb, my + uy / ul * rb);
  }
  // ...and from every line short enough on the ground to be a flattened piece of the ring (far away
  // the ring's halves look straight and no arc is traced): the centre a radius to either side of it.
  for (int i = 0; i < n_lines_; ++i) {
    const LinePercept& L = lines_[i];
    if (!L.has_robot) continue;
    const double dx = L.robot[1][0] - L.robot[0][0], dy = L.robot[1][1] - L.robot[0][1];
    const double gl = len2(dx, dy);
    if (gl < 1e-6 || gl > 2 * (R + hw)) continue;
    const double mx = 0.5 * (L.robot[0][0] + L.robot[1][0]), my = 0.5 * (L.robot[0][1] + L.robot[1][1]);
    for (const double sd : {1.0, -1.0}) {
      const double ox = mx - sd * dy / gl * R, oy = my + sd * dx / gl * R;
      // A quick look first (the full check is costly): the rest of such a ring, away from the line,
      // shows white where it is in view.
      const double a0 = std::atan2(my - oy, mx - ox);
      int seen = 0, in_view = 0;
      for (int k = 2; k <= 10; ++k) {
        const double a = a0 + k * (kPi / 6);
        double u, v;
        if (!project_ground(cam, ox + R * std::cos(a), oy + R * std::sin(a), &u, &v) || u < 1 || v < 1 ||
            u > width_ - 2 || v > height_ - 2)
          continue;
        ++in_view;
        bool w = ridge_near(u, v);
        for (int yy = -1; yy <= 1 && !w; ++yy)
          for (int xx = -1; xx <= 1 && !w; ++xx) w = code_at(u + xx, v + yy) == kWhite;
        seen += w;
      }
      if (in_view >= 3 && 2 * seen >= in_view) add_hyp(ox, oy);
    }
  }
  stats_.circle_hypotheses = nh;
  if (nh == 0) return;
  stats_.circle_stage = 1;
  // 2. Ground points of the contours and ground outward normals of the pieces, once.
  const float nan = std::nanf("");
  for (int c = 0; c < n_contours_; ++c) {
    const Contour& C = contours_[c];
    for (int k = 0; k < C.n; ++k) {
      const Point& P = points_[C.begin + k];
      double x, y;
      const bool ok = ground(cam, 0.5 * P.x2, 0.5 * P.y2, &x, &y) && x * x + y * y < p_.max_range_mm * p_.max_range_mm;
      gpt_[2 * (C.begin + k)] = ok ? static_cast<float>(x) : nan;
      gpt_[2 * (C.begin + k) + 1] = ok ? static_cast<float>(y) : nan;
      if (ok) {
        // The pixel quantisation on the ground at this point: squared depth and lateral scales (mm)
        // and the depth direction, for weighting the circle fit (see ground_sigma).
        const double vx = x - cam.T[0][3], vy = y - cam.T[1][3], h = std::max(cam.T[2][3], 1.0);
        const double rho2 = vx * vx + vy * vy, rho = std::sqrt(std::max(rho2, 1.0));
        const double sd = 0.5 * (rho2 + h * h) / (cam.fy * h), sl = 0.5 * std::sqrt(rho2 + h * h) / cam.fy;
        float* g = &gsc_[4 * (C.begin + k)];
        g[0] = static_cast<float>(vx / rho);
        g[1] = static_cast<float>(vy / rho);
        g[2] = static_cast<float>(sd * sd);
        g[3] = static_cast<float>(sl * sl);
      }
    }
  }
  for (int q = 0; q < n_pieces_; ++q) {
    Piece& pc = pieces_[q];
    pnorm_ok_[q] = 0;
    if (pc.kind == 2 || pc.contour < 0) continue;
    double g0x, g0y, g1x, g1y;
    if (!ground(cam, pc.cx, pc.cy, &g0x, &g0y) || !ground(cam, pc.cx + pc.nx, pc.cy + pc.ny, &g1x, &g1y)) continue;
    const double l = len2(g1x - g0x, g1y - g0y);
    if (l < 1e-9 || g0x * g0x + g0y * g0y > p_.max_range_mm * p_.max_range_mm) continue;
    pnorm_[2 * q] = static_cast<float>((g1x - g0x) / l);
    pnorm_[2 * q + 1] = static_cast<float>((g1y - g0y) / l);
    pnorm_ok_[q] = 1;
  }
  for (int q = 0; q < n_pieces_; ++q) {
    // Each piece's ground extent: centre and radius of a circle holding its points.
    if (!pnorm_ok_[q]) continue;
    const Piece& pc = pieces_[q];
    const Contour& C = contours_[pc.contour];
    double sx = 0, sy = 0;
    int n = 0;
    for (int k = pc.i0; k <= pc.i1; ++k) {
      const int idx = C.begin + wrap_index(k, C.n);
      const float px = gpt_[2 * idx], py = gpt_[2 * idx + 1];
      if (!(px == px)) continue;
      sx += px;
      sy += py;
      ++n;
    }
    if (n == 0) {
      pnorm_ok_[q] = 0;
      continue;
    }
    sx /= n;
    sy /= n;
    double r = 0;
    for (int k = pc.i0; k <= pc.i1; ++k) {
      const int idx = C.begin + wrap_index(k, C.n);
      const float px = gpt_[2 * idx], py = gpt_[2 * idx + 1];
      if (!(px == px)) continue;
      r = std::max(r, len2(px - sx, py - sy));
    }
    pbox_[3 * q] = static_cast<float>(sx);
    pbox_[3 * q + 1] = static_cast<float>(sy);
    pbox_[3 * q + 2] = static_cast<float>(r);
  }
  // 3. Refine each hypothesis, then check the whole ring through the camera: white along it where the
  // line is at least a pixel wide, green on both sides.
  double best = -1, bx = 0, by = 0;
  double rx[kMaxHyp], ry[kMaxHyp];
  int nr = 0;
  for (int k = 0; k < nh; ++k) {
    // Hypotheses from the same circle converge to one centre: refine and check each centre once.
    bool seen = false;
    for (int q = 0; q < nr && !seen; ++q) seen = len2(rx[q] - hx[k], ry[q] - hy[k]) < 50.0;
    if (seen) continue;
    double cx = hx[k], cy = hy[k];
    if (!refine_circle(cam, &cx, &cy)) continue;
    for (int q = 0; q < nr && !seen; ++q) seen = len2(rx[q] - cx, ry[q] - cy) < 20.0;
    rx[nr] = cx;
    ry[nr] = cy;
    ++nr;
    if (seen) continue;
    int cnt[2][6], view = 0;
    const int n = circle_evidence(cam, cx, cy, 0, false, cnt, &view);
    const double white = static_cast<double>(cnt[0][1]) / std::max(n, 1),
                 gin = static_cast<double>(cnt[0][3]) / std::max(cnt[0][2], 1),
                 gout = static_cast<double>(cnt[0][5]) / std::max(cnt[0][4], 1);
    // Reported only when at least 40% of the ring is in view (the data contract's rule for the truth).
    if (view < 0.4 * 72) continue;
    const float nf = static_cast<float>(n);
    if (nf > stats_.circle_best[0] || (nf == stats_.circle_best[0] && white > stats_.circle_best[1])) {
      stats_.circle_best[0] = static_cast<float>(n);
      stats_.circle_best[1] = static_cast<float>(white);
      stats_.circle_best[2] = static_cast<float>(gin);
      stats_.circle_best[3] = static_cast<float>(gout);
    }
    if (n < 12) continue;
    if (white < p_.circle_min_white || gin < 0.6 || gout < 0.6 || cnt[0][2] < 8 || cnt[0][4] < 8) continue;
    const double score = white + 0.5 * (gin + gout);
    if (score > best) {
      best = score;
      bx = cx;
      by = cy;
    }
  }
  if (best < 0) return;
  stats_.circle_stage = 2;
  // 4. The halfway line through the centre: a detected line passing through it, else the diameter that
  // is white where it can be seen.
  double heading = 0;
  bool have_heading = false;
  double best_d = 1e18;
  for (int i = 0; i < n_lines_; ++i) {
    const LinePercept& L = lines_[i];
    if (!L.has_robot) continue;
    const double dx = L.robot[1][0] - L.robot[0][0], dy = L.robot[1][1] - L.robot[0][1];
    const double l = len2(dx, dy);
    if (l < 1e-6) continue;
    const double t = ((bx - L.robot[0][0]) * dx + (by - L.robot[0][1]) * dy) / (l * l);
    if (t * l < -R || t * l > l + R) continue;
    const double d = std::fabs((bx - L.robot[0][0]) * dy - (by - L.robot[0][1]) * dx) / l;
    const double tol = 30.0 + 2 * ground_sigma(bx, by, -dy / l, dx / l, cam.T[0][3], cam.T[1][3], cam.T[2][3], cam.fy);
    if (d < tol && d < best_d) {
      best_d = d;
      heading = std::atan2(dy, dx);
      have_heading = true;
    }
  }
  if (have_heading) {
    // The centre lies on the halfway line: keep the ring's estimate along it, the line's across it.
    const double ux = std::cos(heading), uy = std::sin(heading);
    for (int i = 0; i < n_lines_; ++i) {
      const LinePercept& L = lines_[i];
      if (!L.has_robot) continue;
      const double dx = L.robot[1][0] - L.robot[0][0], dy = L.robot[1][1] - L.robot[0][1];
      const double l = len2(dx, dy);
      if (l < 1e-6 || std::fabs(std::atan2(dy, dx) - heading) > 1e-9) continue;
      const double d = ((bx - L.robot[0][0]) * -uy + (by - L.robot[0][1]) * ux);
      bx -= d * -uy;
      by -= d * ux;
      break;
    }
  } else {
    int best_hits = -1;
    for (int k = 0; k < 90; ++k) {
      const double th = kPi * k / 90, ux = std::cos(th), uy = std::sin(th);
      int res = 0, hits = 0;
      for (int j = -7; j <= 7; ++j) {
        if (j == 0) continue;
        const double r = (Rin - hw) * j / 7.5;
        double u, v, u1, v1, u2, v2;
        const double gx = bx + r * ux, gy = by + r * uy;
        if (!project_ground(cam, gx, gy, &u, &v) || !project_ground(cam, gx - hw * uy, gy + hw * ux, &u1, &v1) ||
            !project_ground(cam, gx + hw * uy, gy - hw * ux, &u2, &v2))
          continue;
        if (u < 0 || v < 0 || u > width_ - 1 || v > height_ - 1 || len2(u2 - u1, v2 - v1) < 1.0) continue;
        ++res;
        if (code_at(u, v) == kWhite) ++hits;
      }
      if (res >= 4 && hits >= 0.6 * res && hits > best_hits) {
        best_hits = hits;
        heading = th;
        have_heading = true;
      }
    }
  }
  if (!have_heading) return;
  stats_.circle_stage = 3;
  // 5. The two halves (the report's two triangles: the points where the halfway line meets the circle
  // and the arc's apex). A half in view must show its arc (white where resolvable) and green inside,
  // and its triangle's vertices must be white wherever they can be seen; at least one half must be
  // seen whole that way. A half out of view (a close circle fills the image) is not held against it.
  int cnt[2][6];
  circle_evidence(cam, bx, by, heading, true, cnt, nullptr);
  const double ux = std::cos(heading), uy = std::sin(heading), nx = -uy, ny = ux;
  int verified = 0;
  for (int s = 0; s < 2; ++s) {
    const bool arc_seen = cnt[s][0] >= 3;
    if (arc_seen && cnt[s][1] < 0.5 * cnt[s][0]) return;
    const double sg = s == 0 ? 1 : -1;
    int tot = 0, g = 0;
    for (const double along : {-0.5, 0.0, 0.5})
      for (const double out : {0.25, 0.5, 0.75}) {
        double u, v;
        if (!project_ground(cam, bx + ux * along * Rin + sg * nx * out * Rin, by + uy * along * Rin + sg * ny * out * Rin,
                            &u, &v))
          continue;
        if (u < 0 || v < 0 || u > width_ - 1 || v > height_ - 1) continue;
        const std::uint8_t c = code_at(u, v);
        if (c == kVoid || c == kOther) continue;  // out of view, or hidden by a robot or the ball
        ++tot;
        if (c == kGreen) ++g;
      }
    if (tot >= 3 && g < p_.circle_min_green_fraction * tot) return;
    if (arc_seen && tot >= 3) ++verified;
  }
  if (verified == 0) return;
  stats_.circle_stage = 4;
  const double dirs[4][2] = {{ux, uy}, {-ux, -uy}, {nx, ny}, {-nx, -ny}};
  int vseen = 0, vwhite = 0;
  for (const auto& d : dirs) {
    double u, v, u1, v1, u2, v2;
    const double gx = bx + R * d[0], gy = by + R * d[1];
    if (!project_ground(cam, gx, gy, &u, &v) || !project_ground(cam, gx - hw * d[0], gy - hw * d[1], &u1, &v1) ||
        !project_ground(cam, gx + hw * d[0], gy + hw * d[1], &u2, &v2))
      continue;
    const double wv = len2(u2 - u1, v2 - v1);
    if (u < 1 || v < 1 || u > width_ - 2 || v > height_ - 2 || wv < 1.5) continue;
    const std::uint8_t c0 = code_at(u, v);
    if (c0 == kOther) continue;  // hidden
    bool white = false;
    const int rad = wv > 3 ? 1 : 2;  // a thin ring's vertex may sit a pixel or two from its pixels
    for (int dy = -rad; dy <= rad && !white; ++dy)
      for (int dx = -rad; dx <= rad && !white; ++dx) white = code_at(u + dx, v + dy) == kWhite;
    ++vseen;
    vwhite += white;
  }
  if (2 * vwhite < vseen) return;
  double u, v;
  if (!project_ground(cam, bx, by, &u, &v)) return;
  circle_.found = true;
  stats_.circle_stage = 5;
  circle_.image[0] = static_cast<float>(u);
  circle_.image[1] = static_cast<float>(v);
  circle_.robot[0] = static_cast<float>(bx);
  circle_.robot[1] = static_cast<float>(by);
  heading = std::fmod(heading, kPi);
  if (heading < 0) heading += kPi;
  circle_.heading = static_cast<float>(heading);
  circle_.radius_mm = static_cast<float>(R);
  // Lines along the ring are pieces of the circle, not field lines.
  int keep = 0;
  for (int i = 0; i < n_lines_; ++i) {
    const LinePercept& L = lines_[i];
    bool ring = false;
    if (L.has_robot) {
      // Both ends and the middle on the ring (a chord through the centre, the halfway line, is kept).
      ring = true;
      for (int e = 0; e < 3; ++e) {
        const double px = e < 2 ? L.robot[e][0] : 0.5 * (L.robot[0][0] + L.robot[1][0]);
        const double py = e < 2 ? L.robot[e][1] : 0.5 * (L.robot[0][1] + L.robot[1][1]);
        const double d = len2(px - bx, py - by);
        const double sgm = ground_sigma(px, py, (px - bx) / std::max(d, 1.0), (py - by) / std::max(d, 1.0),
                                        cam.T[0][3], cam.T[1][3], cam.T[2][3], cam.fy);
        ring = ring && std::fabs(d - R) < 3 * sgm + 30.0;
      }
      if (!ring) {
        // A piece of the ring merged with something collinear beyond it (far away the ring looks flat):
        // much of its length on the ring, where a line through the circle only crosses it.
        int on = 0;
        const int ns = 16;
        for (int k = 0; k < ns; ++k) {
          const double f = (k + 0.5) / ns;
          const double px = L.robot[0][0] + f * (L.robot[1][0] - L.robot[0][0]);
          const double py = L.robot[0][1] + f * (L.robot[1][1] - L.robot[0][1]);
          const double d = len2(px - bx, py - by);
          const double sgm = ground_sigma(px, py, (px - bx) / std::max(d, 1.0), (py - by) / std::max(d, 1.0),
                                          cam.T[0][3], cam.T[1][3], cam.T[2][3], cam.fy);
          on += std::fabs(d - R) < sgm + 0.5 * p_.line_width_mm;
        }
        // A line through the centre is the halfway line; any other line on the ring for a few of its
        // samples is a ring piece merged with a line beyond it (no other field line comes near the ring).
        const double gdx = L.robot[1][0] - L.robot[0][0], gdy = L.robot[1][1] - L.robot[0][1];
        const double gl = std::max(len2(gdx, gdy), 1e-9);
        const double off = std::fabs((bx - L.robot[0][0]) * gdy - (by - L.robot[0][1]) * gdx) / gl;
        ring = on >= ns / 2 || (off > 0.5 * R && on >= 3);
      }
    }
    if (!ring) {
      lid_[keep] = lid_[i];
      lparent_[keep] = lparent_[i];
      lines_[keep++] = L;
    }
  }
  n_lines_ = keep;
}

void LineDetector::add_x_corners(const Camera& cam) {
  if (!circle_.found) return;
  const double R = p_.circle_radius_mm;
  const double h = circle_.heading;
  for (const double s : {1.0, -1.0}) {
    const double gx = circle_.robot[0] + s * R * std::cos(h), gy = circle_.robot[1] + s * R * std::sin(h);
    double u, v;
    if (!project_ground(cam, gx, gy, &u, &v)) continue;
    if (u < 0 || v < 0 || u > width_ - 1 || v > height_ - 1) continue;
    {
      // Seen only where both the halfway line and the ring are at least half a pixel wide there (the
      // data contract's rule for a visible corner).
      const double hw = 0.5 * p_.line_width_mm, ux = std::cos(h), uy = std::sin(h);
      double a1, b1, a2, b2, a3, b3, a4, b4;
      if (!project_ground(cam, gx - hw * uy, gy + hw * ux, &a1, &b1) ||
          !project_ground(cam, gx + hw * uy, gy - hw * ux, &a2, &b2) ||
          !project_ground(cam, gx - hw * ux, gy - hw * uy, &a3, &b3) ||
          !project_ground(cam, gx + hw * ux, gy + hw * uy, &a4, &b4))
        continue;
      if (len2(a2 - a1, b2 - b1) < 0.5 || len2(a4 - a3, b4 - b3) < 0.5) continue;
      // ...and where it is seen, not hidden behind a robot or the ball.
      bool white = false;
      for (int dy = -1; dy <= 1 && !white; ++dy)
        for (int dx = -1; dx <= 1 && !white; ++dx) white = code_at(u + dx, v + dy) == kWhite;
      if (!white) continue;
    }
    if (n_corners_ >= static_cast<int>(corners_.size())) {
      stats_.overflow_corners = true;
      return;
    }
    // An L or T found at the same place is this X seen as two lines.
    int k = 0;
    for (; k < n_corners_; ++k)
      if (len2(corners_[k].image[0] - u, corners_[k].image[1] - v) < 6.0) break;
    if (k == n_corners_) ++n_corners_;
    CornerPercept& K = corners_[k];
    K.type = 'X';
    K.image[0] = static_cast<float>(u);
    K.image[1] = static_cast<float>(v);
    K.robot[0] = static_cast<float>(gx);
    K.robot[1] = static_cast<float>(gy);
    K.has_robot = true;
    K.heading = static_cast<float>(h);
    K.line_a = K.line_b = -1;
  }
}

bool LineDetector::on_other_line(const LinePercept& self, double u, double v) const {
  for (int j = 0; j < n_lines_; ++j) {
    const LinePercept& O = lines_[j];
    if (&O == &self) continue;
    const double pu = O.image[1][0] - O.image[0][0], pv = O.image[1][1] - O.image[0][1];
    const double l2 = std::max(pu * pu + pv * pv, 1e-12);
    const double t = std::clamp(((u - O.image[0][0]) * pu + (v - O.image[0][1]) * pv) / l2, 0.0, 1.0);
    const double d = len2(O.image[0][0] + t * pu - u, O.image[0][1] + t * pv - v);
    if (d <= 0.5 * std::max(O.width_px, O.expected_width_px) + 1.5) return true;
  }
  return false;
}

bool LineDetector::ring_piece(const Camera& cam, const LinePercept& L) const {
  // A flat-looking piece of a centre circle the circle stage did not find: the rest of the ring is in
  // view where a circle of the ring's radius touching the line at its middle would run. A straight field
  // line has carpet there (the halfway line crosses the ring at two points only).
  if (!L.has_robot || p_.ring_check_min_white <= 0) return false;
  const double mx = 0.5 * (L.robot[0][0] + L.robot[1][0]), my = 0.5 * (L.robot[0][1] + L.robot[1][1]);
  const double dx = L.robot[1][0] - L.robot[0][0], dy = L.robot[1][1] - L.robot[0][1];
  const double gl = len2(dx, dy);
  if (gl < 1e-6) return false;
  const double tx = dx / gl, ty = dy / gl;
  const double R = p_.circle_radius_mm;
  // Much longer on the ground than the ring is wide, it is no piece of it (twice: far lines' ends are
  // uncertain in depth, and a ring piece may have merged with something collinear).
  if (gl > 4 * (R + 0.5 * p_.line_width_mm)) return false;
  constexpr int kSamples = 36;
  struct Dirs {
    double c[kSamples], s[kSamples];
    Dirs() {
      for (int k = 0; k < kSamples; ++k) {
        c[k] = std::cos((k + 0.5) * 2 * kPi / kSamples);
        s[k] = std::sin((k + 0.5) * 2 * kPi / kSamples);
      }
    }
  };
  static const Dirs dirs;  // sample directions relative to the tangent point's
  const int kMaxJudged = kSamples - 2 * (70 * kSamples / 360);  // samples away from the line
  const double kRingClear = 0.5 * p_.line_width_mm + 50.0;  // mm from the ring's middle: carpet
  for (const double sd : {1.0, -1.0}) {
    // The line's middle is the ring's apex only up to the chord's sagitta: a few centre distances.
    for (const double dr : {0.0, -0.15, 0.15, -0.3}) {
      const double d = R * (1.0 + dr);
      const double cx = mx - sd * ty * d, cy = my + sd * tx * d;  // centre on the sd side of the line
      const double c0 = (mx - cx) / d, s0 = (my - cy) / d;  // towards the tangent point
      int judged = 0, white = 0;
      for (int k = 0; k < kSamples; ++k) {
        if (dirs.c[k] > std::cos(70 * kDeg)) continue;  // along the line itself
        double u, v;
        const double ca = c0 * dirs.c[k] - s0 * dirs.s[k], sa = s0 * dirs.c[k] + c0 * dirs.s[k];
        if (!project_ground(cam, cx + R * ca, cy + R * sa, &u, &v)) continue;
        if (u < 1 || v < 1 || u > width_ - 2 || v > height_ - 2) continue;
        const std::uint8_t c = code_at(u, v);
        if (c == kVoid || c == kOther) continue;
        bool w = ridge_near(u, v);
        for (int yy = -1; yy <= 1 && !w; ++yy)
          for (int xx = -1; xx <= 1 && !w; ++xx) w = code_at(u + xx, v + yy) == kWhite;
        if (w) {
          if (on_other_line(L, u, v)) continue;  // white explained by another line
          // The ring is a band of paint with carpet on both sides (not the white beyond the field's edge).
          double ui, vi, uo, vo;
          w = project_ground(cam, cx + (R - kRingClear) * ca, cy + (R - kRingClear) * sa, &ui, &vi) &&
              project_ground(cam, cx + (R + kRingClear) * ca, cy + (R + kRingClear) * sa, &uo, &vo);
          if (w) {
            const std::uint8_t ci = code_at(ui, vi), co = code_at(uo, vo);
            w = (ci == kGreen || ci == kUnknown) && (co == kGreen || co == kUnknown);
          }
        }
        ++judged;
        white += w;
        // Too many carpet samples already: this circle is not the ring.
        if (judged - white > (1.0 - p_.ring_check_min_white) * kMaxJudged) break;
      }
      if (judged >= p_.ring_check_min_samples && white >= p_.ring_check_min_white * judged) return true;
    }
  }
  return false;
}

bool LineDetector::curved_on_ground(const Camera& cam, const LinePercept& L) const {
  // A near piece of the centre circle's ring can look straight in the image for 20-40 px, but on the
  // ground its middle bends by the ring's sagitta (chord^2 / 8R, 15 mm over 150 mm), many times what the
  // pixels resolve there. The white band's middle is measured across the line at 11 points (its two
  // edges, the band as wide as the line: not at a crossing), put on the ground, and fitted with a
  // parabola along the chord (at least 5 points measured): when the ring's sagitta is at least 3 times
  // the ground noise and the fitted bend at least half of it, the line is a piece of the ring.
  if (p_.ring_bend_check == 0 || !L.has_robot || L.expected_width_px < 1.0) return false;
  const double u0 = L.image[0][0], v0 = L.image[0][1];
  const double du = L.image[1][0] - u0, dv = L.image[1][1] - v0;
  const double len = len2(du, dv);
  if (len < p_.min_line_px) return false;
  const double tu = du / len, tv = dv / len, nu = -tv, nv = tu;
  const double w = L.expected_width_px;
  constexpr int kN = 11;
  double gx[kN], gy[kN];
  int n = 0;
  for (int k = 0; k < kN; ++k) {
    const double s = (k + 0.5) * len / kN;
    const double pu = u0 + s * tu, pv = v0 + s * tv;
    double wk;
    if (code_at(pu, pv) != kWhite || !projected_line_width(cam, pu, pv, tu, tv, p_.line_width_mm, &wk)) continue;
    double e[2];
    bool ok = true;
    for (int side = 0; side < 2 && ok; ++side) {
      const double sg = side == 0 ? 1.0 : -1.0;
      double o = 0.5;
      while (o < 1.5 * wk + 3 && code_at(pu + sg * o * nu, pv + sg * o * nv) == kWhite) o += 0.5;
      const std::uint8_t c = code_at(pu + sg * o * nu, pv + sg * o * nv);
      ok = c == kGreen || c == kUnknown;
      e[side] = o - 0.25;
    }
    // The band as wide as the line projected there (within a pixel and a quarter): not where another
    // line joins it, nor where its edge is broken.
    if (!ok || std::fabs(e[0] + e[1] - wk) > std::max(1.0, 0.25 * wk)) continue;
    const double c = 0.5 * (e[0] - e[1]);
    if (!ground(cam, pu + c * nu, pv + c * nv, &gx[n], &gy[n])) continue;
    ++n;
  }
  if (n < 5) return false;
  const double cx = gx[n - 1] - gx[0], cy = gy[n - 1] - gy[0];
  const double lg = len2(cx, cy);
  if (lg < 1e-6) return false;
  // Along-chord position s and offset d of each point; least squares d = a + b s + c s^2.
  double S[5] = {0, 0, 0, 0, 0}, T[3] = {0, 0, 0};
  for (int k = 0; k < n; ++k) {
    const double sx = gx[k] - gx[0], sy = gy[k] - gy[0];
    const double s = (sx * cx + sy * cy) / lg / lg - 0.5;  // -0.5 .. 0.5
    const double d = (sx * cy - sy * cx) / lg;
    double sp = 1;
    for (int q = 0; q < 5; ++q) {
      S[q] += sp;
      if (q < 3) T[q] += sp * d;
      sp *= s;
    }
  }
  // Solve the 3 x 3 normal equations (Cramer's rule).
  const double A[3][3] = {{S[0], S[1], S[2]}, {S[1], S[2], S[3]}, {S[2], S[3], S[4]}};
  auto det3 = [](const double M[3][3]) {
    return M[0][0] * (M[1][1] * M[2][2] - M[1][2] * M[2][1]) - M[0][1] * (M[1][0] * M[2][2] - M[1][2] * M[2][0]) +
           M[0][2] * (M[1][0] * M[2][1] - M[1][1] * M[2][0]);
  };
  const double D = det3(A);
  if (std::fabs(D) < 1e-12) return false;
  double A2[3][3];
  for (int r = 0; r < 3; ++r)
    for (int q = 0; q < 3; ++q) A2[r][q] = q == 2 ? T[r] : A[r][q];
  const double c2 = det3(A2) / D;             // d'' / 2 in units of the chord
  const double bend = std::fabs(c2) * 0.25;   // sagitta of the fitted parabola over the chord (mm)
  const double ring_sag = lg * lg / (8.0 * p_.circle_radius_mm);
  const double noise = 0.35 * p_.line_width_mm / w;  // a third of a pixel across the line, on the ground
  return ring_sag >= 3.0 * noise && bend >= 0.5 * ring_sag;
}

void LineDetector::drop_ring_pieces(const Camera& cam) {
  // Judged against all lines first (another line explains the white it crosses), then removed.
  std::uint64_t ring = 0;
  const int n = std::min(n_lines_, 64);
  for (int i = 0; i < n; ++i)
    if (ring_piece(cam, lines_[i]) || curved_on_ground(cam, lines_[i])) ring |= std::uint64_t{1} << i;
  int keep = 0;
  for (int i = 0; i < n_lines_; ++i)
    if (i >= 64 || !(ring >> i & 1)) {
      lid_[keep] = lid_[i];
      lparent_[keep] = lparent_[i];
      lines_[keep++] = lines_[i];
    }
  n_lines_ = keep;
  drop_orphans();
}

void LineDetector::drop_orphans() {
  // A short piece was kept as the continuation (or corner arm) of a longer line: when that line turns
  // out to be no field line (a piece of the centre circle), the piece goes with it.
  int keep = 0;
  for (int i = 0; i < n_lines_; ++i) {
    bool ok = lparent_[i] < 0;
    for (int j = 0; j < n_lines_ && !ok; ++j) ok = lid_[j] == lparent_[i];
    if (ok) {
      lid_[keep] = lid_[i];
      lparent_[keep] = lparent_[i];
      lines_[keep++] = lines_[i];
    }
  }
  n_lines_ = keep;
}

void LineDetector::split_hidden(const Camera& cam, const ImageBox* occluders, int n_occluders) {
  // A line seen behind a robot's legs or the ball is merged across them (its pieces are collinear), but
  // it is seen only between them: it is reported as the pieces that are seen. Hidden = the class map
  // shows something other than line, carpet or mixed pixels on the line's middle, or, inside a robot's
  // box, white wider than the line on both sides of it (a leg standing in front of it).
  if (p_.hidden_split_px <= 0) return;
  constexpr int kMaxRuns = 16;
  const int cap = static_cast<int>(lines_.size());
  const int n0 = n_lines_;
  for (int i = 0; i < n0; ++i) {
    const LinePercept L = lines_[i];
    const double u0 = L.image[0][0], v0 = L.image[0][1];
    const double du = L.image[1][0] - u0, dv = L.image[1][1] - v0;
    const double len = len2(du, dv);
    if (len < 2 * p_.min_visible_px) continue;
    const double nu = -dv / len, nv = du / len;
    const double side = 0.5 * std::max({static_cast<double>(L.width_px), static_cast<double>(L.expected_width_px), 1.0}) + 1.5;
    auto blocked = [&](double u, double v) {
      const std::uint8_t c = code_at(u, v);
      return c == kWhite || c == kOther;
    };
    auto is_hidden = [&](double u, double v) {
      if (code_at(u, v) == kOther) return true;
      return inside_any(occluders, n_occluders, u, v) && blocked(u + side * nu, v + side * nv) && blocked(u - side * nu, v - side * nv);
    };
    const double step = 0.5;
    const int ns = static_cast<int>(len / step) + 1;
    double run_lo[kMaxRuns], run_hi[kMaxRuns];
    int nr = 0;
    bool cut = false;
    double vis_lo = -1, vis_hi = -1, hid_lo = -1;  // the current visible run; the start of a hidden run
    for (int k = 0; k <= ns; ++k) {
      const double s = std::min(k * step, len);
      const bool hidden = k < ns && is_hidden(u0 + s * du / len, v0 + s * dv / len);
      if (hidden) {
        if (hid_lo < 0) hid_lo = s;
        continue;
      }
      if (hid_lo >= 0) {
        // A hidden run ends here (or at the line's end): long enough, it cuts the line.
        const bool at_end = k == ns;
        if (s - hid_lo >= p_.hidden_split_px || vis_lo < 0 || at_end) {
          if (vis_lo >= 0 && nr < kMaxRuns) {
            run_lo[nr] = vis_lo;
            run_hi[nr] = vis_hi;
            ++nr;
          }
          cut = cut || s - hid_lo >= p_.hidden_split_px;
          vis_lo = -1;
        }
        hid_lo = -1;
      }
      if (k == ns) break;
      if (vis_lo < 0) vis_lo = s;
      vis_hi = s;
    }
    if (vis_lo >= 0 && nr < kMaxRuns) {
      run_lo[nr] = vis_lo;
      run_hi[nr] = std::min(vis_hi + step, len);
      ++nr;
    }
    if (!cut) continue;
    int first = -1, made = 0;
    int idx[kMaxRuns];
    for (int r = 0; r < nr; ++r) {
      if (run_hi[r] - run_lo[r] < p_.min_visible_px) continue;
      int dst;
      if (first < 0) {
        dst = first = i;
      } else if (n_lines_ < cap) {
        dst = n_lines_++;
      } else {
        stats_.overflow_lines = true;
        break;
      }
      LinePercept& P = lines_[dst];
      P = L;
      const double se[2] = {run_lo[r], run_hi[r]};
      for (int e = 0; e < 2; ++e) set_line_end(cam, P, e, u0 + se[e] * du / len, v0 + se[e] * dv / len);
      idx[made++] = dst;
    }
    if (made == 0) continue;  // nothing long enough seen: left whole
    // Corners made with the line name the piece they are at.
    for (int c = 0; c < n_corners_; ++c) {
      CornerPercept& K = corners_[c];
      for (int* which : {&K.line_a, &K.line_b}) {
        if (*which != i) continue;
        double best = 1e30;
        for (int m = 0; m < made; ++m) {
          const LinePercept& P = lines_[idx[m]];
          const double pu = P.image[1][0] - P.image[0][0], pv = P.image[1][1] - P.image[0][1];
          const double l2 = std::max(pu * pu + pv * pv, 1e-12);
          const double t = std::clamp(((K.image[0] - P.image[0][0]) * pu + (K.image[1] - P.image[0][1]) * pv) / l2,
                                      0.0, 1.0);
          const double d = len2(P.image[0][0] + t * pu - K.image[0], P.image[0][1] + t * pv - K.image[1]);
          if (d < best) {
            best = d;
            *which = idx[m];
          }
        }
      }
    }
  }
}

double LineDetector::luma_at(double u, double v) const {
  // Bilinear Y at (u, v), pixel centres at integers, clamped to the image.
  const ImageView& Y = *luma_;
  u = std::clamp(u, 0.0, width_ - 1.0);
  v = std::clamp(v, 0.0, height_ - 1.0);
  const int x = static_cast<int>(u), y = static_cast<int>(v);
  const int x1 = std::min(x + 1, width_ - 1), y1 = std::min(y + 1, height_ - 1), ch = Y.channels;
  const double fx = u - x, fy = v - y;
  const std::uint8_t* r0 = Y.row(y);
  const std::uint8_t* r1 = Y.row(y1);
  return (1 - fy) * ((1 - fx) * r0[x * ch] + fx * r0[x1 * ch]) + fy * ((1 - fx) * r1[x * ch] + fx * r1[x1 * ch]);
}

void LineDetector::continue_past_robots(const Camera& cam, const ImageBox* occluders, int n_occluders) {
  // A line that ends at a robot's box goes on behind the robot, and is seen again between its legs and
  // just past it, in pieces often too short to be found alone, and merged in the class map with the legs'
  // white. Along the line's own centre line, onwards through the box and a line length past it, a piece
  // is where the middle is white (the class map) and a ridge in Y: brighter than the Y either side of the
  // line's projected width by past_robot_ridge contrasts (the legs' white is the robot's, in its shade; a
  // leg in front of the line is as bright at the middle as beside it). The sides are white or carpet,
  // not the robot's colours. Each piece at least min_visible_px long that no line found already covers
  // is reported, as a continuation of the line.
  const double C = stats_.thin_contrast;
  if (luma_ == nullptr || n_occluders <= 0 || p_.past_robot_ridge <= 0 || C <= 0) return;
  const int cap = static_cast<int>(lines_.size());
  const int n0 = n_lines_;
  for (int i = 0; i < n0; ++i) {
    const LinePercept L = lines_[i];
    const double du = L.image[1][0] - L.image[0][0], dv = L.image[1][1] - L.image[0][1];
    const double len = len2(du, dv);
    if (len < p_.min_line_px) continue;
    const double tu = du / len, tv = dv / len, nu = -tv, nv = tu;
    const double wl = std::max(static_cast<double>(L.expected_width_px), 1.0);
    for (int e = 0; e < 2; ++e) {
      const double eu = L.image[e][0], ev = L.image[e][1];
      const double sg = e == 0 ? -1.0 : 1.0;  // onwards from this end
      const double reach = std::max(3.0, wl + 1.0);
      int q = -1;
      for (int k = 0; k < n_occluders && q < 0; ++k)
        if (inside(occluders[k], eu + sg * reach * tu, ev + sg * reach * tv, 1.0)) q = k;
      if (q < 0) continue;
      const ImageBox& B = occluders[q];
      // How far the centre line runs on in the box grown by a line length, from this end.
      double smax = 0;
      for (double s = 1.0; s < 400; s += 1.0) {
        const double u = eu + sg * s * tu, v = ev + sg * s * tv;
        if (u < 0 || v < 0 || u > width_ - 1 || v > height_ - 1) break;
        if (!inside(B, u, v, p_.min_line_px)) {
          if (s > reach + 1) break;
          continue;
        }
        smax = s;
      }
      constexpr double kStep = 0.5;
      double run0 = -1, last = -1;
      bool extended = false;  // only the first piece may continue the line itself
      for (double s = 1.0; s <= smax + 2.0; s += kStep) {
        bool seen = false;
        const double u = eu + sg * s * tu, v = ev + sg * s * tv;
        double w;
        const std::uint8_t cc = code_at(u, v);
        // The middle is white, or, for a line under thin_max_width_px, mixed (white, unknown or carpet).
        if (s <= smax && cc != kOther && cc != kVoid && projected_line_width(cam, u, v, tu, tv, p_.line_width_mm, &w) &&
            w >= p_.thin_min_width_px && (cc == kWhite || w < p_.thin_max_width_px)) {
          const double o = 0.5 * std::max(w, 1.0) + 1.5;
          const std::uint8_t c1 = code_at(u + o * nu, v + o * nv), c2 = code_at(u - o * nu, v - o * nv);
          if (c1 != kOther && c1 != kVoid && c2 != kOther && c2 != kVoid) {
            const double ym = luma_at(u, v);
            const double side = std::max(luma_at(u + o * nu, v + o * nv), luma_at(u - o * nu, v - o * nv));
            seen = ym - side >= p_.past_robot_ridge * C * std::min(w, 1.0);
          }
        }
        if (seen) {
          if (run0 < 0) run0 = s;
          last = s;
          continue;
        }
        if (run0 < 0 || s - last <= 1.0 + 1e-9) continue;  // a gap of a pixel or less does not end a piece
        const bool run0_first = run0 <= 1.0 + kStep + 1e-9 && !extended;
        extended = true;
        const double a = run0 - 0.5 * kStep, b = last + 0.5 * kStep;
        run0 = -1;
        if (b - a < p_.min_visible_px) continue;
        // Already found (the line beyond the robot, long enough alone)?
        const double mu = eu + sg * 0.5 * (a + b) * tu, mv = ev + sg * 0.5 * (a + b) * tv;
        if (on_other_line(L, mu, mv)) continue;
        if (run0_first) {
          // Seen from the line's end on: no gap, so the line itself goes on (in front of the robot).
          set_line_end(cam, lines_[i], e, eu + sg * b * tu, ev + sg * b * tv);
          continue;
        }
        if (n_lines_ >= cap) {
          stats_.overflow_lines = true;
          return;
        }
        lid_[n_lines_] = lid_[i];
        lparent_[n_lines_] = lid_[i];
        LinePercept& P = lines_[n_lines_++];
        P = L;
        P.has_robot = true;
        P.pieces = 1;
        for (int k = 0; k < 2; ++k) set_line_end(cam, P, k, eu + sg * (k == 0 ? a : b) * tu, ev + sg * (k == 0 ? a : b) * tv);
      }
    }
  }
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

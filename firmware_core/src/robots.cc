#include "cmdash/robots.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "cmdash/segmentation.h"

namespace cmdash {

namespace {

constexpr double kPi = 3.14159265358979323846;

inline bool field_like(std::uint8_t role) {
  return role == static_cast<std::uint8_t>(PixelRole::Field) || role == static_cast<std::uint8_t>(PixelRole::Ball) ||
         role == static_cast<std::uint8_t>(PixelRole::Landmark);
}
inline bool green_or_orange(std::uint8_t role) {
  return role == static_cast<std::uint8_t>(PixelRole::Field) || role == static_cast<std::uint8_t>(PixelRole::Ball);
}
inline std::uint8_t R(PixelRole r) { return static_cast<std::uint8_t>(r); }

void set_role(std::array<std::uint8_t, 256>& lut, int cls, PixelRole r) {
  if (cls >= 0 && cls < 256) lut[static_cast<std::size_t>(cls)] = R(r);
}

// The ray through pixel (u, v) meets the horizontal plane z = height (robot frame) at (x, y);
// `range` is the distance from the camera centre to that point. False when the ray does not
// descend to the plane in front of the camera.
bool ray_to_plane(const Camera& c, double u, double v, double height, double* x, double* y, double* range) {
  const double r_cam[3] = {(u - c.cx) / c.fx, (v - c.cy) / c.fy, 1.0};
  double r[3];
  for (int i = 0; i < 3; ++i) r[i] = c.T[i][0] * r_cam[0] + c.T[i][1] * r_cam[1] + c.T[i][2] * r_cam[2];
  const double dz = height - c.T[2][3];
  if (std::fabs(r[2]) < 1e-12) return false;
  const double s = dz / r[2];
  if (s <= 0) return false;
  *x = c.T[0][3] + s * r[0];
  *y = c.T[1][3] + s * r[1];
  *range = s * std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
  return true;
}

}  // namespace

RobotDetector::RobotDetector(int width, int height, const RobotParams& params, const RobotClasses& classes)
    : params_(params), classes_(classes), width_(std::max(width, 1)), height_(std::max(height, 1)) {
  if (params_.grid_step < 1) params_.grid_step = 1;
  if (params_.field_run < 1) params_.field_run = 1;
  if (params_.boundary_run < 1) params_.boundary_run = 1;
  if (params_.max_robots < 0) params_.max_robots = 0;
  role_.fill(R(PixelRole::Unknown));
  set_role(role_, classes.black, PixelRole::Dark);
  set_role(role_, classes.blue, PixelRole::Blue);
  set_role(role_, classes.red, PixelRole::Red);
  set_role(role_, classes.white, PixelRole::White);
  set_role(role_, classes.yellow, PixelRole::Landmark);
  set_role(role_, classes.skyblue, PixelRole::Landmark);
  set_role(role_, classes.pink, PixelRole::Landmark);
  set_role(role_, classes.orange, PixelRole::Ball);
  set_role(role_, classes.green, PixelRole::Field);
  const double diag = std::hypot(static_cast<double>(width_), static_cast<double>(height_));
  max_cols_ = max_rows_ = static_cast<int>(std::ceil(diag / params_.grid_step)) + 2;
  const auto nc = static_cast<std::size_t>(max_cols_);
  grid_.assign(nc * static_cast<std::size_t>(max_rows_), R(PixelRole::Out));
  top_.assign(nc, 0.0f);
  green_start_.assign(nc, 0);
  occluded_.assign(nc, 0);
  hull_.assign(nc, 0);
  stretches_.assign(nc * kMaxStretches, Stretch{});
  nstretch_.assign(nc, 0);
  groups_.assign(nc * kMaxStretches, Group{});
  below_row_.assign(static_cast<std::size_t>(width_), 0);
  row_tmp_.assign(static_cast<std::size_t>(width_), 0.0f);
  robots_.assign(static_cast<std::size_t>(params_.max_robots), RobotPercept{});
  candidates_.assign(nc * kMaxStretches, RobotPercept{});
  keep_.assign(nc * kMaxStretches, 0);
}

std::size_t RobotDetector::memory_bytes() const {
  return grid_.size() + top_.size() * sizeof(float) + green_start_.size() * sizeof(int) +
         occluded_.size() + hull_.size() * sizeof(int) + stretches_.size() * sizeof(Stretch) + nstretch_.size() + groups_.size() * sizeof(Group) +
         (below_row_.size() + row_tmp_.size()) * sizeof(int) + (robots_.size() + candidates_.size()) * sizeof(RobotPercept) + keep_.size();
}

void RobotDetector::grid_point(double i, double j, double* u, double* v) const {
  const double s = s0_ + i * params_.grid_step, t = t0_ + j * params_.grid_step;
  *u = cu_ + s * du_ + t * nu_;
  *v = cv_ + s * dv_ + t * nv_;
}

bool RobotDetector::ground_range(double i, double j, const Camera& camera, double* range, double* dist) const {
  double u, v, x, y;
  grid_point(i, j, &u, &v);
  if (!camera.ground_point(u, v, &x, &y)) return false;
  const double dx = x - camera.T[0][3], dy = y - camera.T[1][3];
  *dist = std::sqrt(dx * dx + dy * dy);
  *range = std::sqrt(dx * dx + dy * dy + camera.T[2][3] * camera.T[2][3]);
  return true;
}

RobotStatus RobotDetector::detect(const ImageView& map, const Camera& camera) {
  num_robots_ = 0;
  num_candidates_ = 0;
  dropped_ = 0;
  ngroups_ = 0;
  ncols_ = nrows_ = 0;
  if (map.data == nullptr || map.channels != 1 || map.width != width_ || map.height != height_)
    return RobotStatus::BadMap;

  // The grid frame: d along the horizon, n perpendicular to it towards the ground.
  double hu, hv, hdu, hdv;
  cu_ = (width_ - 1) / 2.0;
  cv_ = (height_ - 1) / 2.0;
  if (camera.horizon(&hu, &hv, &hdu, &hdv)) {
    du_ = hdu;
    dv_ = hdv;
  } else {
    if (camera.below_horizon(cu_, cv_) <= 0) return RobotStatus::NoGround;
    du_ = 1;
    dv_ = 0;
  }
  nu_ = -dv_;
  nv_ = du_;
  const double cu[4] = {-0.5, width_ - 0.5, -0.5, width_ - 0.5};
  const double cvs[4] = {-0.5, -0.5, height_ - 0.5, height_ - 0.5};
  double smin = 1e30, smax = -1e30, tmin = 1e30, tmax = -1e30;
  bool any_ground = false;
  for (int k = 0; k < 4; ++k) {
    const double pu = cu[k] - cu_, pv = cvs[k] - cv_;
    const double s = pu * du_ + pv * dv_, t = pu * nu_ + pv * nv_;
    smin = std::min(smin, s);
    smax = std::max(smax, s);
    tmin = std::min(tmin, t);
    tmax = std::max(tmax, t);
    if (camera.below_horizon(cu[k], cvs[k]) > 0) any_ground = true;
  }
  if (!any_ground) return RobotStatus::NoGround;
  const int step = params_.grid_step;
  ncols_ = std::min(max_cols_, std::max(1, static_cast<int>((smax - smin) / step)));
  nrows_ = std::min(max_rows_, std::max(1, static_cast<int>((tmax - tmin) / step)));
  s0_ = 0.5 * (smin + smax) - 0.5 * (ncols_ - 1) * step;
  t0_ = 0.5 * (tmin + tmax) - 0.5 * (nrows_ - 1) * step;

  map_ = &map;
  sample_grid(map);
  remove_lines(camera);
  find_boundary(camera);
  boundary_rows();
  scan_columns();
  merge_groups(camera);
  for (int g = 0; g < ngroups_; ++g)
    if (groups_[static_cast<std::size_t>(g)].parent == g) form_box(g, map, camera);
  select_robots();
  map_ = nullptr;
  return RobotStatus::Ok;
}

void RobotDetector::sample_grid(const ImageView& map) {
  // Fixed point (16.16) stepping along each grid row; the offset keeps the values positive so the
  // shift rounds towards minus infinity portably.
  constexpr int kShift = 16;
  constexpr std::int64_t kOne = std::int64_t{1} << kShift;
  constexpr std::int64_t kBias = std::int64_t{4096} << kShift;
  const int step = params_.grid_step;
  const auto su = static_cast<std::int64_t>(std::llround(step * du_ * kOne));
  const auto sv = static_cast<std::int64_t>(std::llround(step * dv_ * kOne));
  const auto W = static_cast<unsigned>(width_), H = static_cast<unsigned>(height_);
  for (int j = 0; j < nrows_; ++j) {
    double u0, v0;
    grid_point(0, j, &u0, &v0);
    std::int64_t U = std::llround(u0 * kOne) + kBias + kOne / 2;
    std::int64_t V = std::llround(v0 * kOne) + kBias + kOne / 2;
    std::uint8_t* g = &grid_[static_cast<std::size_t>(j) * static_cast<std::size_t>(max_cols_)];
    for (int i = 0; i < ncols_; ++i, U += su, V += sv) {
      const auto pu = static_cast<unsigned>((U >> kShift) - 4096);
      const auto pv = static_cast<unsigned>((V >> kShift) - 4096);
      g[i] = (pu < W && pv < H) ? role_[map.row(static_cast<int>(pv))[pu]] : R(PixelRole::Out);
    }
  }
}

void RobotDetector::remove_lines(const Camera& camera) {
  const std::size_t stride = static_cast<std::size_t>(max_cols_);
  constexpr int kMaxLineSamples = 4;
  const std::uint8_t unknown = R(PixelRole::Unknown), white = R(PixelRole::White);
  for (int i = 0; i < ncols_; ++i) {
    int j = 1;
    while (j < nrows_ - 1) {
      if (grid_[j * stride + i] != white) {
        ++j;
        continue;
      }
      // The run of white (unclassified samples at its ends and inside are the stripe's blurred
      // edges), and the first classified samples beyond it.
      int b = j;
      while (b + 1 < nrows_ && (grid_[(b + 1) * stride + i] == white || grid_[(b + 1) * stride + i] == unknown)) ++b;
      int a = j;
      while (a - 1 >= 0 && grid_[(a - 1) * stride + i] == unknown) --a;
      while (b > j && grid_[b * stride + i] == unknown) --b;
      const int above = a - 1, below = b + 1;
      int below_c = below;
      while (below_c < nrows_ && grid_[below_c * stride + i] == unknown) ++below_c;
      const bool bounded = above >= 0 && below_c < nrows_ && green_or_orange(grid_[above * stride + i]) &&
                           green_or_orange(grid_[below_c * stride + i]);
      if (bounded && below_c - above - 1 <= kMaxLineSamples) {
        // A flat stripe on the ground spans little ground; a robot's upright white side, read
        // as if it lay on the ground, spans much more.
        double ua, va, ub, vb, xa, ya, xb, yb;
        grid_point(i, above + 0.5, &ua, &va);
        grid_point(i, below_c - 0.5, &ub, &vb);
        if (camera.ground_point(ua, va, &xa, &ya) && camera.ground_point(ub, vb, &xb, &yb) &&
            (xa - xb) * (xa - xb) + (ya - yb) * (ya - yb) <= params_.line_max_ground_mm * params_.line_max_ground_mm) {
          for (int k = above + 1; k < below_c; ++k) grid_[k * stride + i] = R(PixelRole::Field);
        }
      }
      j = b + 1;
    }
  }
}

void RobotDetector::find_boundary(const Camera& camera) {
  const std::size_t stride = static_cast<std::size_t>(max_cols_);
  const int run = params_.boundary_run;
  int nvalid = 0, nfree = 0;
  for (int i = 0; i < ncols_; ++i) {
    int g = nrows_;
    int n = 0;
    for (int j = 0; j < nrows_; ++j) {
      if (grid_[j * stride + i] == R(PixelRole::Field)) {
        if (++n >= run) {
          g = j - run + 1;
          break;
        }
      } else {
        n = 0;
      }
    }
    green_start_[static_cast<std::size_t>(i)] = g;
    // Robot colours just above the green start: an occluder stands there, hiding the field's edge.
    std::uint8_t occ = 0;
    if (g < nrows_) {
      double range = 0, dist = 0;
      int lookup = 2;
      if (ground_range(i, g - 0.5, camera, &range, &dist))
        lookup = std::max(2, static_cast<int>(std::ceil(params_.occluder_lookup_mm * camera.fy / range / params_.grid_step)));
      for (int k = 1; k <= lookup && g - k >= 0; ++k) {
        const std::uint8_t r = grid_[(g - k) * stride + i];
        if (r == R(PixelRole::White) || r == R(PixelRole::Red) || r == R(PixelRole::Blue)) {
          occ = 1;
          break;
        }
        if (r == R(PixelRole::Landmark) || r == R(PixelRole::Out) || r == R(PixelRole::Field)) break;
      }
      ++nvalid;
      nfree += !occ;
    }
    occluded_[static_cast<std::size_t>(i)] = occ;
  }
  for (int i = 0; i < ncols_; ++i) top_[static_cast<std::size_t>(i)] = static_cast<float>(nrows_);
  if (nvalid == 0) return;
  mark_dips();
  // A free column's edge is its own green start; an occluded column's (or one without field) is
  // interpolated between the nearest free columns, and runs on flat beyond the last of them.
  const bool use_occluded = nfree < 2;
  auto is_free = [&](int i) {
    return green_start_[static_cast<std::size_t>(i)] < nrows_ && (use_occluded || !occluded_[static_cast<std::size_t>(i)]);
  };
  int prev = -1;
  for (int i = 0; i < ncols_; ++i) {
    if (!is_free(i)) continue;
    const double gi = green_start_[static_cast<std::size_t>(i)];
    top_[static_cast<std::size_t>(i)] = static_cast<float>(gi);
    if (prev < 0) {
      for (int k = 0; k < i; ++k) top_[static_cast<std::size_t>(k)] = static_cast<float>(gi);
    } else {
      const double gp = green_start_[static_cast<std::size_t>(prev)];
      for (int k = prev + 1; k < i; ++k)
        top_[static_cast<std::size_t>(k)] = static_cast<float>(gp + (gi - gp) * (k - prev) / (i - prev));
    }
    prev = i;
  }
  for (int k = prev + 1; k < ncols_; ++k)
    top_[static_cast<std::size_t>(k)] = static_cast<float>(green_start_[static_cast<std::size_t>(prev)]);
}

void RobotDetector::mark_dips() {
  // The carpet is a convex polygon on the ground, and a camera maps the part in front of it to a
  // convex region of the image: the field's edge is a convex function of the grid column (rows
  // grow downwards). Whatever stands in front of the edge can only lower a column's green start,
  // whatever its colour, so the edge is the greatest convex function under the green starts (their
  // lower hull), and a column whose green start lies clearly below it is hidden by an occluder:
  // a black robot against the dark background as well as a white one. Green starts under a
  // landmark (a goal's floor, which is carpet beyond the field's rectangle; a beacon's foot) are
  // left out of the hull.
  const std::size_t stride = static_cast<std::size_t>(max_cols_);
  int nh = 0;
  hull_ok_ = false;
  auto gs = [&](int i) { return static_cast<double>(green_start_[static_cast<std::size_t>(i)]); };
  for (int i = 0; i < ncols_; ++i) {
    const int g = green_start_[static_cast<std::size_t>(i)];
    if (g >= nrows_) continue;
    if (g > 0 && grid_[static_cast<std::size_t>(g - 1) * stride + static_cast<std::size_t>(i)] == R(PixelRole::Landmark))
      continue;
    // Monotone chain, lower hull: drop the last point while it lies on or above the chord.
    while (nh >= 2) {
      const int a = hull_[static_cast<std::size_t>(nh - 2)], b = hull_[static_cast<std::size_t>(nh - 1)];
      const double cross = (b - a) * (gs(i) - gs(a)) - (gs(b) - gs(a)) * (i - a);
      if (cross > 0) break;
      --nh;
    }
    hull_[static_cast<std::size_t>(nh++)] = i;
  }
  if (nh < 2) return;
  hull_ok_ = true;
  for (int k = 0; k + 1 < nh; ++k) {
    const int a = hull_[static_cast<std::size_t>(k)], b = hull_[static_cast<std::size_t>(k + 1)];
    for (int i = a + 1; i < b; ++i) {
      const int g = green_start_[static_cast<std::size_t>(i)];
      const double edge = gs(a) + (gs(b) - gs(a)) * (i - a) / (b - a);
      if (g < nrows_ && g > edge + params_.dip_samples) occluded_[static_cast<std::size_t>(i)] |= kDip;
    }
  }
}

bool RobotDetector::stands(const Group& g, const Camera& camera) const {
  // Its top as high above the ground as a robot at least, were it standing at its foot's distance
  // (horizontal distances from the camera, mm): a ray that meets the ground at r_top passes over
  // the foot's distance r_foot at height h (1 - r_foot / r_top). A flat shadow's top is its far
  // end on the ground, so its height there is low; above the horizon it stands.
  double uf, vf, ut, vt, xf, yf, xt, yt;
  grid_point(0.5 * (g.i0 + g.i1), g.bottom + 0.5, &uf, &vf);
  grid_point(0.5 * (g.i0 + g.i1), g.top - 0.5, &ut, &vt);
  if (!camera.ground_point(uf, vf, &xf, &yf)) return false;
  if (!camera.ground_point(ut, vt, &xt, &yt)) return true;
  const double cx = camera.T[0][3], cy = camera.T[1][3], h = camera.T[2][3];
  const double rf = std::hypot(xf - cx, yf - cy), rt = std::hypot(xt - cx, yt - cy);
  if (rt <= rf) return false;
  return h * (1.0 - rf / rt) >= params_.min_dark_height_mm;
}

bool RobotDetector::past_border(const Group& g) const {
  // Robots stand on the field, in front of its edge: one that reaches up to the edge hides it, so
  // its columns' green starts dip under the field's convex edge. A group reaching the edge whose
  // columns show the edge itself (green starts on the convex edge) stands beyond it: a wall, a
  // person's legs, whatever its colours.
  if (!hull_ok_) return false;
  int on_edge = 0, n = 0;
  for (int i = g.i0; i <= g.i1; ++i) {
    if (green_start_[static_cast<std::size_t>(i)] >= nrows_) continue;
    ++n;
    on_edge += (occluded_[static_cast<std::size_t>(i)] & kDip) == 0;
  }
  return n > 0 && on_edge * 2 > n;
}

void RobotDetector::scan_columns() {
  const std::size_t stride = static_cast<std::size_t>(max_cols_);
  const int frun = params_.field_run;
  const int max_groups = static_cast<int>(groups_.size());
  const std::uint8_t unknown = R(PixelRole::Unknown);
  for (int i = 0; i < ncols_; ++i) {
    Stretch* col = &stretches_[static_cast<std::size_t>(i) * kMaxStretches];
    int n = 0;
    const float top = top_[static_cast<std::size_t>(i)];
    if (top < static_cast<float>(nrows_)) {
      int j0 = std::max(0, static_cast<int>(std::lround(top)));
      while (j0 < nrows_ && grid_[j0 * stride + i] == R(PixelRole::Out)) ++j0;
      int j = j0;
      while (j < nrows_) {
        const std::uint8_t r0 = grid_[j * stride + i];
        if (r0 == R(PixelRole::Out)) break;
        if (field_like(r0) || r0 == unknown) {
          ++j;
          continue;
        }
        // An obstacle stretch: until field_run field samples in a row (unclassified samples
        // neither end nor extend it).
        const int start = j;
        int last = j, fieldrun = 0, colour = 0, other = 0, uniform = 0;
        bool cut = true;
        for (; j < nrows_; ++j) {
          const std::uint8_t r = grid_[j * stride + i];
          if (r == R(PixelRole::Out)) break;
          if (r == unknown) continue;
          if (field_like(r)) {
            if (++fieldrun >= frun) {
              cut = false;
              break;
            }
          } else {
            fieldrun = 0;
            last = j;
            colour += r == R(PixelRole::White) || r == R(PixelRole::Red) || r == R(PixelRole::Blue);
            other += r != R(PixelRole::White);
          }
        }
        int first = start;
        {
          colour = other = uniform = 0;
          for (int k = first; k <= last; ++k) {
            const std::uint8_t r = grid_[k * stride + i];
            if (r == unknown || field_like(r)) continue;
            colour += r == R(PixelRole::White) || r == R(PixelRole::Red) || r == R(PixelRole::Blue);
            other += r != R(PixelRole::White);
            uniform += r == R(PixelRole::Red) || r == R(PixelRole::Blue);
          }
        }
        // A white stretch ending on the field: a dark foot below its last sample (a paw is smaller
        // than the grid step; it may sit a pixel to the side) tells a leg from a line's end.
        if (other == 0 && !cut && map_ != nullptr) {
          const int reach = 2 * params_.grid_step;
          for (int q = 0; q <= reach && other == 0; ++q) {
            double u, v;
            grid_point(i, last + static_cast<double>(q) / params_.grid_step, &u, &v);
            const int pu = static_cast<int>(u + 0.5), pv = static_cast<int>(v + 0.5);
            if (pv < 0 || pv >= height_) break;
            bool green = true;
            for (int du = -1; du <= 1; ++du) {
              const int x = pu + du;
              if (x < 0 || x >= width_) continue;
              const std::uint8_t r = role_[map_->row(pv)[x]];
              if (r == R(PixelRole::Dark)) other = 1;
              green = green && r == R(PixelRole::Field);
            }
            if (green) break;  // the field under the foot
          }
        }
        const bool touches = first <= j0 + 1;
        if (last - first + 1 >= params_.min_stretch || touches) {
          if (n < kMaxStretches) {
            Stretch& s = col[n++];
            s.top = static_cast<std::int16_t>(first);
            s.bottom = static_cast<std::int16_t>(last);
            s.group = -1;
            s.touches_top = touches ? 1 : 0;
            s.cut = cut ? 1 : 0;
            s.landmark_above = first > 0 && grid_[(first - 1) * stride + i] == R(PixelRole::Landmark) ? 1 : 0;
            s.colour = static_cast<std::uint8_t>(std::min(colour, 255));
            s.other = static_cast<std::uint8_t>(std::min(other, 255));
            s.uniform = static_cast<std::uint8_t>(std::min(uniform, 255));
            s.top_out = first == 0 || grid_[(first - 1) * stride + i] == R(PixelRole::Out) ? 1 : 0;
          } else {
            ++dropped_;
          }
        }
        if (cut) break;
        ++j;
      }
    }
    nstretch_[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(n);

    // Group with the previous column: overlapping stretches that end at a similar row.
    const Stretch* prev = i > 0 ? &stretches_[static_cast<std::size_t>(i - 1) * kMaxStretches] : nullptr;
    const int nprev = i > 0 ? nstretch_[static_cast<std::size_t>(i - 1)] : 0;
    bool claimed[kMaxStretches] = {false, false, false, false};
    for (int k = 0; k < n; ++k) {
      Stretch& s = col[k];
      const int len = s.bottom - s.top + 1;
      int best = -1, best_diff = 1 << 30;
      for (int q = 0; q < nprev; ++q) {
        const Stretch& p = prev[q];
        if (claimed[q] || p.group < 0) continue;
        if (p.top > s.bottom + 1 || p.bottom + 1 < s.top) continue;
        const int plen = p.bottom - p.top + 1;
        const double tol = std::max(1.0, params_.bottom_tolerance * std::max(len, plen));
        const int diff = std::abs(p.bottom - s.bottom);
        if (diff <= tol && diff < best_diff) {
          best = q;
          best_diff = diff;
        }
      }
      int gidx;
      if (best >= 0) {
        claimed[best] = true;
        gidx = prev[best].group;
      } else {
        if (ngroups_ >= max_groups) {
          ++dropped_;
          continue;
        }
        gidx = ngroups_++;
        Group& ng = groups_[static_cast<std::size_t>(gidx)];
        ng = Group{};
        ng.i0 = i;
        ng.top = s.top;
        ng.bottom = s.bottom;
        ng.parent = gidx;
        ng.foot_state = -1;
      }
      s.group = static_cast<std::int16_t>(gidx);
      Group& g = groups_[static_cast<std::size_t>(gidx)];
      g.i1 = i;
      g.top = std::min(g.top, static_cast<int>(s.top));
      g.bottom = std::max(g.bottom, static_cast<int>(s.bottom));
      g.touches += s.touches_top;
      g.cuts += s.cut;
      g.landmarks += s.landmark_above;
      g.count += 1;
      g.samples += len;
      g.colour += s.colour;
      g.other += s.other;
      g.uniform += s.uniform;
      g.top_out += s.top_out;
    }
  }
}

int RobotDetector::root(int g) {
  while (groups_[static_cast<std::size_t>(g)].parent != g) {
    Group& x = groups_[static_cast<std::size_t>(g)];
    x.parent = groups_[static_cast<std::size_t>(x.parent)].parent;
    g = x.parent;
  }
  return g;
}

void RobotDetector::join(int ra, int rb) {
  Group& A = groups_[static_cast<std::size_t>(ra)];
  Group& B = groups_[static_cast<std::size_t>(rb)];
  A.i0 = std::min(A.i0, B.i0);
  A.i1 = std::max(A.i1, B.i1);
  A.top = std::min(A.top, B.top);
  A.bottom = std::max(A.bottom, B.bottom);
  A.touches += B.touches;
  A.cuts += B.cuts;
  A.landmarks += B.landmarks;
  A.count += B.count;
  A.samples += B.samples;
  A.colour += B.colour;
  A.other += B.other;
  A.uniform += B.uniform;
  A.top_out += B.top_out;
  A.foot_state = -1;
  B.parent = ra;
}

bool RobotDetector::adjacent(const Group& a, const Group& b) const {
  if (a.top > b.bottom + 1 || b.top > a.bottom + 1) return false;
  if (b.i0 <= a.i1 + 1 && a.i0 <= b.i1 + 1) return true;
  return bridged(a, b);
}

void RobotDetector::merge_groups(const Camera& camera) {
  // Neighbouring groups that are one robot: (a) both stand on the ground at nearly the same
  // distance (legs seen at an angle); (b) a narrow one floats at a head's height above the
  // other's ground point (the head over the field); (c) one floats between two that stand at
  // nearly the same distance (the belly between the legs). Never wider than one robot.
  const double cam_h = camera.T[2][3];
  const double step = params_.grid_step;
  struct Foot {
    bool ok;
    double range, dist;
  };
  auto foot = [&](int gi) {  // cached in the group until it grows
    Group& g = groups_[static_cast<std::size_t>(gi)];
    if (g.foot_state < 0)
      g.foot_state = ground_range(0.5 * (g.i0 + g.i1), g.bottom + 0.5, camera, &g.foot_range, &g.foot_dist) ? 1 : 0;
    return Foot{g.foot_state == 1, g.foot_range, g.foot_dist};
  };
  auto width_mm = [&](int i0, int i1, double range) { return (i1 - i0 + 1) * step * range / camera.fx; };
  // Only white, touching neither the boundary nor the image's top: a stretch of field line (seen
  // along its length, or near the feet) that must not join a robot.
  auto is_line = [&](const Group& g) {
    return g.other * 30 < g.samples && g.touches * 2 < g.count && g.top_out * 2 < g.count;
  };
  auto pair_pass = [&](bool same_rule, bool part_rule) {
    bool changed = false;
    for (int a = 0; a < ngroups_; ++a) {
      for (int b = a + 1; b < ngroups_; ++b) {
        const int ra = root(a), rb = root(b);
        if (ra == rb) continue;
        const Group& A = groups_[static_cast<std::size_t>(ra)];
        const Group& B = groups_[static_cast<std::size_t>(rb)];
        if (is_line(A) || is_line(B) || !adjacent(A, B)) continue;
        const bool a_lower = A.bottom >= B.bottom;
        const Group& L = a_lower ? A : B;
        const Group& U = a_lower ? B : A;
        const Foot fl = foot(a_lower ? ra : rb), fu = foot(a_lower ? rb : ra);
        if (!fl.ok) continue;
        const int i0 = std::min(A.i0, B.i0), i1 = std::max(A.i1, B.i1);
        if (width_mm(i0, i1, fl.range) > params_.max_robot_extent_mm) continue;
        bool merge = same_rule && fu.ok && std::fabs(fu.dist - fl.dist) <= params_.same_robot_mm;
        // A part floats over the ground point of a robot whose feet are in view (a group cut by the
        // image's bottom edge has no foot to measure from); a lower end that sees no ground at all
        // is above the camera, so it cannot be a robot standing farther away.
        if (!merge && part_rule && L.cuts * 2 < L.count) {
          const double z = fu.ok && fu.dist > 0 ? cam_h * (1.0 - fl.dist / fu.dist) : cam_h + 1.0;
          merge = (!fu.ok || (z >= params_.part_min_height_mm && z <= params_.part_height_mm)) &&
                  width_mm(U.i0, U.i1, fl.range) <= params_.part_width_mm;
        }
        if (!merge) continue;
        join(ra, rb);
        changed = true;
      }
    }
    return changed;
  };
  // (c) valleys: a group between two neighbours that stand at nearly the same distance.
  auto valley_pass = [&]() {
    bool changed = false;
    for (int b = 0; b < ngroups_; ++b) {
      const int rb = root(b);
      if (rb != b) continue;
      const Group& B = groups_[static_cast<std::size_t>(rb)];
      int left = -1, right = -1;
      for (int a = 0; a < ngroups_; ++a) {
        const int ra = root(a);
        if (ra != a || ra == rb) continue;
        const Group& A = groups_[static_cast<std::size_t>(ra)];
        if (A.bottom <= B.bottom || is_line(A) || !adjacent(A, B)) continue;
        if (A.i1 < B.i0 + (B.i1 - B.i0) / 2) left = ra;
        else if (A.i0 > B.i0 + (B.i1 - B.i0) / 2) right = ra;
      }
      if (left < 0 || right < 0) continue;
      const Foot fa = foot(left), fc = foot(right);
      if (!fa.ok || !fc.ok || std::fabs(fa.dist - fc.dist) > params_.same_robot_mm) continue;
      const int i0 = groups_[static_cast<std::size_t>(left)].i0, i1 = groups_[static_cast<std::size_t>(right)].i1;
      if (width_mm(i0, i1, std::min(fa.range, fc.range)) > params_.max_robot_extent_mm) continue;
      join(left, rb);
      join(left, right);
      changed = true;
    }
    return changed;
  };
  // Pieces that stand at one distance first: a far robot's pieces, once joined, are too wide to
  // pass for the head of a nearer robot in front of it.
  for (int pass = 0; pass < 4 && pair_pass(true, false); ++pass) {
  }
  for (int pass = 0; pass < 4 && (valley_pass() | pair_pass(false, true)); ++pass) {
  }
  for (int pass = 0; pass < 4 && pair_pass(true, false); ++pass) {
  }
}

bool RobotDetector::bridged(const Group& a, const Group& b) const {
  // Groups apart by a few columns are one robot when robot colours fill every column between them
  // over their rows and the rows above (its body above legs that stand apart on the field).
  const Group& l = a.i1 < b.i0 ? a : b;
  const Group& r = a.i1 < b.i0 ? b : a;
  // Legs hanging from the image's top edge, each on its (dark) foot: the body joining them is out
  // of view. (Lines running to the edge have no feet.)
  if (a.top_out * 2 >= a.count && b.top_out * 2 >= b.count && a.other > 0 && b.other > 0) return true;
  if (r.i0 - l.i1 - 1 > 3) return false;
  const std::size_t stride = static_cast<std::size_t>(max_cols_);
  constexpr int kAbove = 6;  // samples above the groups where the body may join them
  const int j0 = std::max(0, std::min(l.top, r.top) - kAbove), j1 = std::max(l.bottom, r.bottom);
  for (int i = l.i1 + 1; i < r.i0; ++i) {
    bool found = false;
    for (int j = j0; j <= j1 && !found; ++j) {
      const std::uint8_t q = grid_[j * stride + i];
      found = q == R(PixelRole::White) || q == R(PixelRole::Red) || q == R(PixelRole::Blue);
    }
    if (!found) return false;
  }
  return true;
}

void RobotDetector::boundary_rows() {
  // The boundary polyline (each column's boundary, half a sample up) in image coordinates,
  // rasterised per image column: a pixel is below the boundary when v >= below_row_[u]. Where
  // the polyline folds back (a steep boundary under a strong roll), the higher row wins.
  constexpr float kNone = 1e9f;
  for (int u = 0; u < width_; ++u) row_tmp_[static_cast<std::size_t>(u)] = kNone;
  double pu = 0, pv = 0;
  for (int i = 0; i < ncols_; ++i) {
    double u, v;
    grid_point(i, top_[static_cast<std::size_t>(i)] - 0.5, &u, &v);
    if (i == 0) {
      pu = u;
      pv = v;
    }
    const double a = std::min(pu, u), b = std::max(pu, u);
    const int ua = std::max(0, static_cast<int>(std::ceil(a))), ub = std::min(width_ - 1, static_cast<int>(std::floor(b)));
    for (int x = ua; x <= ub; ++x) {
      const double f = b > a ? (x - pu) / (u - pu) : 0.0;
      const float vv = static_cast<float>(pv + f * (v - pv));
      float& cell = row_tmp_[static_cast<std::size_t>(x)];
      cell = std::min(cell, vv);
    }
    pu = u;
    pv = v;
  }
  // Columns the polyline does not reach (beyond its ends) take the nearest reached value.
  float last = kNone;
  for (int u = 0; u < width_; ++u) {
    float& c = row_tmp_[static_cast<std::size_t>(u)];
    if (c < kNone) last = c;
    else if (last < kNone) c = last;
  }
  last = kNone;
  for (int u = width_ - 1; u >= 0; --u) {
    float& c = row_tmp_[static_cast<std::size_t>(u)];
    if (c < kNone) last = c;
    else c = last;
  }
  for (int u = 0; u < width_; ++u) {
    const float c = row_tmp_[static_cast<std::size_t>(u)];
    below_row_[static_cast<std::size_t>(u)] =
        c >= static_cast<float>(height_) ? height_ : std::max(0, static_cast<int>(std::ceil(c)));
  }
}

RobotDetector::TopScan RobotDetector::scan_top(const Group& g, double range_mm, const Camera& camera) const {
  // Follow robot colours (white, red, blue) up from each touching stretch's top, bridging dark
  // gaps up to top_gap_mm; the background above the field is dark, so the colours end the robot.
  // Never above a robot's height over its foot, and a lone sample (noise) does not extend it.
  const std::size_t stride = static_cast<std::size_t>(max_cols_);
  const int budget = std::max(1, static_cast<int>(std::ceil(params_.top_gap_mm * camera.fy / range_mm / params_.grid_step)));
  TopScan ts;
  ts.top = nrows_;
  int j_cap = 0;
  {
    double u, v, x, y;
    grid_point(0.5 * (g.i0 + g.i1), g.bottom + 0.5, &u, &v);
    if (camera.ground_point(u, v, &x, &y)) {
      const double pt[3] = {x, y, 1.3 * params_.robot_height_mm};
      double uu, vv;
      if (camera.project(pt, &uu, &vv)) {
        const double t = (uu - cu_) * nu_ + (vv - cv_) * nv_;
        j_cap = std::max(0, static_cast<int>(std::floor((t - t0_) / params_.grid_step)));
      }
    }
  }
  auto robot_colour = [&](int i, int j) {
    if (j < 0) return false;
    const std::uint8_t r = grid_[j * stride + i];
    return r == R(PixelRole::White) || r == R(PixelRole::Red) || r == R(PixelRole::Blue);
  };
  for (int i = g.i0; i <= g.i1; ++i) {
    const Stretch* col = &stretches_[static_cast<std::size_t>(i) * kMaxStretches];
    for (int k = 0; k < nstretch_[static_cast<std::size_t>(i)]; ++k) {
      const Stretch& s = col[k];
      if (!s.touches_top || s.group < 0) continue;
      if (s.top_out) {
        ts.top = std::min(ts.top, static_cast<int>(s.top));
        ts.out = true;
        continue;
      }
      int gap = 0;
      for (int j = s.top - 1; j >= j_cap; --j) {
        const std::uint8_t r = grid_[j * stride + i];
        if (robot_colour(i, j)) {
          const bool lone = gap > 0 && !robot_colour(i, j - 1);
          if (lone) {
            if (++gap > budget) break;
            continue;
          }
          ts.top = std::min(ts.top, j);
          ts.colour = true;
          if (gap > 0) ++ts.evidence;  // a dark part bridged between robot colours
          if (r != R(PixelRole::White)) ++ts.uniform;
          gap = 0;
        } else if (r == R(PixelRole::Dark) || r == R(PixelRole::Unknown)) {
          if (++gap > budget) break;
        } else {
          if (r == R(PixelRole::Out)) {
            ts.top = std::min(ts.top, j + 1);
            ts.out = true;
          } else if (r == R(PixelRole::Landmark) && gap == 0) {
            ++ts.landmark;  // colours end at a beacon's band or a goal
          }
          break;
        }
      }
    }
  }
  ts.evidence += ts.uniform;
  return ts;
}

void RobotDetector::form_box(int gi, const ImageView& map, const Camera& camera) {
  const Group& g = groups_[static_cast<std::size_t>(gi)];
  // The white base of a beacon, under its coloured bands (a robot in front of a goal has its
  // uniform and dark parts too).
  if (g.landmarks * 2 > g.count && g.uniform == 0) return;
  const bool touches = g.touches * 2 >= g.count;
  if (touches && past_border(g)) return;
  if (g.colour < params_.min_colour_fraction * g.samples || g.colour == 0) {
    // Dark: a black or dark grey robot, or a shadow, or the background. Geometry tells them apart:
    // it hides the field's edge (the columns dip under the field's convex boundary), or it stands
    // up from the ground at its own distance.
    int dips = 0;
    for (int i = g.i0; i <= g.i1; ++i) dips += (occluded_[static_cast<std::size_t>(i)] & kDip) != 0;
    const bool hides_edge = touches && dips * 2 >= g.i1 - g.i0 + 1;
    if (!hides_edge && !stands(g, camera)) return;
  }
  double range0, dist0;
  if (!ground_range(0.5 * (g.i0 + g.i1), g.bottom + 0.5, camera, &range0, &dist0)) return;
  int top = g.top;
  bool estimated = false;
  TopScan ts;
  if (touches) {
    ts = scan_top(g, range0, camera);
    if (ts.top < top || ts.out) top = std::min(top, ts.top);
    else estimated = true;  // nothing of the robot's colours above: its top is hidden
  }
  // Only white, below the boundary and above it: a line seen along its length (to the image's
  // edge), a beacon's base under its bands. Robots show their uniform or dark parts.
  if (g.other * 30 < g.samples && ts.evidence == 0) return;  // (a stray dark pixel is noise)
  // A beacon: white up to its coloured bands, and no uniform anywhere.
  if (ts.landmark * 2 > g.count && g.uniform == 0 && ts.uniform == 0) return;

  // The group's grid parallelogram, one sample wider on each side (the true edges lie between
  // the group's outer samples and the field samples beside them), as an image window.
  double wu0 = 1e30, wv0 = 1e30, wu1 = -1e30, wv1 = -1e30;
  const double ci[2] = {g.i0 - 1.0, g.i1 + 1.0};
  const double cj[2] = {top - 1.0, g.bottom + 1.0};
  for (double i : ci)
    for (double j : cj) {
      double u, v;
      grid_point(i, j, &u, &v);
      wu0 = std::min(wu0, u);
      wu1 = std::max(wu1, u);
      wv0 = std::min(wv0, v);
      wv1 = std::max(wv1, v);
    }
  int u0 = std::max(0, static_cast<int>(std::ceil(wu0)));
  int u1 = std::min(width_ - 1, static_cast<int>(std::floor(wu1)));
  int v0 = std::max(0, static_cast<int>(std::ceil(wv0)));
  int v1 = std::min(height_ - 1, static_cast<int>(std::floor(wv1)));
  if (u0 > u1 || v0 > v1) return;

  // Full-resolution edges: a pixel is the robot's when it is an obstacle below the field
  // boundary, or of a robot colour above it (the background there is dark).
  const int need = std::max(1, params_.edge_pixels);
  auto robot_pixel = [&](int u, int v) {
    const std::uint8_t r = role_[map.row(v)[u]];
    if (r == R(PixelRole::White) || r == R(PixelRole::Red) || r == R(PixelRole::Blue)) return true;
    return r == R(PixelRole::Dark) && below_boundary(u, v);
  };
  auto row_count = [&](int v, int a, int b) {
    int c = 0;
    for (int u = a; u <= b && c < need; ++u) c += robot_pixel(u, v);
    return c;
  };
  auto col_count = [&](int u, int a, int b) {
    int c = 0;
    for (int v = a; v <= b && c < need; ++v) c += robot_pixel(u, v);
    return c;
  };
  while (v1 > v0 && row_count(v1, u0, u1) < need) --v1;
  while (u0 < u1 && col_count(u0, v0, v1) < need) ++u0;
  while (u1 > u0 && col_count(u1, v0, v1) < need) --u1;
  if (!estimated)
    while (v0 < v1 && row_count(v0, u0, u1) < need) ++v0;

  // Grow over robot colours above the field boundary: a head overhanging the field's edge, a
  // body above legs; no wider than one robot, no higher than a robot stands.
  {
    auto above = [&](int u, int v) {
      const std::uint8_t r = role_[map.row(v)[u]];
      return (r == R(PixelRole::White) || r == R(PixelRole::Red) || r == R(PixelRole::Blue)) && !below_boundary(u, v);
    };
    const double max_w = params_.max_robot_extent_mm * camera.fx / range0;
    int vcap = 0;
    const int box0[4] = {u0, v0, u1, v1};
    double g0[2], d0;
    if (box_ground_point(camera, box0, g0, &d0)) {
      const double pt[3] = {g0[0], g0[1], 1.3 * params_.robot_height_mm};
      double uu, vv;
      if (camera.project(pt, &uu, &vv)) vcap = std::max(0, static_cast<int>(std::floor(vv)));
    }
    auto col_above = [&](int u) {
      int c = 0;
      for (int v = v0; v <= v1 && c < need; ++v) c += above(u, v);
      return c;
    };
    // A head overhangs by less than its own width; more is another robot behind this one.
    const int reach = static_cast<int>(params_.overhang_mm * camera.fx / range0);
    const int u0_start = u0, u1_start = u1;
    while (u0 > 0 && u0_start - u0 < reach && u1 - u0 + 1 < max_w && col_above(u0 - 1) >= need) --u0;
    while (u1 < width_ - 1 && u1 - u1_start < reach && u1 - u0 + 1 < max_w && col_above(u1 + 1) >= need) ++u1;
    if (!estimated) {
      auto row_above = [&](int v) {
        int c = 0;
        for (int u = u0; u <= u1 && c < need; ++u) c += above(u, v);
        return c;
      };
      while (v0 > vcap && row_above(v0 - 1) >= need) --v0;
    }
  }

  RobotPercept p;
  p.bbox[0] = u0;
  p.bbox[1] = v0;
  p.bbox[2] = u1;
  p.bbox[3] = v1;
  if (!box_ground_point(camera, p.bbox, p.ground, &p.distance)) return;
  const double gx = p.ground[0], gy = p.ground[1];
  const double range = std::sqrt((gx - camera.T[0][3]) * (gx - camera.T[0][3]) +
                                 (gy - camera.T[1][3]) * (gy - camera.T[1][3]) + camera.T[2][3] * camera.T[2][3]);
  if (estimated) {
    const double pt[3] = {gx, gy, params_.robot_height_mm};
    double u, vt;
    if (camera.project(pt, &u, &vt)) p.bbox[1] = std::max(0, std::min(p.bbox[1], static_cast<int>(std::lround(vt))));
    p.top_estimated = true;
  }
  p.cut = p.bbox[0] == 0 || p.bbox[1] == 0 || p.bbox[2] == width_ - 1 || p.bbox[3] == height_ - 1;
  const bool cut_side = p.bbox[0] == 0 || p.bbox[2] == width_ - 1;
  const bool cut_bottom = p.bbox[3] == height_ - 1;
  const double width_mm = (p.bbox[2] - p.bbox[0] + 1) * range / camera.fx;
  if (width_mm > params_.max_width_mm && !cut_bottom) return;
  if (!cut_side && width_mm < params_.min_width_mm) return;
  const double height_mm = (p.bbox[3] - p.bbox[1] + 1) * range / camera.fy;
  if (height_mm < params_.min_height_mm && p.bbox[1] > 0 && !cut_bottom) return;
  if (height_mm > params_.max_height_mm && p.bbox[1] > 0 && !cut_bottom) return;

  p.columns = g.count;
  p.team = robot_team(map, p.bbox, range, camera.fx, camera.fy, params_, classes_, &p.red_pixels, &p.blue_pixels);
  if (num_candidates_ >= static_cast<int>(candidates_.size())) {
    ++dropped_;
    return;
  }
  candidates_[static_cast<std::size_t>(num_candidates_++)] = p;
}

void RobotDetector::select_robots() {
  // A box lying mostly inside a larger one is a piece of that robot (a thigh, the belly) whose
  // group did not merge; the larger box already covers it.
  auto area = [](const RobotPercept& r) {
    return static_cast<long>(r.bbox[2] - r.bbox[0] + 1) * static_cast<long>(r.bbox[3] - r.bbox[1] + 1);
  };
  for (int a = 0; a < num_candidates_; ++a) keep_[static_cast<std::size_t>(a)] = 1;
  for (int a = 0; a < num_candidates_; ++a) {
    const RobotPercept& A = candidates_[static_cast<std::size_t>(a)];
    for (int b = 0; b < num_candidates_; ++b) {
      if (a == b || !keep_[static_cast<std::size_t>(b)]) continue;
      const RobotPercept& B = candidates_[static_cast<std::size_t>(b)];
      const long aa = area(A), ab = area(B);
      if (ab < aa || (ab == aa && b > a)) continue;  // only a larger box contains
      const long iw = std::min(A.bbox[2], B.bbox[2]) - std::max(A.bbox[0], B.bbox[0]) + 1;
      const long ih = std::min(A.bbox[3], B.bbox[3]) - std::max(A.bbox[1], B.bbox[1]) + 1;
      if (iw > 0 && ih > 0 && static_cast<double>(iw * ih) >= params_.max_contained * static_cast<double>(aa)) {
        keep_[static_cast<std::size_t>(a)] = 0;
        break;
      }
    }
  }
  int n = 0;
  for (int a = 0; a < num_candidates_; ++a)
    if (keep_[static_cast<std::size_t>(a)]) candidates_[static_cast<std::size_t>(n++)] = candidates_[static_cast<std::size_t>(a)];
  // Nearest first; beyond the output's capacity, the farthest are dropped and counted.
  std::sort(candidates_.begin(), candidates_.begin() + n,
            [](const RobotPercept& a, const RobotPercept& b) { return a.distance < b.distance; });
  num_robots_ = std::min(n, static_cast<int>(robots_.size()));
  dropped_ += n - num_robots_;
  std::copy(candidates_.begin(), candidates_.begin() + num_robots_, robots_.begin());
}

int robot_team(const ImageView& map, const int bbox[4], double range_mm, double fx, double fy,
               const RobotParams& params, const RobotClasses& classes, int* red_pixels, int* blue_pixels) {
  int red = 0, blue = 0;
  const int u0 = std::max(0, bbox[0]), u1 = std::min(map.width - 1, bbox[2]);
  const int v0 = std::max(0, bbox[1]), v1 = std::min(map.height - 1, bbox[3]);
  for (int v = v0; v <= v1; ++v) {
    const std::uint8_t* r = map.row(v);
    for (int u = u0; u <= u1; ++u) {
      red += r[u] == classes.red;
      blue += r[u] == classes.blue;
    }
  }
  if (red_pixels) *red_pixels = red;
  if (blue_pixels) *blue_pixels = blue;
  const double px_per_mm2 = range_mm > 0 ? (fx / range_mm) * (fy / range_mm) : 0.0;
  const double need = std::max(static_cast<double>(params.min_red_pixels), params.min_red_area_mm2 * px_per_mm2);
  return (red >= need && red >= blue) ? 0 : 1;
}

bool box_ground_point(const Camera& camera, const int bbox[4], double ground[2], double* distance) {
  double x, y;
  if (!camera.ground_point(0.5 * (bbox[0] + bbox[2]), bbox[3], &x, &y)) return false;
  ground[0] = x;
  ground[1] = y;
  *distance = std::hypot(x, y);
  return true;
}

void detect_ball(const Region* regions, int head, int width, int height, const Camera& camera,
                 const BallParams& params, BallPercept* out) {
  *out = BallPercept{};
  if (regions == nullptr) return;
  const double rball = 0.5 * params.diameter_mm;
  double best = 0;
  int k = 0;
  for (int idx = head; idx >= 0 && k < params.max_candidates; idx = regions[idx].next, ++k) {
    const Region& r = regions[idx];
    if (r.area < params.min_area) break;  // largest first: the rest are smaller
    const int w = r.x1 - r.x0 + 1, h = r.y1 - r.y0 + 1;
    const bool cut_l = r.x0 == 0, cut_r = r.x1 == width - 1, cut_t = r.y0 == 0, cut_b = r.y1 == height - 1;
    const bool cut = cut_l || cut_r || cut_t || cut_b;
    const double r_box = 0.5 * std::max(w, h);
    const double r_area = std::sqrt(r.area / kPi);
    double u = r.cx, v = r.cy, rad;
    double fill = r.area / (kPi * r_box * r_box);
    const double aspect = static_cast<double>(std::min(w, h)) / std::max(w, h);
    if (!cut && fill >= 0.7 && aspect >= 0.8) {
      rad = std::max(r_area, 0.5);  // a whole disc: its area measures the radius best
    } else {
      // Part of the disc is hidden (image border or an occluder): the longer side is a diameter
      // when less than half is hidden; the centre sits that radius in from the uncut edges.
      rad = r_box;
      if (w >= h) {
        u = 0.5 * (r.x0 + r.x1);
        if (cut_t && !cut_b) v = r.y1 + 0.5 - rad;
        else if (cut_b && !cut_t) v = r.y0 - 0.5 + rad;
      } else {
        v = 0.5 * (r.y0 + r.y1);
        if (cut_l && !cut_r) u = r.x1 + 0.5 - rad;
        else if (cut_r && !cut_l) u = r.x0 - 0.5 + rad;
      }
      if (!cut && aspect < params.min_aspect) continue;
    }
    fill = r.area / (kPi * rad * rad);
    if (fill < params.min_fill) continue;
    double x, y, range;
    if (!ray_to_plane(camera, u, v, rball, &x, &y, &range)) continue;
    const double expected = rball * std::sqrt(camera.fx * camera.fy) / range;
    const double ratio = rad / expected;
    if (ratio < params.min_size_ratio || ratio > params.max_size_ratio) continue;
    const double size_q = ratio < 1 ? ratio : 1.0 / ratio;
    const double score = std::min(1.0, fill) * (cut ? 0.8 : aspect) * std::sqrt(size_q);
    const double merit = score * std::sqrt(static_cast<double>(r.area));
    if (merit <= best) continue;
    best = merit;
    out->found = true;
    out->u = u;
    out->v = v;
    out->radius_px = rad;
    out->ground[0] = x;
    out->ground[1] = y;
    out->distance = std::hypot(x, y);
    out->area = r.area;
    out->score = score;
    out->cut = cut;
  }
}

}  // namespace cmdash

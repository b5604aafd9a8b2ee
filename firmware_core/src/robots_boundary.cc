// Step 3 of the robot detector (docs/robots.md): the field boundary per grid column (green starts,
// occluders just above them, the convex edge and the columns dipping under it), and the boundary
// rasterised per image column.
#include "robots_internal.h"

namespace cmdash {

using robots_detail::field_like;
using robots_detail::green_or_orange;
using robots_detail::R;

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

}  // namespace cmdash

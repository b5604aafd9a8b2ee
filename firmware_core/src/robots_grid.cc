// Steps 1-2 of the robot detector (docs/robots.md): the class map sampled on the horizon-aligned
// grid, and field lines removed from its columns.
#include "robots_internal.h"

namespace cmdash {

using robots_detail::field_like;
using robots_detail::green_or_orange;
using robots_detail::R;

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

}  // namespace cmdash

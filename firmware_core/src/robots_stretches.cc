// Step 4 of the robot detector (docs/robots.md): obstacle stretches down each grid column from its
// field boundary, grouped with the previous column's stretches.
#include "robots_internal.h"

namespace cmdash {

using robots_detail::field_like;
using robots_detail::green_or_orange;
using robots_detail::R;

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

}  // namespace cmdash

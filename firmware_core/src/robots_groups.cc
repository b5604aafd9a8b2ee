// Step 5 of the robot detector (docs/robots.md): neighbouring groups that are one robot, merged by
// physical rules read through the camera (union-find over the groups).
#include "robots_internal.h"

namespace cmdash {

using robots_detail::field_like;
using robots_detail::green_or_orange;
using robots_detail::R;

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

}  // namespace cmdash

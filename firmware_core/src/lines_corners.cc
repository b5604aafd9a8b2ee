// Step 8: L, T and X corners where lines meet (docs/vision.md).
#include "lines_internal.h"

namespace cmdash {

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

}  // namespace cmdash

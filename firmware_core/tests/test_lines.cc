// The line stage on class maps rendered here by projecting ground geometry through the camera.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <vector>

#include "cmdash/lines.h"
#include "ers7_camera.h"

namespace {

constexpr int kW = 208, kH = 160;
constexpr std::uint8_t kNone = 0, kGreen = 1, kWhite = 2, kRed = 7;
constexpr double kPi = 3.14159265358979323846;
const cmdash::LineClasses kClasses{kGreen, kWhite, kNone};

// The ERS-7 camera (tests/ers7_camera.h), 100 mm ahead of the robot's origin unless told.
cmdash::Camera ers7(double height, double tilt, double pan = 0, double roll = 0, double x0 = 100) {
  return cmdash_testing::ers7_camera(height, tilt, pan, roll, x0);
}

// A class map: each pixel's ground point (robot frame) classified by `ground`, 3 x 3 samples a pixel
// with the majority's class (else none), void above the horizon.
std::vector<std::uint8_t> render(const cmdash::Camera& cam, const std::function<std::uint8_t(double, double)>& ground,
                                 std::uint8_t sky = 9) {
  std::vector<std::uint8_t> m(static_cast<std::size_t>(kW) * kH, sky);
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      int votes[256] = {0};
      int n = 0;
      for (int a = -1; a <= 1; ++a)
        for (int b = -1; b <= 1; ++b) {
          double x, y;
          if (!cam.ground_point(u + a / 3.0, v + b / 3.0, &x, &y)) continue;
          ++votes[ground(x, y)];
          ++n;
        }
      if (n < 9) continue;
      int best = 0;
      for (int k = 1; k < 256; ++k)
        if (votes[k] > votes[best]) best = k;
      m[static_cast<std::size_t>(v) * kW + u] = votes[best] >= 5 ? static_cast<std::uint8_t>(best) : kNone;
    }
  return m;
}

double seg_dist(double px, double py, double ax, double ay, double bx, double by) {
  const double dx = bx - ax, dy = by - ay;
  double t = ((px - ax) * dx + (py - ay) * dy) / (dx * dx + dy * dy);
  t = t < 0 ? 0 : t > 1 ? 1 : t;
  return std::hypot(px - ax - t * dx, py - ay - t * dy);
}

// Distance (px) of image point p from the image of the ground line through robot-frame a, b.
double image_dist_to_ground_line(const cmdash::Camera& cam, const float p[2], double ax, double ay, double bx,
                                 double by) {
  double u1, v1, u2, v2;
  const double A[3] = {ax, ay, 0}, B[3] = {bx, by, 0};
  cam.project(A, &u1, &v1);
  cam.project(B, &u2, &v2);
  const double dx = u2 - u1, dy = v2 - v1, L = std::hypot(dx, dy);
  return std::fabs((p[0] - u1) * dy - (p[1] - v1) * dx) / L;
}

cmdash::ImageView view(const std::vector<std::uint8_t>& m) { return cmdash::make_view(m.data(), kW, kH, 1); }

TEST(Lines, OneStraightLineIsItsCentreSegment) {
  const cmdash::Camera cam = ers7(220, 0.5, 0.15);
  // A line 25 mm wide along robot y at x = 500 mm.
  const auto m = render(cam, [](double x, double) { return std::fabs(x - 500) < 12.5 ? kWhite : kGreen; });
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  ASSERT_EQ(det.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
  ASSERT_EQ(det.num_lines(), 1);
  const cmdash::LinePercept& L = det.lines()[0];
  for (int e = 0; e < 2; ++e) {
    EXPECT_LT(image_dist_to_ground_line(cam, L.image[e], 500, -1000, 500, 1000), 0.5);
    ASSERT_TRUE(L.has_robot);
    EXPECT_NEAR(L.robot[e][0], 500, 6.0);
  }
  EXPECT_NEAR(L.width_px, L.expected_width_px, 1.5);
  EXPECT_EQ(det.num_corners(), 0);
  EXPECT_FALSE(det.circle().found);
  EXPECT_FALSE(det.stats().overflow());
}

TEST(LinesPaint, TheMedianRatioOfTheWideLinesTimesTheNominalWidth) {
  cmdash::LineParams p;  // 25 mm nominal, 20-30 mm, lines at least 4 px, two of them
  float scratch[8];
  int used = -1;
  {
    // Three wide lines measured 1.12 x their nominal projection (one pair an outlier), one too narrow.
    const float meas[5] = {5.6f, 11.2f, 30.0f, 1.0f, 8.96f};
    const float expd[5] = {5.0f, 10.0f, 6.0f, 2.0f, 8.0f};
    EXPECT_NEAR(cmdash::frame_paint_width_mm(p, meas, expd, 5, scratch, &used), 28.0, 1e-4);
    EXPECT_EQ(used, 4);
  }
  {
    // Clamped to the range lines are painted in.
    const float meas[2] = {2.0f, 2.0f}, expd[2] = {5.0f, 5.0f};
    EXPECT_DOUBLE_EQ(cmdash::frame_paint_width_mm(p, meas, expd, 2, scratch, &used), 20.0);
  }
  {
    // One wide line is not enough: the nominal width.
    const float meas[2] = {7.0f, 3.0f}, expd[2] = {5.0f, 3.0f};
    EXPECT_DOUBLE_EQ(cmdash::frame_paint_width_mm(p, meas, expd, 2, scratch, &used), 25.0);
    EXPECT_EQ(used, 0);
    p.paint_min_lines = 0;  // off
    const float m2[2] = {6.0f, 6.0f}, e2[2] = {5.0f, 5.0f};
    EXPECT_DOUBLE_EQ(cmdash::frame_paint_width_mm(p, m2, e2, 2, scratch, &used), 25.0);
  }
}

TEST(LinesPaint, TheFrameShowsItsPaintWidth) {
  // Near lines painted 21 and 29 mm wide: the detector measures the frame's paint from them.
  const cmdash::Camera cam = ers7(240, 0.6, 0.1);
  for (const double wmm : {21.0, 29.0}) {
    const auto m = render(cam, [wmm](double x, double y) {
      return std::fabs(x - 400) < 0.5 * wmm || std::fabs(y - 150) < 0.5 * wmm || std::fabs(x - 650) < 0.5 * wmm
                 ? kWhite
                 : kGreen;
    });
    cmdash::LineDetector det;
    ASSERT_TRUE(det.init(kW, kH));
    ASSERT_EQ(det.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
    EXPECT_GE(det.stats().paint_lines, 2);
    EXPECT_NEAR(det.stats().paint_mm, wmm, 2.5) << wmm;
  }
}

TEST(Lines, NoGreenBesideItNoLine) {
  // The same stripe on a red floor: the green-side check refuses it.
  const cmdash::Camera cam = ers7(220, 0.5, 0.15);
  const auto m = render(cam, [](double x, double) { return std::fabs(x - 500) < 12.5 ? kWhite : kRed; });
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  ASSERT_EQ(det.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
  EXPECT_EQ(det.num_lines(), 0);
}

TEST(Lines, TooWideForTheCameraIsNotALine) {
  // A 150 mm white band projects six times wider than a field line: not a line.
  const cmdash::Camera cam = ers7(220, 0.5, 0.15);
  const auto m = render(cam, [](double x, double) { return std::fabs(x - 500) < 75 ? kWhite : kGreen; });
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  ASSERT_EQ(det.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
  EXPECT_EQ(det.num_lines(), 0);
}

TEST(Lines, LCornerAtTheJunctionWithItsBisector) {
  // Arms from (600, 200) along -y and along -x: an L whose bisector points to (-1, -1)/sqrt 2.
  const cmdash::Camera cam = ers7(230, 0.55, 0.2);
  const auto m = render(cam, [](double x, double y) {
    const bool w = seg_dist(x, y, 600, 200, 600, -1500) < 12.5 || seg_dist(x, y, 600, 200, -200, 200) < 12.5;
    return x > 630 || y > 230 ? kGreen : (w ? kWhite : kGreen);
  });
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  ASSERT_EQ(det.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
  ASSERT_EQ(det.num_lines(), 2);
  ASSERT_EQ(det.num_corners(), 1);
  const cmdash::CornerPercept& K = det.corners()[0];
  EXPECT_EQ(K.type, 'L');
  double u, v;
  const double P[3] = {600, 200, 0};
  cam.project(P, &u, &v);
  EXPECT_LT(std::hypot(K.image[0] - u, K.image[1] - v), 2.0);
  ASSERT_TRUE(K.has_robot);
  EXPECT_LT(std::hypot(K.robot[0] - 600, K.robot[1] - 200), 0.05 * std::hypot(600.0, 200.0));
  EXPECT_NEAR(K.heading, std::atan2(-1.0, -1.0), 0.1);
}

TEST(Lines, TCornerHeadsAlongTheStem) {
  // Bar along y at x = 700; stem from the bar towards the robot along -x at y = 0.
  const cmdash::Camera cam = ers7(230, 0.45, 0.0);
  const auto m = render(cam, [](double x, double y) {
    const bool w = std::fabs(x - 700) < 12.5 || seg_dist(x, y, 700, 0, 250, 0) < 12.5;
    return w ? kWhite : kGreen;
  });
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  ASSERT_EQ(det.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
  ASSERT_EQ(det.num_corners(), 1);
  const cmdash::CornerPercept& K = det.corners()[0];
  EXPECT_EQ(K.type, 'T');
  EXPECT_LT(std::hypot(K.robot[0] - 700, K.robot[1]), 0.05 * 700);
  EXPECT_NEAR(K.heading, kPi, 0.1);  // from the junction along the stem, away from the bar
}

std::uint8_t centre_circle(double x, double y, double cx, double cy, double heading) {
  const double r = std::hypot(x - cx, y - cy);
  const double ux = std::cos(heading), uy = std::sin(heading);
  const double across = std::fabs((x - cx) * -uy + (y - cy) * ux);
  return std::fabs(r - 180) < 12.5 || across < 12.5 ? kWhite : kGreen;
}

TEST(Lines, CentreCircleWithItsXCorners) {
  const cmdash::Camera cam = ers7(240, 0.5, 0.1);
  const double cx = 700, cy = 80, heading = 0.4;
  const auto m = render(cam, [&](double x, double y) { return centre_circle(x, y, cx, cy, heading); });
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  ASSERT_EQ(det.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
  const cmdash::CirclePercept& C = det.circle();
  ASSERT_TRUE(C.found);
  double u, v;
  const double P[3] = {cx, cy, 0};
  cam.project(P, &u, &v);
  EXPECT_LT(std::hypot(C.image[0] - u, C.image[1] - v), 3.0);
  EXPECT_LT(std::hypot(C.robot[0] - cx, C.robot[1] - cy), 30.0);
  const double dh = std::remainder(C.heading - heading, kPi);
  EXPECT_LT(std::fabs(dh), 0.1);
  int xs = 0;
  for (int k = 0; k < det.num_corners(); ++k) xs += det.corners()[k].type == 'X';
  EXPECT_EQ(xs, 2);
  // The ring is not reported as lines; the halfway line is.
  for (int k = 0; k < det.num_lines(); ++k) {
    const cmdash::LinePercept& L = det.lines()[k];
    EXPECT_LT(image_dist_to_ground_line(cam, L.image[0], cx, cy, cx + std::cos(heading), cy + std::sin(heading)), 2.0);
  }
}

TEST(Lines, ARingOfTheWrongSizeIsNotTheCentreCircle) {
  // A 400 mm ring with a line through it: lines maybe, never a centre circle.
  const cmdash::Camera cam = ers7(240, 0.5, 0.1);
  const auto m = render(cam, [](double x, double y) {
    const double r = std::hypot(x - 800, y);
    return std::fabs(r - 400) < 12.5 || std::fabs(y) < 12.5 ? kWhite : kGreen;
  });
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  ASSERT_EQ(det.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
  EXPECT_FALSE(det.circle().found);
}

TEST(Lines, SpeckleIsNotLines) {
  // White and green pixels at random: no line, no circle, whatever the pose.
  std::mt19937 rng(7);
  std::vector<std::uint8_t> m(static_cast<std::size_t>(kW) * kH);
  for (auto& p : m) p = rng() % 3 == 0 ? kWhite : kGreen;
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  for (const double tilt : {0.3, 0.6, 1.0}) {
    ASSERT_EQ(det.detect(view(m), kClasses, ers7(220, tilt)), cmdash::LineStatus::Ok);
    EXPECT_EQ(det.num_lines(), 0);
    EXPECT_FALSE(det.circle().found);
  }
}

TEST(Lines, AboveTheHorizonIsIgnored) {
  // A level camera sees the horizon at mid-height; white stripes above it are not ground.
  const cmdash::Camera cam = ers7(220, 0.0);
  std::vector<std::uint8_t> m(static_cast<std::size_t>(kW) * kH, kGreen);
  for (int v = 20; v < 26; ++v)
    for (int u = 10; u < 200; ++u) m[static_cast<std::size_t>(v) * kW + u] = kWhite;
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  ASSERT_EQ(det.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
  EXPECT_EQ(det.num_lines(), 0);
  EXPECT_EQ(det.stats().contours, 0);
}

TEST(Lines, RejectsBadInput) {
  cmdash::LineDetector det;
  std::vector<std::uint8_t> m(static_cast<std::size_t>(kW) * kH, kGreen);
  const cmdash::Camera cam = ers7(220, 0.5);
  EXPECT_EQ(det.detect(view(m), kClasses, cam), cmdash::LineStatus::NotInitialised);
  EXPECT_FALSE(det.init(0, 10));
  ASSERT_TRUE(det.init(kW, kH));
  EXPECT_EQ(det.detect(cmdash::make_view(m.data(), kW - 1, kH, 1), kClasses, cam), cmdash::LineStatus::BadImage);
  EXPECT_EQ(det.detect(cmdash::make_view(m.data(), kW / 3, kH, 3), kClasses, cam), cmdash::LineStatus::BadImage);
  EXPECT_EQ(det.detect(cmdash::ImageView{}, kClasses, cam), cmdash::LineStatus::BadImage);
  EXPECT_EQ(det.detect(view(m), cmdash::LineClasses{300, kWhite, kNone}, cam), cmdash::LineStatus::BadClass);
  // No white class: nothing to find, not an error.
  EXPECT_EQ(det.detect(view(m), cmdash::LineClasses{kGreen, -1, kNone}, cam), cmdash::LineStatus::Ok);
  EXPECT_EQ(det.num_lines(), 0);
}

TEST(Lines, OverflowIsReportedNotACrash) {
  const cmdash::Camera cam = ers7(240, 0.5, 0.1);
  const auto m = render(cam, [](double x, double y) { return centre_circle(x, y, 700, 80, 0.4); });
  for (const int which : {0, 1, 2, 3}) {
    cmdash::LineParams p;
    if (which == 0) p.max_points = 50;
    if (which == 1) p.max_pieces = 3;
    if (which == 2) p.max_pairs = 1;
    if (which == 3) p.max_contours = 1;
    cmdash::LineDetector det(p);
    ASSERT_TRUE(det.init(kW, kH));
    ASSERT_EQ(det.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
    EXPECT_TRUE(det.stats().overflow()) << which;
    EXPECT_LE(det.num_lines(), p.max_lines);
    EXPECT_LE(det.stats().pairs, p.max_pairs);
  }
}

TEST(Lines, BordersFromElsewhereGetTheSamePairing) {
  // The two borders of the stripe of the first test, given as segments (white on their right).
  const cmdash::Camera cam = ers7(220, 0.5, 0.15);
  const auto m = render(cam, [](double x, double) { return std::fabs(x - 500) < 12.5 ? kWhite : kGreen; });
  double a[2], b[2], c[2], d[2];
  const double P1[3] = {487.5, 120, 0}, P2[3] = {487.5, -120, 0}, P3[3] = {512.5, -120, 0}, P4[3] = {512.5, 120, 0};
  cam.project(P1, &a[0], &a[1]);
  cam.project(P2, &b[0], &b[1]);
  cam.project(P3, &c[0], &c[1]);
  cam.project(P4, &d[0], &d[1]);
  // Each border oriented so that the other one (the white between them) lies on its right-hand side.
  std::vector<cmdash::BorderSegment> borders;
  auto add = [&](const double* p, const double* q, const double* r, const double* s) {
    const double dx = q[0] - p[0], dy = q[1] - p[1];
    const double ox = 0.5 * (r[0] + s[0] - p[0] - q[0]), oy = 0.5 * (r[1] + s[1] - p[1] - q[1]);
    const bool keep = -dy * ox + dx * oy > 0;
    const double* f = keep ? p : q;
    const double* t = keep ? q : p;
    borders.push_back(cmdash::BorderSegment{static_cast<float>(f[0]), static_cast<float>(f[1]),
                                            static_cast<float>(t[0]), static_cast<float>(t[1])});
  };
  add(a, b, c, d);
  add(c, d, a, b);
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  ASSERT_EQ(det.detect_from_borders(view(m), kClasses, cam, borders.data(), 2), cmdash::LineStatus::Ok);
  ASSERT_EQ(det.num_lines(), 1);
  EXPECT_LT(image_dist_to_ground_line(cam, det.lines()[0].image[0], 500, -1000, 500, 1000), 0.5);
}

TEST(Lines, ProjectedWidthMatchesTheGeometry) {
  // A line across the view straight ahead: its width is f * w * h / d^2 (small-angle), d the distance.
  const cmdash::Camera cam = ers7(200, 0.0, 0.0, 0.0, 0.0);
  const double d = 1000;
  double u, v;
  const double P[3] = {d, 0, 0};
  cam.project(P, &u, &v);
  double w;
  ASSERT_TRUE(cmdash::projected_line_width(cam, u, v, 1, 0, 25, &w));
  EXPECT_NEAR(w, cam.fy * 25 * 200 / (d * d), 0.05);
}

}  // namespace

namespace {

// A Y plane: carpet 80 plus 90 times each pixel's covered fraction (5 x 5 samples) of the 25 mm strips
// x = xs[i] on the ground, plus Gaussian noise; dark above the horizon.
// Y of a frame: carpet 80, paint 170 where `paint(x, y)` holds on the ground, mixed by a 5 x 5 supersample,
// plus Gaussian noise; 20 above the horizon.
std::vector<std::uint8_t> render_y_fn(const cmdash::Camera& cam, const std::function<bool(double, double)>& paint,
                                      double noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n01(0.0, 1.0);
  std::vector<std::uint8_t> y(static_cast<std::size_t>(kW) * kH, 20);
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      int on = 0, seen = 0;
      for (int a = 0; a < 5; ++a)
        for (int b = 0; b < 5; ++b) {
          double gx, gy;
          if (!cam.ground_point(u - 0.4 + 0.2 * a, v - 0.4 + 0.2 * b, &gx, &gy)) continue;
          ++seen;
          on += paint(gx, gy);
        }
      if (seen < 25) continue;
      const double val = 80 + 90.0 * on / 25 + noise * n01(rng);
      y[static_cast<std::size_t>(v) * kW + u] = static_cast<std::uint8_t>(std::clamp(val, 0.0, 255.0));
    }
  return y;
}

// The same for lines x = const across the field.
std::vector<std::uint8_t> render_y(const cmdash::Camera& cam, const std::vector<double>& xs, double noise,
                                   unsigned seed) {
  return render_y_fn(
      cam,
      [&xs](double gx, double) {
        for (const double x : xs)
          if (std::fabs(gx - x) < 12.5) return true;
        return false;
      },
      noise, seed);
}

}  // namespace

TEST(Lines, AThinLineOnlyYShowsIsFoundFromY) {
  // The class map shows the near line only; the far one is under a pixel wide (its mixed pixels are
  // green). With the frame's Y both are found, the far one where it projects; carpet noise alone adds
  // nothing.
  const cmdash::Camera cam = ers7(230, 0.5, 0.2, 0.03, 120);
  const auto m = render(cam, [](double x, double) { return std::fabs(x - 550) < 12.5 ? kWhite : kGreen; });
  const auto y = render_y(cam, {550, 1400}, 2.0, 5);
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  const cmdash::ImageView yv = cmdash::make_view(y.data(), kW, kH, 1);
  ASSERT_EQ(det.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
  EXPECT_EQ(det.num_lines(), 1);
  ASSERT_EQ(det.detect(view(m), kClasses, cam, nullptr, 0, &yv), cmdash::LineStatus::Ok);
  ASSERT_EQ(det.num_lines(), 2);
  EXPECT_GE(det.stats().thin_candidates, 1);
  int far = 0;
  for (int i = 0; i < det.num_lines(); ++i) {
    const cmdash::LinePercept& L = det.lines()[i];
    if (std::fabs(L.robot[0][0] - 1400) < 100 && std::fabs(L.robot[1][0] - 1400) < 100) {
      ++far;
      for (int e = 0; e < 2; ++e) EXPECT_LT(image_dist_to_ground_line(cam, L.image[e], 1400, -1, 1400, 1), 0.7);
    }
  }
  EXPECT_EQ(far, 1);
  const auto noisy = render_y(cam, {550}, 6.0, 9);
  const cmdash::ImageView nv = cmdash::make_view(noisy.data(), kW, kH, 1);
  ASSERT_EQ(det.detect(view(m), kClasses, cam, nullptr, 0, &nv), cmdash::LineStatus::Ok);
  EXPECT_EQ(det.num_lines(), 1);
  const cmdash::ImageView bad = cmdash::make_view(y.data(), kW / 2, kH, 1);
  EXPECT_EQ(det.detect(view(m), kClasses, cam, nullptr, 0, &bad), cmdash::LineStatus::BadImage);
}

namespace {
// Row of a ground line x = x0 in image column u (the line runs across the image), -1 if not seen.
int row_of_line(const cmdash::Camera& cam, double x0, int u) {
  for (int v = 0; v + 1 < kH; ++v) {
    double x1, y1, x2, y2;
    if (cam.ground_point(u, v, &x1, &y1) && cam.ground_point(u, v + 1, &x2, &y2) && (x1 - x0) * (x2 - x0) <= 0)
      return v;
  }
  return -1;
}

// Repaint the white of the ground line x = x0 (10 rows either side of it) in columns u0..u1 with c.
void repaint_line(std::vector<std::uint8_t>& m, const cmdash::Camera& cam, double x0, int u0, int u1,
                  std::uint8_t c) {
  for (int u = u0; u <= u1; ++u) {
    const int vl = row_of_line(cam, x0, u);
    ASSERT_GE(vl, 12);
    for (int v = vl - 10; v <= vl + 10 && v < kH; ++v)
      if (m[static_cast<std::size_t>(v) * kW + u] == kWhite) m[static_cast<std::size_t>(v) * kW + u] = c;
  }
}

// The lines whose both ends lie on the ground within tol of x = x0 (a line across the field).
int lines_near_x(const cmdash::LineDetector& d, double x0, double tol) {
  int n = 0;
  for (int i = 0; i < d.num_lines(); ++i) {
    const cmdash::LinePercept& L = d.lines()[i];
    n += std::fabs(L.robot[0][0] - x0) < tol && std::fabs(L.robot[1][0] - x0) < tol;
  }
  return n;
}

// The lines lying wholly between image columns lo and hi.
int lines_between(const cmdash::LineDetector& d, double lo, double hi) {
  int n = 0;
  for (int k = 0; k < d.num_lines(); ++k) {
    const cmdash::LinePercept& L = d.lines()[k];
    n += std::min(L.image[0][0], L.image[1][0]) > lo && std::max(L.image[0][0], L.image[1][0]) < hi;
  }
  return n;
}
}  // namespace

TEST(Lines, AFarLineInDashesIsOneChain) {
  // A far line seen as dashes (five columns of paint, two without: aliased, or broken by noise) is one
  // chain across the gaps when a chain may skip two scanlines, and is found; skipping one, its chains
  // are five samples long and nothing is found.
  const cmdash::Camera cam = ers7(230, 0.5, 0.2, 0.03, 120);
  const auto m = render(cam, [](double x, double) { return std::fabs(x - 550) < 12.5 ? kWhite : kGreen; });
  auto y = render_y(cam, {550, 1400}, 2.0, 5);
  const auto bare = render_y(cam, {550}, 2.0, 5);  // the same noise, without the far line
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u)
      if (u % 7 >= 5) y[static_cast<std::size_t>(v) * kW + u] = bare[static_cast<std::size_t>(v) * kW + u];
  const cmdash::ImageView yv = cmdash::make_view(y.data(), kW, kH, 1);
  auto far = [](const cmdash::LineDetector& d) { return lines_near_x(d, 1400, 100); };
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  ASSERT_EQ(det.detect(view(m), kClasses, cam, nullptr, 0, &yv), cmdash::LineStatus::Ok);
  EXPECT_EQ(far(det), 1);
  cmdash::LineParams p;
  p.thin_max_gap = 1;
  cmdash::LineDetector one(p);
  ASSERT_TRUE(one.init(kW, kH));
  ASSERT_EQ(one.detect(view(m), kClasses, cam, nullptr, 0, &yv), cmdash::LineStatus::Ok);
  EXPECT_EQ(far(one), 0);
}

TEST(Lines, LegsInFrontOfALineCutItIntoTheSeenPieces) {
  const cmdash::Camera cam = ers7(220, 0.5, 0.15);
  auto m = render(cam, [](double x, double) { return std::fabs(x - 500) < 12.5 ? kWhite : kGreen; });
  // Two white legs standing in front of the line, much wider than it (their feet nearer, below it),
  // inside a robot's box.
  const int legs[2][2] = {{80, 88}, {120, 128}};
  const int v80 = row_of_line(cam, 500, 84), v120 = row_of_line(cam, 500, 124);
  ASSERT_GE(v80, 12);
  ASSERT_GE(v120, 12);
  for (const auto& leg : legs) {
    const int vl = row_of_line(cam, 500, leg[0]);
    for (int u = leg[0]; u <= leg[1]; ++u)
      for (int v = vl - 16; v <= vl + 14 && v < kH; ++v) m[static_cast<std::size_t>(v) * kW + u] = kWhite;
  }
  const cmdash::ImageBox box{70, std::min(v80, v120) - 20, 138, std::max(v80, v120) + 16};
  auto spans_a_leg = [&](const cmdash::LinePercept& L) {
    for (const auto& leg : legs) {
      const double lo = std::min(L.image[0][0], L.image[1][0]), hi = std::max(L.image[0][0], L.image[1][0]);
      if (lo < leg[0] + 1 && hi > leg[1] - 1) return true;
    }
    return false;
  };
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  ASSERT_EQ(det.detect(view(m), kClasses, cam, &box, 1), cmdash::LineStatus::Ok);
  ASSERT_GE(det.num_lines(), 2);
  for (int k = 0; k < det.num_lines(); ++k) {
    const cmdash::LinePercept& L = det.lines()[k];
    EXPECT_FALSE(spans_a_leg(L)) << L.image[0][0] << " .. " << L.image[1][0];
    EXPECT_LT(image_dist_to_ground_line(cam, L.image[0], 500, -1000, 500, 1000), 0.5);
  }
  // Without the cut (or without the box) the line runs on across the legs.
  cmdash::LineParams p;
  p.hidden_split_px = 0;
  cmdash::LineDetector whole(p);
  ASSERT_TRUE(whole.init(kW, kH));
  ASSERT_EQ(whole.detect(view(m), kClasses, cam, &box, 1), cmdash::LineStatus::Ok);
  bool spans = false;
  for (int k = 0; k < whole.num_lines(); ++k) spans = spans || spans_a_leg(whole.lines()[k]);
  EXPECT_TRUE(spans);
}

TEST(Lines, ALineGoingOnBehindARobotIsSeenBetweenItsLegs) {
  // A line runs into a robot's box and on behind it, seen in the 6 px gaps between its legs below its
  // white underside. In the class map the line's white there is one with the robot's (no far border to
  // pair); in Y the robot's white is in its own shade. Along the line's centre line its pieces are where
  // Y shows the paint brighter than either side; none is reported across a leg. Without the frame's Y,
  // without the box, or with the search off there are none.
  const cmdash::Camera cam = ers7(220, 0.5, 0.15);
  auto m = render(cam, [](double x, double) { return std::fabs(x - 500) < 12.5 ? kWhite : kGreen; });
  auto y = render_y(cam, {500}, 2.0, 11);
  const int legs[4] = {100, 112, 124, 136};  // each 6 px wide; the line is seen between them
  auto at = [](int u, int v) { return static_cast<std::size_t>(v) * kW + u; };
  int vtop = kH, vbot = 0;
  for (int u = 100; u < 142; ++u) {
    const int vl = row_of_line(cam, 500, u);
    ASSERT_GE(vl, 20);
    int top = vl;  // the line's top row in this column
    while (top > 0 && m[at(u, top - 1)] == kWhite) --top;
    const bool leg = (u - 100) % 12 < 6;
    // The underside down to the line; a leg on down past it (its foot nearer than the line).
    for (int v = vl - 18; v <= (leg ? std::min(vl + 6, kH - 1) : top - 1); ++v) {
      m[at(u, v)] = kWhite;
      y[at(u, v)] = 130;
    }
    vtop = std::min(vtop, vl - 18);
    vbot = std::max(vbot, vl + 6);
  }
  repaint_line(m, cam, 500, 142, kW - 1, kGreen);  // the line is hidden past the last leg (the robot's body)
  for (int u = 142; u < kW; ++u)
    for (int v = 0; v < kH; ++v)
      if (m[static_cast<std::size_t>(v) * kW + u] == kGreen && y[static_cast<std::size_t>(v) * kW + u] > 120)
        y[static_cast<std::size_t>(v) * kW + u] = 80;
  const cmdash::ImageBox box{98, vtop - 12, 150, vbot};
  const cmdash::ImageView yv = cmdash::make_view(y.data(), kW, kH, 1);
  auto gap_pieces = [](const cmdash::LineDetector& d) { return lines_between(d, 104.5, 136.5); };
  auto across_a_leg = [&](const cmdash::LineDetector& d) {
    for (int k = 0; k < d.num_lines(); ++k)
      for (const int u0 : legs) {
        const cmdash::LinePercept& L = d.lines()[k];
        if (std::min(L.image[0][0], L.image[1][0]) < u0 + 1 && std::max(L.image[0][0], L.image[1][0]) > u0 + 5)
          return true;
      }
    return false;
  };
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  ASSERT_EQ(det.detect(view(m), kClasses, cam, &box, 1, &yv), cmdash::LineStatus::Ok);
  EXPECT_EQ(gap_pieces(det), 3);
  EXPECT_FALSE(across_a_leg(det));
  for (int k = 0; k < det.num_lines(); ++k)
    for (int e = 0; e < 2; ++e)
      EXPECT_LT(image_dist_to_ground_line(cam, det.lines()[k].image[e], 500, -1000, 500, 1000), 0.5);
  ASSERT_EQ(det.detect(view(m), kClasses, cam, &box, 1), cmdash::LineStatus::Ok);
  EXPECT_EQ(gap_pieces(det), 0);
  ASSERT_EQ(det.detect(view(m), kClasses, cam, nullptr, 0, &yv), cmdash::LineStatus::Ok);
  EXPECT_EQ(gap_pieces(det), 0);
  cmdash::LineParams off;
  off.past_robot_ridge = 0;
  cmdash::LineDetector never(off);
  ASSERT_TRUE(never.init(kW, kH));
  ASSERT_EQ(never.detect(view(m), kClasses, cam, &box, 1, &yv), cmdash::LineStatus::Ok);
  EXPECT_EQ(gap_pieces(never), 0);
  // The robot's white as bright as the paint (lit, not shaded): no ridge, no piece.
  for (int u = 100; u < 142; ++u) {
    const int vl = row_of_line(cam, 500, u);
    for (int v = vl - 18; v <= std::min(vl + 6, kH - 1); ++v)
      if (y[at(u, v)] == 130) y[at(u, v)] = 170;
  }
  ASSERT_EQ(det.detect(view(m), kClasses, cam, &box, 1, &yv), cmdash::LineStatus::Ok);
  EXPECT_EQ(gap_pieces(det), 0);
}

TEST(Lines, ALineCutLengthwiseByTheImageEdgeIsFoundFromItsOneBorder) {
  // A line across the image at its bottom edge: its near border is beyond the edge, its centre line
  // just in view. Its one border, carpet outside and white reaching the edge, is the line. The same
  // white band bordering a robot's colours, or seen for under half its width (the centre line out of
  // view), is no line; with the rule off there is none.
  const cmdash::Camera cam = ers7(220, 0.6, 0.0);
  // The ground line x = x0 whose centre runs through row kH - 2 in the image's middle column.
  double x0 = 0;
  for (double x = 150; x < 1000 && x0 == 0; x += 0.5)
    if (row_of_line(cam, x, kW / 2) == kH - 2) x0 = x;
  ASSERT_GT(x0, 0);
  auto band = [&](double x, double) { return std::fabs(x - x0) < 12.5 ? kWhite : kGreen; };
  auto m = render(cam, band);
  auto near_x0 = [&](const cmdash::LineDetector& d) { return lines_near_x(d, x0, 30); };
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  ASSERT_EQ(det.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
  ASSERT_EQ(near_x0(det), 1);
  for (int e = 0; e < 2; ++e)
    EXPECT_LT(image_dist_to_ground_line(cam, det.lines()[0].image[e], x0, -1000, x0, 1000), 1.0);
  cmdash::LineParams off;
  off.edge_lines = 0;
  cmdash::LineDetector never(off);
  ASSERT_TRUE(never.init(kW, kH));
  ASSERT_EQ(never.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
  EXPECT_EQ(near_x0(never), 0);
  // 40 px of the band with a robot's red over a third of its border (a robot's white cut by the edge,
  // its coloured parts beside it): no line.
  auto robot = m;
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      std::uint8_t& c = robot[static_cast<std::size_t>(v) * kW + u];
      if (c == kWhite && (u < 90 || u > 129)) c = kGreen;
      if (c == kGreen && u >= 90 && u < 103 && v >= kH - 10 && robot[static_cast<std::size_t>(v + 1) * kW + u] != kGreen)
        c = kRed;
    }
  ASSERT_EQ(det.detect(view(robot), kClasses, cam), cmdash::LineStatus::Ok);
  EXPECT_EQ(near_x0(det), 0);
  // The band 8 mm nearer: under half its width in view.
  auto nearer = render(cam, [&](double x, double) { return std::fabs(x - (x0 - 8)) < 12.5 ? kWhite : kGreen; });
  ASSERT_EQ(det.detect(view(nearer), kClasses, cam), cmdash::LineStatus::Ok);
  EXPECT_EQ(lines_near_x(det, x0 - 8, 30), 0);
}

TEST(Lines, LegsStandingBehindALineHideItsCarpetNotItsPaint) {
  // Six legs stand just behind a line 100 px long, their white reaching down to its far border along
  // half of its length: the line is seen whole, but the carpet beyond its far border is hidden by them.
  // In the robot's box that carpet is not judged, and the line stays; without the box the legs' white
  // beside it is judged as missing carpet, and the line (merged from the pieces between the legs) is
  // dropped.
  const cmdash::Camera cam = ers7(220, 0.5, 0.15);
  auto m = render(cam, [](double x, double) { return std::fabs(x - 500) < 12.5 ? kWhite : kGreen; });
  auto at = [](int u, int v) { return static_cast<std::size_t>(v) * kW + u; };
  repaint_line(m, cam, 500, 0, 51, kGreen);
  repaint_line(m, cam, 500, 152, kW - 1, kGreen);
  int vtop = kH, vbot = 0;
  for (int k = 0; k < 6; ++k)
    for (int u = 60 + 16 * k; u < 68 + 16 * k; ++u) {
      const int vl = row_of_line(cam, 500, u);
      ASSERT_GE(vl, 24);
      int top = vl;
      while (top > 0 && m[at(u, top - 1)] == kWhite) --top;
      for (int v = vl - 20; v < top; ++v) m[at(u, v)] = kWhite;
      vtop = std::min(vtop, vl - 20);
      vbot = std::max(vbot, vl + 4);
    }
  const cmdash::ImageBox box{56, vtop - 10, 156, vbot};
  auto spans_legs = [&](const cmdash::LineDetector& d) {
    int n = 0;
    for (int k = 0; k < d.num_lines(); ++k) {
      const cmdash::LinePercept& L = d.lines()[k];
      n += std::min(L.image[0][0], L.image[1][0]) < 60 && std::max(L.image[0][0], L.image[1][0]) > 130 &&
           image_dist_to_ground_line(cam, L.image[0], 500, -1000, 500, 1000) < 0.5 &&
           image_dist_to_ground_line(cam, L.image[1], 500, -1000, 500, 1000) < 0.5;
    }
    return n;
  };
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  ASSERT_EQ(det.detect(view(m), kClasses, cam, &box, 1), cmdash::LineStatus::Ok);
  EXPECT_EQ(spans_legs(det), 1);
  ASSERT_EQ(det.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
  EXPECT_EQ(spans_legs(det), 0);
}

TEST(Lines, AnAliasedFarLineStopsWhereItIsUnderHalfAPixelWide) {
  // A far line across the field seen panned, rendered without antialiasing (a pixel is paint when its
  // centre's ray meets the paint): a row of whole white pixels all across the image, though the 25 mm
  // strip is projected under 0.5 px wide over part of it (the visibility limit). The line is reported
  // only where it is projected at least thin_min_width_px wide; with the limit at 0 it runs on.
  const cmdash::Camera cam = ers7(220, 0.3, 0.45);
  const double x0 = 1450;
  std::vector<std::uint8_t> m(static_cast<std::size_t>(kW) * kH, 9);
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      double x, y;
      if (cam.ground_point(u, v, &x, &y)) m[static_cast<std::size_t>(v) * kW + u] = std::fabs(x - x0) < 12.5 ? kWhite : kGreen;
    }
  // The far line's one percept: its length, and its ends' projected widths (along it).
  auto far_line = [&](const cmdash::LineDetector& d, double* len, double* wmin) {
    int n = 0;
    for (int k = 0; k < d.num_lines(); ++k) {
      const cmdash::LinePercept& L = d.lines()[k];
      if (std::fabs(L.robot[0][0] - x0) > 150 || std::fabs(L.robot[1][0] - x0) > 150) continue;
      ++n;
      const double du = L.image[1][0] - L.image[0][0], dv = L.image[1][1] - L.image[0][1];
      *len = std::hypot(du, dv);
      *wmin = 1e9;
      for (int e = 0; e < 2; ++e) {
        double w = 0;
        EXPECT_TRUE(cmdash::projected_line_width(cam, L.image[e][0], L.image[e][1], du / *len, dv / *len, 25, &w));
        *wmin = std::min(*wmin, w);
      }
    }
    return n;
  };
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  ASSERT_EQ(det.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
  double len = 0, wmin = 0;
  ASSERT_EQ(far_line(det, &len, &wmin), 1);
  EXPECT_NEAR(wmin, 0.5, 0.01);  // clipped where it reaches the limit
  cmdash::LineParams p;
  p.thin_min_width_px = 0;
  cmdash::LineDetector all(p);
  ASSERT_TRUE(all.init(kW, kH));
  ASSERT_EQ(all.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
  double len2 = 0, wmin2 = 0;
  ASSERT_EQ(far_line(all, &len2, &wmin2), 1);
  EXPECT_LT(wmin2, 0.45);
  EXPECT_GT(len2, len + 5);
}

TEST(Lines, PiecesOfACentreCircleNotFoundAreNotLines) {
  // A centre circle without its halfway line (the circle stage needs it), seen low and flat: some of its
  // pieces are straight in the image, but the rest of the ring is where a circle touching them runs.
  for (const double tilt : {0.2, 0.4}) {
    const cmdash::Camera cam = ers7(150, tilt, 0.0);
    const auto m = render(cam, [](double x, double y) { return std::fabs(std::hypot(x - 700, y - 60) - 180) < 12.5 ? kWhite : kGreen; });
    cmdash::LineDetector det;
    ASSERT_TRUE(det.init(kW, kH));
    ASSERT_EQ(det.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
    EXPECT_FALSE(det.circle().found);
    EXPECT_EQ(det.num_lines(), 0) << "tilt " << tilt;
    cmdash::LineParams p;
    p.ring_check_min_white = 0;
    cmdash::LineDetector unchecked(p);
    ASSERT_TRUE(unchecked.init(kW, kH));
    ASSERT_EQ(unchecked.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
    EXPECT_GT(unchecked.num_lines(), 0) << "tilt " << tilt;
  }
}

TEST(Lines, ARobotsShadedWhiteIsNotThePaintsBrightness) {
  // No wide line in view: the paint's brightness comes from the brightest white pixels. A robot's
  // white underside in its own shade (as dark as the carpet) fills most of them; measured on it, the
  // far thin line would look far too bright to be paint. Given the robot's box, the stage measures the
  // paint on the small bright patch outside it and finds the line.
  const cmdash::Camera cam = ers7(230, 0.5, 0.2, 0.03, 120);
  auto m = render(cam, [](double, double) { return kGreen; });
  auto y = render_y(cam, {1400}, 2.0, 5);
  const cmdash::ImageBox box{20, 90, 80, 150};
  for (int v = box.v0; v <= box.v1; ++v)
    for (int u = box.u0; u <= box.u1; ++u) {
      m[static_cast<std::size_t>(v) * kW + u] = kWhite;
      y[static_cast<std::size_t>(v) * kW + u] = 84;
    }
  for (int v = 140; v < 146; ++v)  // a patch of paint (a piece of something white) outside it
    for (int u = 150; u < 156; ++u) {
      m[static_cast<std::size_t>(v) * kW + u] = kWhite;
      y[static_cast<std::size_t>(v) * kW + u] = 170;
    }
  const cmdash::ImageView yv = cmdash::make_view(y.data(), kW, kH, 1);
  auto far_lines = [](const cmdash::LineDetector& d) { return lines_near_x(d, 1400, 100); };
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  ASSERT_EQ(det.detect(view(m), kClasses, cam, nullptr, 0, &yv), cmdash::LineStatus::Ok);
  EXPECT_EQ(far_lines(det), 0);
  const float dim = det.stats().thin_contrast;
  ASSERT_EQ(det.detect(view(m), kClasses, cam, &box, 1, &yv), cmdash::LineStatus::Ok);
  EXPECT_GT(det.stats().thin_contrast, 3 * dim);
  EXPECT_EQ(far_lines(det), 1);
}

TEST(Lines, AShortPieceContinuingALineIsKeptAloneItIsNot) {
  // A line seen on both sides of a red occluder (the ball): the piece beyond it is 10 px long, under
  // min_line_px, and the red gap cannot be merged across. It continues a line seen, so it is kept; the
  // same piece with nothing to continue is dropped (too short to tell from speckle).
  const cmdash::Camera cam = ers7(220, 0.5, 0.15);
  const auto base = render(cam, [](double x, double) { return std::fabs(x - 500) < 12.5 ? kWhite : kGreen; });
  auto paint = [&](std::vector<std::uint8_t>& m, int u0, int u1, std::uint8_t c) { repaint_line(m, cam, 500, u0, u1, c); };
  auto m = base;
  paint(m, 130, 169, kRed);
  paint(m, 180, kW - 1, kGreen);  // the line ends 10 px past the occluder
  auto short_piece = [](const cmdash::LineDetector& d) { return lines_between(d, 165, 185); };
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  ASSERT_EQ(det.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
  EXPECT_EQ(short_piece(det), 1);
  for (int k = 0; k < det.num_lines(); ++k)
    EXPECT_LT(image_dist_to_ground_line(cam, det.lines()[k].image[0], 500, -1000, 500, 1000), 0.5);
  cmdash::LineParams off;
  off.min_collinear_px = 0;
  cmdash::LineDetector never(off);
  ASSERT_TRUE(never.init(kW, kH));
  ASSERT_EQ(never.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
  EXPECT_EQ(short_piece(never), 0);
  // Alone: the long part is carpet.
  auto alone = m;
  paint(alone, 0, 129, kGreen);
  ASSERT_EQ(det.detect(view(alone), kClasses, cam), cmdash::LineStatus::Ok);
  EXPECT_EQ(det.num_lines(), 0);
}

TEST(Lines, AShortArmOfACornerIsKept) {
  // An L whose arm towards the robot is short in the image (about 10 px, under min_line_px): it makes a
  // right angle on the ground with a line seen, at the end of both, so it is kept with its corner.
  const cmdash::Camera cam = ers7(230, 0.55, 0.2);
  double uc, vc;
  const double C[3] = {600, 200, 0};
  cam.project(C, &uc, &vc);
  double xe = 600;
  for (; xe > 300; xe -= 1) {
    double u, v;
    const double E[3] = {xe, 200, 0};
    cam.project(E, &u, &v);
    if (std::hypot(u - uc, v - vc) >= 10.5) break;
  }
  const auto m = render(cam, [xe](double x, double y) {
    const bool w = seg_dist(x, y, 600, 200, 600, -1500) < 12.5 || seg_dist(x, y, 600, 200, xe, 200) < 12.5;
    return x > 630 || y > 230 ? kGreen : (w ? kWhite : kGreen);
  });
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  ASSERT_EQ(det.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
  ASSERT_EQ(det.num_lines(), 2);
  ASSERT_EQ(det.num_corners(), 1);
  EXPECT_EQ(det.corners()[0].type, 'L');
  EXPECT_LT(std::hypot(det.corners()[0].image[0] - uc, det.corners()[0].image[1] - vc), 2.0);
  cmdash::LineParams off;
  off.short_corner_lines = 0;
  cmdash::LineDetector never(off);
  ASSERT_TRUE(never.init(kW, kH));
  ASSERT_EQ(never.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
  EXPECT_EQ(never.num_lines(), 1);
  EXPECT_EQ(never.num_corners(), 0);
}

TEST(Lines, AStubComingOutFromUnderARobotIsKept) {
  // A line's visible stub, about 10 px (under min_line_px), from the edge of a robot's box: with the box
  // the robot stage gave, the line goes on under the robot and the stub is kept; without it, or with the
  // rule off, a piece that short is dropped as it would be anywhere.
  const cmdash::Camera cam = ers7(220, 0.5, 0.15);
  auto m = render(cam, [](double x, double) { return std::fabs(x - 500) < 12.5 ? kWhite : kGreen; });
  auto clear = [&](int u0, int u1, std::uint8_t c) { repaint_line(m, cam, 500, u0, u1, c); };
  clear(0, 129, kGreen);  // the line starts at u = 130...
  clear(130, 169, kRed);  // ...under a robot's uniform, and is seen from u = 170 to 180
  clear(181, kW - 1, kGreen);
  const int vr = row_of_line(cam, 500, 150);
  const cmdash::ImageBox box{125, vr - 30, 171, vr + 12};
  auto stubs = [](const cmdash::LineDetector& d) { return lines_between(d, 165, 185); };
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  ASSERT_EQ(det.detect(view(m), kClasses, cam, &box, 1), cmdash::LineStatus::Ok);
  ASSERT_EQ(det.num_lines(), 1);
  EXPECT_EQ(stubs(det), 1);
  EXPECT_LT(image_dist_to_ground_line(cam, det.lines()[0].image[0], 500, -1000, 500, 1000), 0.5);
  ASSERT_EQ(det.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
  EXPECT_EQ(det.num_lines(), 0);
  cmdash::LineParams off;
  off.short_occluded_lines = 0;
  cmdash::LineDetector never(off);
  ASSERT_TRUE(never.init(kW, kH));
  ASSERT_EQ(never.detect(view(m), kClasses, cam, &box, 1), cmdash::LineStatus::Ok);
  EXPECT_EQ(never.num_lines(), 0);
  // Carpet where the robot was, and a box the stub lies wholly inside (both ends in it): nothing explains
  // where it ends.
  clear(130, 169, kGreen);
  for (auto& c : m)
    if (c == kRed) c = kGreen;
  const cmdash::ImageBox around{125, 0, kW - 1, kH - 1};
  ASSERT_EQ(det.detect(view(m), kClasses, cam, &around, 1), cmdash::LineStatus::Ok);
  EXPECT_EQ(stubs(det), 0);
}

TEST(Lines, AShortFarThinLineWithoutTheRestOfARingIsALine) {
  // Far away a short thin line (300 mm of paint, under a pixel wide) looks like a flattened half of the
  // centre circle's ring. With no arc and no other half of a ring where the camera would put it, it is
  // the line it looks like; with the partner check off, every short thin-only line is dropped.
  const cmdash::Camera cam = ers7(230, 0.35, 0.0);
  const double xl = 1500;
  auto piece = [xl](double x, double y) { return std::fabs(x - xl) < 12.5 && std::fabs(y) < 150; };
  cmdash::LineParams p;
  p.thin_line_length_factor = 1.0;  // the piece is ~20 px long: over min_line_px, under twice it
  cmdash::LineDetector det(p);
  ASSERT_TRUE(det.init(kW, kH));
  // The frame needs white in the class map for the paint's brightness: a wide line nearer.
  auto m2 = render(cam, [](double x, double) { return std::fabs(x - 600) < 12.5 ? kWhite : kGreen; });
  auto alone2 = render_y_fn(cam, [&](double x, double y) { return piece(x, y) || std::fabs(x - 600) < 12.5; }, 2.0, 3);
  const cmdash::ImageView a2 = cmdash::make_view(alone2.data(), kW, kH, 1);
  auto far_lines = [](const cmdash::LineDetector& d) {
    int n = 0;
    for (int k = 0; k < d.num_lines(); ++k) n += d.lines()[k].robot[0][0] > 1200;
    return n;
  };
  ASSERT_EQ(det.detect(view(m2), kClasses, cam, nullptr, 0, &a2), cmdash::LineStatus::Ok);
  EXPECT_EQ(far_lines(det), 1);
  p.thin_ring_partner = 0;
  cmdash::LineDetector always(p);
  ASSERT_TRUE(always.init(kW, kH));
  ASSERT_EQ(always.detect(view(m2), kClasses, cam, nullptr, 0, &a2), cmdash::LineStatus::Ok);
  EXPECT_EQ(far_lines(always), 0);
  // A faint straight line (a third of the paint's contrast: ridge samples, but too faint for a line
  // itself) where the near half of a ring would run, the piece its far half, lies along that half's
  // middle, not on its bending flanks: the piece is still a line. Without the flanks' check the faint
  // line passes for the ring.
  {
    const double xb = xl - 360;
    auto with = render_y_fn(
        cam, [&](double x, double y) { return piece(x, y) || std::fabs(x - 600) < 12.5 || std::fabs(x - xb) < 12.5; },
        2.0, 3);
    std::vector<std::uint8_t> faint(alone2.size());
    for (std::size_t k = 0; k < faint.size(); ++k) faint[k] = static_cast<std::uint8_t>(alone2[k] + (with[k] - alone2[k]) / 3);
    const cmdash::ImageView fv = cmdash::make_view(faint.data(), kW, kH, 1);
    auto piece_lines = [&](const cmdash::LineDetector& d) { return lines_near_x(d, xl, 60); };
    p.thin_ring_partner = 1;
    p.ring_partner_flanks = 1;
    cmdash::LineDetector flanks(p);
    ASSERT_TRUE(flanks.init(kW, kH));
    ASSERT_EQ(flanks.detect(view(m2), kClasses, cam, nullptr, 0, &fv), cmdash::LineStatus::Ok);
    EXPECT_EQ(piece_lines(flanks), 1);
    p.ring_partner_flanks = 0;
    cmdash::LineDetector middle(p);
    ASSERT_TRUE(middle.init(kW, kH));
    ASSERT_EQ(middle.detect(view(m2), kClasses, cam, nullptr, 0, &fv), cmdash::LineStatus::Ok);
    EXPECT_EQ(piece_lines(middle), 0);
  }
}

TEST(Lines, WithNoWhiteButARobotsThePaintIsItsLitWhite) {
  // No wide line and no white on the ground but a robot's: the paint's brightness is taken from the
  // brightest twentieth of the robot's white (its lit top), not its shaded underside, and the far thin
  // line is found. A robot all in shade gives no contrast to measure, and no thin line.
  const cmdash::Camera cam = ers7(230, 0.5, 0.2, 0.03, 120);
  auto m = render(cam, [](double, double) { return kGreen; });
  auto y = render_y(cam, {1400}, 2.0, 5);
  const cmdash::ImageBox box{20, 90, 80, 150};
  auto paint_robot = [&](std::uint8_t top) {
    for (int v = box.v0; v <= box.v1; ++v)
      for (int u = box.u0; u <= box.u1; ++u) {
        m[static_cast<std::size_t>(v) * kW + u] = kWhite;
        y[static_cast<std::size_t>(v) * kW + u] = v < box.v0 + 8 ? top : 84;
      }
  };
  auto far_lines = [](const cmdash::LineDetector& d) { return lines_near_x(d, 1400, 100); };
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  paint_robot(170);
  const cmdash::ImageView yv = cmdash::make_view(y.data(), kW, kH, 1);
  ASSERT_EQ(det.detect(view(m), kClasses, cam, &box, 1, &yv), cmdash::LineStatus::Ok);
  EXPECT_GT(det.stats().thin_contrast, 60);
  EXPECT_EQ(far_lines(det), 1);
  paint_robot(84);
  ASSERT_EQ(det.detect(view(m), kClasses, cam, &box, 1, &yv), cmdash::LineStatus::Ok);
  EXPECT_EQ(far_lines(det), 0);
}

TEST(Lines, CarpetRunningUpToARobotsLegCountsBesideALine) {
  // A line seen between a robot's legs, a leg standing 2 px beside it for its whole length: beyond that
  // border the carpet is two pixels and then the leg's white. Inside the robot's box that is carpet up
  // to a leg, and the line is found; without the box it is white next to white (a white object), and
  // the line is not.
  const cmdash::Camera cam = ers7(220, 0.5, 0.15);
  auto m = render(cam, [](double x, double) { return std::fabs(x - 500) < 12.5 ? kWhite : kGreen; });
  int vmin = kH, vmax = -1;
  for (int u = 40; u <= 170; ++u) {
    const int vl = row_of_line(cam, 500, u);
    ASSERT_GE(vl, 12);
    int top = vl;  // the line's upper border in this column
    while (top > 0 && m[static_cast<std::size_t>(top - 1) * kW + u] == kWhite) --top;
    for (int v = top - 8; v <= top - 3; ++v) m[static_cast<std::size_t>(v) * kW + u] = kWhite;  // the leg
    for (int v = top - 2; v < top; ++v) m[static_cast<std::size_t>(v) * kW + u] = kGreen;
    vmin = std::min(vmin, top - 8);
    vmax = std::max(vmax, vl + 4);
  }
  const cmdash::ImageBox box{35, vmin - 2, 175, vmax};
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  ASSERT_EQ(det.detect(view(m), kClasses, cam, &box, 1), cmdash::LineStatus::Ok);
  EXPECT_EQ(lines_between(det, 30, 180), 1);
  ASSERT_EQ(det.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
  EXPECT_EQ(lines_between(det, 30, 180), 0);
}

TEST(Lines, TheBallBesideALineHidesItsCarpetNotItsPaint) {
  // The ball (any colour but the field's) stands beside a line over half its length: right against
  // its border there, then with two carpet pixels between. Its carpet is hidden there, not missing: the
  // line is found. Against the border beside the whole line it hides all the carpet on that side:
  // nothing to judge the line by, and there is none.
  const cmdash::Camera cam = ers7(220, 0.5, 0.15);
  const auto line = render(cam, [](double x, double) { return std::fabs(x - 500) < 12.5 ? kWhite : kGreen; });
  auto with_ball = [&](int u_lo, int u_hi, bool then_away) {
    auto m = line;
    for (int u = u_lo; u <= u_hi; ++u) {
      int top = row_of_line(cam, 500, u);
      while (top > 0 && m[static_cast<std::size_t>(top - 1) * kW + u] == kWhite) --top;
      const int gap = then_away && u >= (u_lo + u_hi) / 2 ? 2 : 0;  // against the border, then two carpet pixels away
      for (int v = std::max(0, top - gap - 8); v < top - gap; ++v) m[static_cast<std::size_t>(v) * kW + u] = kRed;
    }
    return m;
  };
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  const auto part = with_ball(40, 150, true);
  ASSERT_EQ(det.detect(view(part), kClasses, cam), cmdash::LineStatus::Ok);
  EXPECT_EQ(lines_near_x(det, 500, 30), 1);
  const auto all = with_ball(0, kW - 1, false);
  ASSERT_EQ(det.detect(view(all), kClasses, cam), cmdash::LineStatus::Ok);
  EXPECT_EQ(lines_near_x(det, 500, 30), 0);
}

TEST(Lines, ALineWideningTowardsTheCameraInARobotsBoxIsNoLeg) {
  // A line running away from the camera, seen upright in the image wholly inside a robot's box that
  // reaches the image's bottom (the robot's feet out of view): a leg would be as wide at its top as at
  // its foot, this line widens towards the camera by the projected widths' difference (several pixels
  // over a short stretch, a ratio under 1.5): a line seen past the robot. A white stripe of constant
  // image width there is a leg.
  const cmdash::Camera cam = ers7(220, 0.5, 0.0);
  const double x0 = 290, x1 = 400;
  const auto m = render(cam, [&](double x, double y) {
    return std::fabs(y) < 12.5 && x > x0 && x < x1 ? kWhite : kGreen;
  });
  double u0, v0, u1, v1;
  const double A[3] = {x0, 0, 0}, B[3] = {x1, 0, 0};
  ASSERT_TRUE(cam.project(A, &u0, &v0));
  ASSERT_TRUE(cam.project(B, &u1, &v1));
  double w0 = 0, w1 = 0;
  ASSERT_TRUE(cmdash::projected_line_width(cam, u0, v0, 0, 1, 25, &w0));
  ASSERT_TRUE(cmdash::projected_line_width(cam, u1, v1, 0, 1, 25, &w1));
  ASSERT_GT(w0 - w1, 3.0);
  ASSERT_LT(w0 / w1, 1.5);
  const cmdash::ImageBox box{static_cast<int>(u0) - 40, static_cast<int>(v1) - 60, static_cast<int>(u0) + 40, kH - 1};
  cmdash::LineDetector det;
  ASSERT_TRUE(det.init(kW, kH));
  ASSERT_EQ(det.detect(view(m), kClasses, cam), cmdash::LineStatus::Ok);
  ASSERT_EQ(det.detect(view(m), kClasses, cam, &box, 1), cmdash::LineStatus::Ok);
  EXPECT_EQ(det.num_lines(), 1);
  // The same stretch of white, as wide at its top as at its foot: a leg.
  auto leg = m;
  const int half = static_cast<int>(0.5 * (w0 + w1) / 2);
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u) {
      auto& c = leg[static_cast<std::size_t>(v) * kW + u];
      if (c == kWhite) c = kGreen;
      if (v >= v1 && v <= v0 && std::abs(u - static_cast<int>(u0)) <= half) c = kWhite;
    }
  ASSERT_EQ(det.detect(view(leg), kClasses, cam, &box, 1), cmdash::LineStatus::Ok);
  EXPECT_EQ(det.num_lines(), 0);
}

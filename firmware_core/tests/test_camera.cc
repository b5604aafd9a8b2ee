#include <gtest/gtest.h>

#include <cmath>

#include "cmdash/camera.h"

namespace {

// A level camera 200 mm up looking along robot +x, then tilted down by `tilt` rad.
cmdash::Camera tilted(double tilt) {
  cmdash::Camera c;
  c.fx = 191.9;
  c.fy = 192.2;
  const double ct = std::cos(tilt), st = std::sin(tilt);
  // Columns: camera x = robot -y; camera y = (-st, 0, -ct); camera z = (ct, 0, -st).
  const double R[3][3] = {{0, -st, ct}, {-1, 0, 0}, {0, -ct, -st}};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) c.T[i][j] = R[i][j];
  c.T[2][3] = 200.0;
  return c;
}

}  // namespace

TEST(Camera, ProjectsAndBackProjectsGroundPoints) {
  const auto c = tilted(0.4);
  for (double x = 300; x < 3000; x += 350)
    for (double y = -600; y <= 600; y += 200) {
      const double p[3] = {x, y, 0};
      double u, v, gx, gy;
      if (!c.project(p, &u, &v)) continue;
      ASSERT_TRUE(c.ground_point(u, v, &gx, &gy));
      EXPECT_NEAR(gx, x, 1e-6);
      EXPECT_NEAR(gy, y, 1e-6);
      EXPECT_GT(c.below_horizon(u, v), 0.0);
    }
}

TEST(Camera, PointsBehindAndAboveAreRefused) {
  const auto c = tilted(0.0);
  const double behind[3] = {-500, 0, 0};
  double u, v, x, y;
  EXPECT_FALSE(c.project(behind, &u, &v));
  EXPECT_FALSE(c.ground_point(c.cx, c.cy - 10, &x, &y));  // above the horizon of a level camera
  EXPECT_LT(c.below_horizon(c.cx, c.cy - 10), 0.0);
}

TEST(Camera, HorizonOfALevelCameraIsTheMiddleRow) {
  const auto c = tilted(0.0);
  double u0, v0, du, dv;
  ASSERT_TRUE(c.horizon(&u0, &v0, &du, &dv));
  EXPECT_NEAR(v0, c.cy, 1e-9);
  EXPECT_NEAR(std::fabs(du), 1.0, 1e-9);
  EXPECT_NEAR(dv, 0.0, 1e-9);
  // Ground lies to the right of the direction (v down).
  EXPECT_GT(c.below_horizon(u0 - dv * 5, v0 + du * 5), 0.0);
}

// Robot and ball detection on class maps cast from a tiny scene: a carpet with lines on black,
// upright boxes for robots, an orange sphere for the ball. Geometry, not pixels drawn by hand, so
// the truth boxes and ground points follow from the camera pose.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "cmdash/robots.h"
#include "cmdash/segmentation.h"
#include "robots_scene.h"

namespace {

using namespace robots_scene;

TEST(Robots, FindsARedRobotAheadWithItsDistance) {
  const Camera cam = ers7_camera(250, 0.25);
  Scene s;
  s.robots.push_back({900, 100, 300, 180, 270, RED});
  s.line_x = {500, 1600};
  std::vector<Truth> truth;
  const auto m = render(cam, s, &truth);
  cmdash::RobotDetector det(kW, kH);
  ASSERT_EQ(det.detect(view(m), cam), cmdash::RobotStatus::Ok);
  ASSERT_EQ(det.num_robots(), 1);
  double q;
  const auto* p = best_match(det, truth[0].bbox, &q);
  ASSERT_NE(p, nullptr);
  EXPECT_GE(q, 0.7);
  EXPECT_EQ(p->team, 0);
  // The nearest face of the box is at x = 750; its bottom centre sees the ground there.
  EXPECT_NEAR(p->ground[0], 750, 0.08 * 750);
}

TEST(Robots, DarkUniformIsBlueAndLinesAreNotRobots) {
  const Camera cam = ers7_camera(250, 0.3);
  Scene s;
  s.robots.push_back({1100, -200, 180, 300, 270, BLACK});
  s.line_x = {400, 700, 1800};
  std::vector<Truth> truth;
  const auto m = render(cam, s, &truth);
  cmdash::RobotDetector det(kW, kH);
  ASSERT_EQ(det.detect(view(m), cam), cmdash::RobotStatus::Ok);
  ASSERT_EQ(det.num_robots(), 1);
  double q;
  const auto* p = best_match(det, truth[0].bbox, &q);
  ASSERT_NE(p, nullptr);
  EXPECT_GE(q, 0.6);
  EXPECT_EQ(p->team, 1);

  Scene empty;
  empty.line_x = {300, 450, 700, 1200};
  const auto m2 = render(cam, empty, nullptr);
  ASSERT_EQ(det.detect(view(m2), cam), cmdash::RobotStatus::Ok);
  EXPECT_EQ(det.num_robots(), 0);
}

TEST(Robots, TwoRobotsAtDifferentDistances) {
  const Camera cam = ers7_camera(260, 0.28, 0.05);
  Scene s;
  s.robots.push_back({700, 250, 300, 180, 270, RED});
  s.robots.push_back({1500, -300, 180, 300, 270, BLUE});
  std::vector<Truth> truth;
  const auto m = render(cam, s, &truth);
  cmdash::RobotDetector det(kW, kH);
  ASSERT_EQ(det.detect(view(m), cam), cmdash::RobotStatus::Ok);
  ASSERT_EQ(det.num_robots(), 2);
  double q0, q1;
  const auto* p0 = best_match(det, truth[0].bbox, &q0);
  const auto* p1 = best_match(det, truth[1].bbox, &q1);
  ASSERT_TRUE(p0 && p1);
  EXPECT_GE(q0, 0.6);
  EXPECT_GE(q1, 0.6);
  EXPECT_EQ(p0->team, 0);
  EXPECT_EQ(p1->team, 1);
  EXPECT_LT(p0->distance, p1->distance);
  EXPECT_EQ(det.robots()[0].distance, p0->distance);  // nearest first
}

TEST(Robots, RolledCameraStillFindsTheRobot) {
  for (double roll_deg : {-15.0, 15.0}) {
    const Camera cam = ers7_camera(250, 0.25, 0, roll_deg * kPi / 180);
    Scene s;
    s.robots.push_back({1000, 0, 300, 180, 270, RED});
    s.line_x = {600};
    std::vector<Truth> truth;
    const auto m = render(cam, s, &truth);
    cmdash::RobotDetector det(kW, kH);
    ASSERT_EQ(det.detect(view(m), cam), cmdash::RobotStatus::Ok);
    double q;
    const auto* p = best_match(det, truth[0].bbox, &q);
    ASSERT_NE(p, nullptr) << roll_deg;
    EXPECT_GE(q, 0.6) << roll_deg;
    EXPECT_EQ(p->team, 0);
    EXPECT_EQ(det.num_robots(), 1) << roll_deg;
  }
}

TEST(Robots, BadInputsAndNoGround) {
  const Camera cam = ers7_camera(250, 0.25);
  std::vector<std::uint8_t> small(100 * 80, GREEN);
  cmdash::RobotDetector det(kW, kH);
  EXPECT_EQ(det.detect(cmdash::make_view(small.data(), 100, 80, 1), cam), cmdash::RobotStatus::BadMap);
  EXPECT_EQ(det.detect(cmdash::ImageView{}, cam), cmdash::RobotStatus::BadMap);
  std::vector<std::uint8_t> m(kW * kH, BLACK);
  const Camera up = ers7_camera(250, -0.9);  // looking up: no ground in view
  EXPECT_EQ(det.detect(view(m), up), cmdash::RobotStatus::NoGround);
  EXPECT_EQ(det.num_robots(), 0);
  // All black below the horizon: no field, so nothing to stand on.
  EXPECT_EQ(det.detect(view(m), cam), cmdash::RobotStatus::Ok);
  EXPECT_EQ(det.num_robots(), 0);
}

TEST(Robots, CapacityIsReportedNotOverrun) {
  const Camera cam = ers7_camera(250, 0.3);
  Scene s;
  for (int k = 0; k < 4; ++k) s.robots.push_back({800.0 + 150 * k, -500.0 + 330 * k, 180, 180, 270, RED});
  const auto m = render(cam, s, nullptr);
  cmdash::RobotParams p;
  p.max_robots = 1;
  cmdash::RobotDetector det(kW, kH, p);
  ASSERT_EQ(det.detect(view(m), cam), cmdash::RobotStatus::Ok);
  EXPECT_EQ(det.num_robots(), 1);
  EXPECT_GE(det.dropped(), 1);
}

TEST(Robots, BeaconsAndLinesAlongTheViewAreNotRobots) {
  const Camera cam = ers7_camera(250, 0.2, 0.1);
  Scene s;
  s.carpet_x = 2000;
  s.robots.push_back({1950, -300, 100, 100, 400, WHITE, 1});  // a beacon at the carpet's edge
  s.line_y = {-60, 250};                                      // lines running away from the camera
  s.line_x = {900};
  std::vector<Truth> truth;
  const auto m = render(cam, s, &truth);
  ASSERT_GT(truth[0].bbox[3] - truth[0].bbox[1], 20);  // the beacon is in view, tall
  ASSERT_GT(std::count(m.begin(), m.end(), PINK), 30);
  cmdash::RobotDetector det(kW, kH);
  ASSERT_EQ(det.detect(view(m), cam), cmdash::RobotStatus::Ok);
  EXPECT_EQ(det.num_robots(), 0);
}

TEST(Robots, RobotInFrontOfAGoal) {
  const Camera cam = ers7_camera(250, 0.15);
  Scene s;
  s.carpet_x = 2700;
  s.robots.push_back({2650, 0, 300, 800, 300, WHITE, 2});  // the goal's back wall
  s.robots.push_back({1300, 100, 180, 300, 270, RED});
  std::vector<Truth> truth;
  const auto m = render(cam, s, &truth);
  ASSERT_GT(std::count(m.begin(), m.end(), YELLOW), 200);
  cmdash::RobotDetector det(kW, kH);
  ASSERT_EQ(det.detect(view(m), cam), cmdash::RobotStatus::Ok);
  double q;
  const auto* p = best_match(det, truth[1].bbox, &q);
  ASSERT_NE(p, nullptr);
  EXPECT_GE(q, 0.6);
  EXPECT_EQ(p->team, 0);
  EXPECT_EQ(det.num_robots(), 1);
}

// Random class maps and poses (any roll): outputs stay inside the image and the capacities.
TEST(Robots, RandomMapsAndPosesStayInBounds) {
  unsigned seed = 7;
  auto rnd = [&seed]() {
    seed = seed * 1664525u + 1013904223u;
    return (seed >> 8) / 16777216.0;
  };
  cmdash::RobotParams p;
  p.max_robots = 3;
  cmdash::RobotDetector det(kW, kH, p);
  std::vector<std::uint8_t> m(kW * kH);
  for (int trial = 0; trial < 150; ++trial) {
    const Camera cam = ers7_camera(120 + 200 * rnd(), -0.2 + 1.2 * rnd(), rnd() - 0.5, (rnd() - 0.5) * 1.6);
    for (auto& c : m) c = GREEN;
    const int blobs = static_cast<int>(rnd() * 12);
    for (int b = 0; b < blobs; ++b) {
      const int u0 = static_cast<int>(rnd() * kW), v0 = static_cast<int>(rnd() * kH);
      const int w = 1 + static_cast<int>(rnd() * 60), h = 1 + static_cast<int>(rnd() * 80);
      const std::uint8_t c = static_cast<std::uint8_t>(rnd() * 12);  // includes classes the map has no name for
      for (int v = v0; v < std::min(kH, v0 + h); ++v)
        for (int u = u0; u < std::min(kW, u0 + w); ++u) m[v * kW + u] = c;
    }
    for (int k = 0; k < 300; ++k) m[static_cast<int>(rnd() * (kW * kH - 1))] = static_cast<std::uint8_t>(rnd() * 10);
    const auto st = det.detect(view(m), cam);
    ASSERT_TRUE(st == cmdash::RobotStatus::Ok || st == cmdash::RobotStatus::NoGround);
    ASSERT_LE(det.num_robots(), 3);
    for (int k = 0; k < det.num_robots(); ++k) {
      const auto& r = det.robots()[k];
      ASSERT_TRUE(r.bbox[0] >= 0 && r.bbox[0] <= r.bbox[2] && r.bbox[2] < kW);
      ASSERT_TRUE(r.bbox[1] >= 0 && r.bbox[1] <= r.bbox[3] && r.bbox[3] < kH);
      ASSERT_TRUE(std::isfinite(r.distance));
    }
  }
}

TEST(Robots, TeamNeedsConvincingRed) {
  std::vector<std::uint8_t> m(kW * kH, BLACK);
  const int box[4] = {50, 40, 89, 99};
  cmdash::RobotParams p;
  cmdash::RobotClasses c;
  const double f = 192;
  // 2 red pixels are noise at any range; a 10 x 10 patch at 1 m is a uniform.
  m[50 * kW + 60] = m[51 * kW + 60] = RED;
  EXPECT_EQ(cmdash::robot_team(view(m), box, 1000, f, f, p, c), 1);
  for (int v = 60; v < 70; ++v)
    for (int u = 60; u < 70; ++u) m[v * kW + u] = RED;
  int red = 0, blue = 0;
  EXPECT_EQ(cmdash::robot_team(view(m), box, 1000, f, f, p, c, &red, &blue), 0);
  EXPECT_EQ(red, 102);
  EXPECT_EQ(blue, 0);
  // The same patch is too little for a robot at 300 mm, whose uniform would fill far more pixels.
  EXPECT_EQ(cmdash::robot_team(view(m), box, 300, f, f, p, c), 1);
}

TEST(Ball, FindsTheOrangeSphereWithCentreAndGround) {
  const Camera cam = ers7_camera(250, 0.35);
  Scene s;
  s.ball = true;
  s.bx = 700;
  s.by = -120;
  s.line_x = {500};
  const auto m = render(cam, s, nullptr);
  cmdash::SegmenterParams sp;
  sp.width = kW;
  sp.height = kH;
  cmdash::Segmenter seg(sp);
  ASSERT_EQ(seg.process_class_map(view(m)), cmdash::SegStatus::Ok);
  cmdash::BallPercept b;
  cmdash::detect_ball(seg.regions(), seg.class_head(ORANGE), kW, kH, cam, cmdash::BallParams(), &b);
  ASSERT_TRUE(b.found);
  const double c3[3] = {700, -120, 42.5};
  double u, v;
  ASSERT_TRUE(cam.project(c3, &u, &v));
  EXPECT_NEAR(b.u, u, 1.0);
  EXPECT_NEAR(b.v, v, 1.0);
  EXPECT_NEAR(b.ground[0], 700, 35);
  EXPECT_NEAR(b.ground[1], -120, 35);
  // Radius: the sphere's angular radius in pixels.
  const double range = std::sqrt(700.0 * 700 + 120 * 120 + (250 - 42.5) * (250 - 42.5));
  EXPECT_NEAR(b.radius_px, 42.5 * cam.fx / range, 1.0);
}

TEST(Ball, RejectsImplausibleOrange) {
  const Camera cam = ers7_camera(250, 0.35);
  std::vector<std::uint8_t> m(kW * kH, GREEN);
  // A long thin orange bar is not a ball; a disc far too big for its ground distance is not either.
  for (int u = 20; u < 120; ++u)
    for (int v = 100; v < 104; ++v) m[v * kW + u] = ORANGE;
  cmdash::SegmenterParams sp;
  cmdash::Segmenter seg(sp);
  ASSERT_EQ(seg.process_class_map(view(m)), cmdash::SegStatus::Ok);
  cmdash::BallPercept b;
  cmdash::detect_ball(seg.regions(), seg.class_head(ORANGE), kW, kH, cam, cmdash::BallParams(), &b);
  EXPECT_FALSE(b.found);
  std::vector<std::uint8_t> m2(kW * kH, GREEN);
  for (int v = 0; v < kH; ++v)
    for (int u = 0; u < kW; ++u)
      if ((u - 100) * (u - 100) + (v - 40) * (v - 40) < 30 * 30) m2[v * kW + u] = ORANGE;
  ASSERT_EQ(seg.process_class_map(view(m2)), cmdash::SegStatus::Ok);
  cmdash::detect_ball(seg.regions(), seg.class_head(ORANGE), kW, kH, cam, cmdash::BallParams(), &b);
  EXPECT_FALSE(b.found);
  cmdash::detect_ball(nullptr, -1, kW, kH, cam, cmdash::BallParams(), &b);
  EXPECT_FALSE(b.found);
}

}  // namespace

// The robot detector's steps one at a time (robots_grid.cc, robots_boundary.cc, robots_stretches.cc,
// robots_groups.cc, robots_box.cc, robots_team.cc), through what the detector exposes of each: the
// grid after line removal, the boundary per column, the groups, the boxes, the team.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "cmdash/robots.h"
#include "robots_scene.h"

namespace {

using namespace robots_scene;

int count_roles(const cmdash::RobotDetector& det, cmdash::PixelRole role) {
  int n = 0;
  for (int j = 0; j < det.grid_rows(); ++j)
    for (int i = 0; i < det.grid_cols(); ++i) n += det.grid_role(i, j) == static_cast<std::uint8_t>(role);
  return n;
}

// Merged groups at least `min_cols` grid columns wide (a robot's legs, body and head together;
// stray samples at its outline stay groups of their own and are dropped later by the box checks).
int root_groups(const cmdash::RobotDetector& det, int min_cols = 3) {
  int n = 0;
  for (int k = 0; k < det.num_groups(); ++k) {
    const auto& g = det.group(k);
    n += g.parent == k && g.i1 - g.i0 + 1 >= min_cols;
  }
  return n;
}

// Steps 1-2: lines across the view are white in the map but field on the grid; a robot's white
// side stays white.
TEST(RobotSteps, GridRemovesLinesKeepsARobotsWhite) {
  const Camera cam = ers7_camera(250, 0.3);
  Scene s;
  s.line_x = {450, 700, 1100};
  const auto m = render(cam, s, nullptr);
  ASSERT_GT(std::count(m.begin(), m.end(), WHITE), 200);
  cmdash::RobotDetector det(kW, kH);
  ASSERT_EQ(det.detect(view(m), cam), cmdash::RobotStatus::Ok);
  EXPECT_EQ(count_roles(det, cmdash::PixelRole::White), 0);
  s.robots.push_back({900, 0, 300, 180, 270, RED});
  const auto m2 = render(cam, s, nullptr);
  ASSERT_EQ(det.detect(view(m2), cam), cmdash::RobotStatus::Ok);
  EXPECT_GT(count_roles(det, cmdash::PixelRole::White), 3);
}

// Step 3: a black robot standing in front of the carpet's far edge hides it; the boundary across
// its columns stays where the edge is without it (the convex edge, bridged from the free columns),
// not at the robot's foot.
TEST(RobotSteps, BoundaryBridgesAnOccluderOfAnyColour) {
  const Camera cam = ers7_camera(250, 0.12);
  Scene empty;
  empty.carpet_x = 1800;
  const auto m0 = render(cam, empty, nullptr);
  cmdash::RobotDetector det0(kW, kH);
  ASSERT_EQ(det0.detect(view(m0), cam), cmdash::RobotStatus::Ok);
  std::vector<float> edge(det0.boundary(), det0.boundary() + det0.grid_cols());
  Scene s = empty;
  s.robots.push_back({1400, 0, 180, 300, 270, BLACK, 3});
  std::vector<Truth> truth;
  const auto m = render(cam, s, &truth);
  cmdash::RobotDetector det(kW, kH);
  ASSERT_EQ(det.detect(view(m), cam), cmdash::RobotStatus::Ok);
  ASSERT_EQ(det.grid_cols(), static_cast<int>(edge.size()));
  // The robot's middle grid column.
  double u, v;
  int mid = -1;
  for (int i = 0; i < det.grid_cols(); ++i) {
    det.grid_point(i, 0, &u, &v);
    if (std::fabs(u - 0.5 * (truth[0].bbox[0] + truth[0].bbox[2])) < 2.5) mid = i;
  }
  ASSERT_GE(mid, 0);
  EXPECT_NEAR(det.boundary()[mid], edge[static_cast<std::size_t>(mid)], 1.5);
  // And the robot is found, its top estimated (black against the black hall).
  ASSERT_EQ(det.num_robots(), 1);
  EXPECT_TRUE(det.robots()[0].top_estimated);
}

// Steps 4-5: one robot is one wide group after merging (its legs joined); two robots apart are two.
TEST(RobotSteps, StretchesGroupIntoOneGroupPerRobot) {
  const Camera cam = ers7_camera(250, 0.25);
  Scene s;
  s.robots.push_back({900, 250, 300, 180, 270, RED});
  std::vector<Truth> truth;
  const auto m = render(cam, s, &truth);
  cmdash::RobotDetector det(kW, kH);
  ASSERT_EQ(det.detect(view(m), cam), cmdash::RobotStatus::Ok);
  EXPECT_EQ(root_groups(det), 1);
  // That group spans the robot: legs, belly and head joined, not one leg.
  int widest = 0;
  for (int k = 0; k < det.num_groups(); ++k)
    if (det.group(k).parent == k) widest = std::max(widest, det.group(k).i1 - det.group(k).i0 + 1);
  EXPECT_GE(widest * det.params().grid_step, 0.7 * (truth[0].bbox[2] - truth[0].bbox[0] + 1));
  s.robots.push_back({900, -350, 300, 180, 270, BLUE});
  const auto m2 = render(cam, s, nullptr);
  ASSERT_EQ(det.detect(view(m2), cam), cmdash::RobotStatus::Ok);
  EXPECT_EQ(root_groups(det), 2);
  EXPECT_EQ(det.num_robots(), 2);
}

// Steps 6-7: a white robot standing against the dark hall past the field's edge: its top is
// followed up through its colours, not estimated; a flat black patch on the carpet (a shadow) and a
// box too narrow for a robot at its range are dropped.
TEST(RobotSteps, BoxFollowsTheTopAndChecksThePhysics) {
  const Camera cam = ers7_camera(250, 0.12);
  Scene s;
  s.carpet_x = 1800;
  s.robots.push_back({1400, 0, 180, 300, 270, RED});
  std::vector<Truth> truth;
  const auto m = render(cam, s, &truth);
  cmdash::RobotDetector det(kW, kH);
  ASSERT_EQ(det.detect(view(m), cam), cmdash::RobotStatus::Ok);
  ASSERT_EQ(det.num_robots(), 1);
  EXPECT_FALSE(det.robots()[0].top_estimated);
  EXPECT_GE(iou(det.robots()[0].bbox, truth[0].bbox), 0.7);

  Scene flat;
  flat.robots.push_back({900, 0, 400, 300, 3, BLACK, 3});  // 3 mm high: lies on the carpet
  const auto mf = render(cam, flat, nullptr);
  ASSERT_GT(std::count(mf.begin(), mf.end(), BLACK), 300);
  ASSERT_EQ(det.detect(view(mf), cam), cmdash::RobotStatus::Ok);
  EXPECT_EQ(det.num_robots(), 0);

  Scene pole;
  pole.robots.push_back({900, 0, 40, 40, 270, RED});  // 40 mm wide: no ERS-7
  const auto mp = render(cam, pole, nullptr);
  ASSERT_EQ(det.detect(view(mp), cam), cmdash::RobotStatus::Ok);
  EXPECT_EQ(det.num_robots(), 0);
}

// Steps 8-9: the team needs red of a convincing area at the box's range; the ground point is under
// the box's bottom centre.
TEST(RobotSteps, TeamAndGroundPoint) {
  std::vector<std::uint8_t> m(kW * kH, GREEN);
  const int box[4] = {50, 40, 89, 99};
  for (int v = 60; v < 70; ++v)
    for (int u = 60; u < 70; ++u) m[static_cast<std::size_t>(v * kW + u)] = RED;  // 100 red px
  const cmdash::RobotParams p;
  const cmdash::RobotClasses c;
  int red = 0, blue = 0;
  // 1,200 mm^2 at 1 m is fx fy 1.2e-3 px, about 60 px for the ERS-7: 100 px is convincing there.
  EXPECT_EQ(cmdash::robot_team(view(m), box, 1000.0, 220.0, 220.0, p, c, &red, &blue), 0);
  EXPECT_EQ(red, 100);
  EXPECT_EQ(blue, 0);
  // At 500 mm the same area is four times the pixels: 100 px is not enough.
  EXPECT_EQ(cmdash::robot_team(view(m), box, 500.0, 220.0, 220.0, p, c), 1);

  const Camera cam = ers7_camera(250, 0.25);
  double g[2], d;
  ASSERT_TRUE(cmdash::box_ground_point(cam, box, g, &d));
  double x, y;
  ASSERT_TRUE(cam.ground_point(69.5, 99, &x, &y));
  EXPECT_DOUBLE_EQ(g[0], x);
  EXPECT_DOUBLE_EQ(g[1], y);
  EXPECT_DOUBLE_EQ(d, std::hypot(x, y));
}

}  // namespace

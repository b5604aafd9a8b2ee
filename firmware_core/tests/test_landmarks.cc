// Goals and beacons on class maps cast from a tiny scene in the robot frame: green carpet on black,
// beacons as banded cylinders, goals as three 20 mm walls, upright boxes for robots in front. The
// truth (ground points, band order) follows from the scene, not from pixels drawn by hand.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "cmdash/landmarks.h"
#include "cmdash/segmentation.h"
#include "ers7_camera.h"
#include "landmark_scene.h"

namespace {

using cmdash::Camera;
using cmdash::LandmarkColor;
using cmdash_testing::Beacon;
using cmdash_testing::draw;
using cmdash_testing::ers7_camera;
using cmdash_testing::Goal;
using cmdash_testing::Occluder;
using cmdash_testing::Scene;
using namespace cmdash_testing::landmark_classes;

constexpr int kW = cmdash_testing::kLandmarkW, kH = cmdash_testing::kLandmarkH;

struct Frame {
  cmdash::Segmenter seg{params()};
  cmdash::LandmarkDetector det{kW, kH};
  std::vector<std::uint8_t> map;
  static cmdash::SegmenterParams params() {
    cmdash::SegmenterParams p;
    p.width = kW;
    p.height = kH;
    return p;
  }
  cmdash::LandmarkStatus operator()(const Camera& cam, const Scene& s) {
    map = draw(cam, s);
    return detect_map(cam);
  }
  cmdash::LandmarkStatus detect_map(const Camera& cam) {
    EXPECT_EQ(seg.process_class_map(cmdash::make_view(map.data(), kW, kH, 1)), cmdash::SegStatus::Ok);
    return det.detect(seg, cam);
  }
};

double rel_err(const double g[2], double x, double y) { return std::hypot(g[0] - x, g[1] - y) / std::hypot(x, y); }

TEST(Landmarks, VerticalRangeIsExactOnExactCues) {
  const Camera cam = ers7_camera(200, 0.1, 0.2);
  // A vertical line 1200 mm ahead along bearing 0.15 rad: heights 0, 150, 300 projected.
  const double bx = std::cos(0.15), by = std::sin(0.15);
  double u[3], v[3], z[3] = {0, 150, 300};
  const double cxy[2] = {cam.T[0][3], cam.T[1][3]};
  for (int i = 0; i < 3; ++i) {
    const double p[3] = {cxy[0] + 1200 * bx, cxy[1] + 1200 * by, z[i]};
    ASSERT_TRUE(cam.project(p, &u[i], &v[i]));
  }
  double d, b[2], rms;
  ASSERT_TRUE(cmdash::vertical_range(cam, u, v, z, 3, &d, b, &rms));
  EXPECT_NEAR(d, 1200, 1e-6);
  EXPECT_NEAR(b[0], bx, 1e-9);
  EXPECT_NEAR(b[1], by, 1e-9);
  EXPECT_LT(rms, 1e-6);
  // A single cue at the camera's own height fixes nothing.
  const double zh[1] = {200};
  double uh[1], vh[1];
  const double ph[3] = {cxy[0] + 1000, cxy[1], 200};
  ASSERT_TRUE(cam.project(ph, &uh[0], &vh[0]));
  EXPECT_FALSE(cmdash::vertical_range(cam, uh, vh, zh, 1, &d, b, &rms));
}

TEST(Landmarks, ImageUpPointsUpForALevelCamera) {
  double du, dv;
  cmdash::image_up(ers7_camera(200, 0.0), 50, 30, &du, &dv);
  EXPECT_NEAR(du, 0, 1e-9);
  EXPECT_NEAR(dv, -1, 1e-9);
}

struct BeaconCase {
  double height, tilt, pan, roll, x, y;
};

class BeaconRange : public ::testing::TestWithParam<BeaconCase> {};

TEST_P(BeaconRange, FoundWithItsBandsAndGroundPoint) {
  const BeaconCase c = GetParam();
  const Camera cam = ers7_camera(c.height, c.tilt, c.pan, c.roll);
  for (int order = 0; order < 2; ++order) {
    Scene s;
    s.beacons.push_back(order == 0 ? Beacon{c.x, c.y, PINK, YELLOW} : Beacon{c.x, c.y, SKY, PINK});
    Frame run;
    ASSERT_EQ(run(cam, s), cmdash::LandmarkStatus::Ok);
    ASSERT_EQ(run.det.num_beacons(), 1) << c.x << " " << c.y;
    const auto& b = run.det.beacons()[0];
    EXPECT_EQ(b.top, order == 0 ? LandmarkColor::Pink : LandmarkColor::Skyblue);
    EXPECT_EQ(b.bottom, order == 0 ? LandmarkColor::Yellow : LandmarkColor::Pink);
    EXPECT_LT(rel_err(b.ground, c.x, c.y), 0.05) << b.ground[0] << " " << b.ground[1];
    double u, v;
    const double p[3] = {c.x, c.y, 300};
    ASSERT_TRUE(cam.project(p, &u, &v));
    EXPECT_LT(std::hypot(b.image[0] - u, b.image[1] - v), 2.0);
    EXPECT_GE(b.cues, 2);
    EXPECT_EQ(run.det.num_goals(), 0);  // a band is no goal
  }
}

INSTANTIATE_TEST_SUITE_P(Poses, BeaconRange,
                         ::testing::Values(BeaconCase{200, 0.05, 0.0, 0.0, 1200, 100},
                                           BeaconCase{150, 0.0, 0.3, 0.03, 2000, 600},
                                           BeaconCase{270, 0.1, -0.2, -0.05, 900, -250},
                                           BeaconCase{250, -0.05, 0.0, 0.0, 2800, 0},
                                           BeaconCase{130, -0.1, 0.0, 0.06, 900, 50}));

struct GoalCase {
  double height, tilt, pan, roll, front, cy;
};

class GoalPosts : public ::testing::TestWithParam<GoalCase> {};

TEST_P(GoalPosts, PostsWhereTheyMeetTheCarpet) {
  const GoalCase c = GetParam();
  const Camera cam = ers7_camera(c.height, c.tilt, c.pan, c.roll);
  Scene s;
  s.goals.push_back(Goal{c.front, c.cy, YELLOW});
  Frame run;
  ASSERT_EQ(run(cam, s), cmdash::LandmarkStatus::Ok);
  ASSERT_EQ(run.det.num_goals(), 1);
  const auto& g = run.det.goals()[0];
  EXPECT_EQ(g.color, LandmarkColor::Yellow);
  // Every post in view is found, near where it truly is.
  const double posts[2][2] = {{c.front, c.cy + 410}, {c.front, c.cy - 410}};
  int in_view = 0;
  for (const auto& p : posts) {
    double u, v;
    const double q[3] = {p[0], p[1], 0};
    if (!cam.project(q, &u, &v) || u < 1 || u > kW - 2 || v < 0 || v > kH - 2) continue;
    ++in_view;
    bool found = false;
    for (int k = 0; k < g.num_posts; ++k) {
      const auto& d = g.posts[k];
      if (std::hypot(d.image[0] - u, d.image[1] - v) <= 3.0) {
        found = true;
        EXPECT_LT(rel_err(d.ground, p[0], p[1]), 0.05);
      }
    }
    EXPECT_TRUE(found) << "post at " << p[0] << ", " << p[1] << " (" << u << ", " << v << ")";
  }
  EXPECT_EQ(g.num_posts, in_view);
}

INSTANTIATE_TEST_SUITE_P(Poses, GoalPosts,
                         ::testing::Values(GoalCase{200, 0.05, 0.0, 0.0, 2000, 0},       // head on
                                           GoalCase{250, 0.1, 0.35, 0.02, 1500, 700},    // from the right
                                           GoalCase{150, 0.0, -0.3, -0.03, 1800, -600},  // from the left
                                           GoalCase{230, 0.2, 0.0, 0.0, 1000, 300}));    // close, one post cut

// The goal line in front of the posts, 25 mm (the rules) and 30 mm (the widest paint), from as near
// as 0.6 m, where it shows more rows than any fixed pixel count would allow.
class GoalLine : public ::testing::TestWithParam<GoalCase> {};

TEST_P(GoalLine, PostsOnTheGoalLine) {
  const GoalCase c = GetParam();
  const Camera cam = ers7_camera(c.height, c.tilt, c.pan, c.roll);
  for (double width : {25.0, 30.0}) {
    Scene s;
    s.goals.push_back(Goal{c.front, c.cy, SKY});
    s.goal_line = width;
    Frame run;
    ASSERT_EQ(run(cam, s), cmdash::LandmarkStatus::Ok);
    ASSERT_EQ(run.det.num_goals(), 1);
    const auto& g = run.det.goals()[0];
    int in_view = 0, found = 0;
    for (double py : {c.cy + 410, c.cy - 410}) {
      double u, v;
      const double q[3] = {c.front, py, 0};
      if (!cam.project(q, &u, &v) || u < 1 || u > kW - 2 || v < 0 || v > kH - 2) continue;
      ++in_view;
      for (int k = 0; k < g.num_posts; ++k)
        if (std::hypot(g.posts[k].image[0] - u, g.posts[k].image[1] - v) <= 3.0 && rel_err(g.posts[k].ground, c.front, py) < 0.05)
          ++found;
    }
    EXPECT_GE(in_view, 1);
    EXPECT_EQ(found, in_view) << "line " << width << " mm";
    EXPECT_EQ(g.num_posts, in_view);
  }
}

INSTANTIATE_TEST_SUITE_P(Poses, GoalLine,
                         ::testing::Values(GoalCase{200, 0.05, 0.0, 0.0, 2000, 0},
                                           GoalCase{250, 0.1, 0.35, 0.02, 1500, 700},
                                           GoalCase{180, 0.3, 0.0, 0.0, 600, 400},     // near, the left post
                                           GoalCase{160, 0.25, 0.0, 0.0, 700, -380},   // near, the right post
                                           GoalCase{200, 0.2, 1.15, 0.0, 450, 1150},   // beside the goal: the line
                                           GoalCase{220, 0.2, -1.1, 0.0, 500, -1100}));  // seen obliquely, more rows

// Where two bands meet, blur mixes their colours, and the mixed pixels take any class between them
// (yellow and pink make orange; sky-blue and pink white): the border is still found.
TEST(Landmarks, BandBorderOfMixedPixelsOfAnyClass) {
  constexpr std::uint8_t ORANGE = 3;
  const Camera cam = ers7_camera(200, 0.05);
  for (int order = 0; order < 2; ++order) {
    for (std::uint8_t mixed : {ORANGE, WHITE}) {
      Scene s;
      s.beacons.push_back(order == 0 ? Beacon{1300, 150, PINK, YELLOW} : Beacon{1300, 150, YELLOW, PINK});
      Frame run;
      run.map = draw(cam, s);
      const std::uint8_t top = s.beacons[0].top, bottom = s.beacons[0].bottom;
      // One mixed pixel at the border in every column: the top band's lowest.
      for (int u = 0; u < kW; ++u)
        for (int v = 1; v < kH; ++v) {
          std::uint8_t& a = run.map[static_cast<std::size_t>((v - 1) * kW + u)];
          if (a == top && run.map[static_cast<std::size_t>(v * kW + u)] == bottom) a = mixed;
        }
      ASSERT_EQ(run.detect_map(cam), cmdash::LandmarkStatus::Ok);
      ASSERT_EQ(run.det.num_beacons(), 1) << "order " << order << " mixed class " << int(mixed);
      const auto& b = run.det.beacons()[0];
      EXPECT_EQ(b.top, order == 0 ? LandmarkColor::Pink : LandmarkColor::Yellow);
      EXPECT_LT(rel_err(b.ground, 1300, 150), 0.05);
      EXPECT_GE(b.cues, 2);
    }
  }
}

// A beacon cut by the image's left or right edge: its axis is half its image width in from the
// bands' other side, not at the middle of what shows.
TEST(Landmarks, ABeaconCutByTheImageSideKeepsItsAxis) {
  const Camera cam = ers7_camera(200, 0.05);
  for (int side = 0; side < 2; ++side) {
    // Slide the beacon (1200 mm ahead) sideways until its axis projects 1.5 px inside the edge.
    double y = 0, u = 0, v = 0;
    const double p[3] = {1200, 0, 300};
    for (int i = 0; i < 4000; ++i) {
      y = (side == 0 ? 1 : -1) * 0.5 * i;
      const double q[3] = {p[0], y, 300};
      ASSERT_TRUE(cam.project(q, &u, &v));
      if (side == 0 ? u <= 1.5 : u >= kW - 2.5) break;
    }
    Scene s;
    s.beacons.push_back(Beacon{1200, y, PINK, SKY});
    Frame run;
    ASSERT_EQ(run(cam, s), cmdash::LandmarkStatus::Ok);
    ASSERT_EQ(run.det.num_beacons(), 1) << "side " << side;
    const auto& b = run.det.beacons()[0];
    EXPECT_LT(std::hypot(b.image[0] - u, b.image[1] - v), 1.5) << b.image[0] << " vs " << u;
    EXPECT_LT(rel_err(b.ground, 1200, y), 0.05);
  }
}

TEST(Landmarks, AHiddenPostIsNotReported) {
  const Camera cam = ers7_camera(200, 0.05);
  Scene s;
  s.goals.push_back(Goal{2000, 0, SKY});
  s.boxes.push_back(Occluder{1200, 250, 180, 120, 270});  // a robot in front of the left post
  Frame run;
  ASSERT_EQ(run(cam, s), cmdash::LandmarkStatus::Ok);
  ASSERT_EQ(run.det.num_goals(), 1);
  const auto& g = run.det.goals()[0];
  EXPECT_EQ(g.color, LandmarkColor::Skyblue);
  ASSERT_EQ(g.num_posts, 1);
  EXPECT_LT(rel_err(g.posts[0].ground, 2000, -410), 0.05);
}

TEST(Landmarks, BeaconsAndAGoalTogether) {
  const Camera cam = ers7_camera(220, 0.05, 0.1);
  Scene s;
  s.goals.push_back(Goal{2600, -200, YELLOW});
  s.beacons.push_back(Beacon{1600, 700, PINK, YELLOW});
  s.beacons.push_back(Beacon{1400, -600, YELLOW, PINK});
  Frame run;
  ASSERT_EQ(run(cam, s), cmdash::LandmarkStatus::Ok);
  EXPECT_EQ(run.det.num_beacons(), 2);
  ASSERT_EQ(run.det.num_goals(), 1);
  EXPECT_EQ(run.det.goals()[0].num_posts, 2);
}

TEST(Landmarks, CapacityOverflowIsCounted) {
  const Camera cam = ers7_camera(220, 0.05);
  Scene s;
  s.beacons.push_back(Beacon{1600, 400, PINK, YELLOW});
  s.beacons.push_back(Beacon{1500, -400, YELLOW, PINK});
  cmdash::LandmarkParams p;
  p.max_beacons = 1;
  Frame run;
  run.det = cmdash::LandmarkDetector(kW, kH, p);
  ASSERT_EQ(run(cam, s), cmdash::LandmarkStatus::Ok);
  EXPECT_EQ(run.det.num_beacons(), 1);
  EXPECT_EQ(run.det.dropped(), 1);
}

TEST(Landmarks, EmptyFieldAndBadInputs) {
  const Camera cam = ers7_camera(220, 0.1);
  Frame run;
  ASSERT_EQ(run(cam, Scene{}), cmdash::LandmarkStatus::Ok);
  EXPECT_EQ(run.det.num_beacons(), 0);
  EXPECT_EQ(run.det.num_goals(), 0);
  // A detector of another size refuses the frame.
  cmdash::LandmarkDetector other(100, 80);
  EXPECT_EQ(other.detect(run.seg, cam), cmdash::LandmarkStatus::BadMap);
  // Looking straight down: no horizon.
  EXPECT_EQ(run.det.detect(run.seg, ers7_camera(220, 3.14159265358979 / 2)), cmdash::LandmarkStatus::NoHorizon);
}

TEST(Landmarks, ANonBeaconPairTooWideForItsRangeIsRejected) {
  // A pink and a yellow box stacked, 600 mm wide: coloured like a beacon, far too wide for one.
  const Camera cam = ers7_camera(200, 0.0);
  Scene s;
  s.boxes.clear();
  Frame run;
  run.map.assign(static_cast<std::size_t>(kW * kH), GREEN);
  for (int v = 0; v < 80; ++v)
    for (int u = 60; u < 150; ++u) run.map[static_cast<std::size_t>(v * kW + u)] = v < 40 ? PINK : YELLOW;
  for (int v = 0; v < 79; ++v)
    for (int u = 0; u < kW; ++u)
      if (u < 60 || u >= 150) run.map[static_cast<std::size_t>(v * kW + u)] = BLACK;
  ASSERT_EQ(run.seg.process_class_map(cmdash::make_view(run.map.data(), kW, kH, 1)), cmdash::SegStatus::Ok);
  ASSERT_EQ(run.det.detect(run.seg, cam), cmdash::LandmarkStatus::Ok);
  EXPECT_EQ(run.det.num_beacons(), 0);
}

}  // namespace

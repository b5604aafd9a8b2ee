// Localization stage: each step (motion, sensor models, resampling, resetting, estimate) and the whole
// filter on percepts made from the field model through a known pose.
#include <gtest/gtest.h>

#include <cmath>

#include "cmdash/localization.h"

using namespace cmdash;

namespace {

constexpr double kPi = 3.14159265358979323846;

// The robot-frame position of field point (fx, fy) seen from pose.
void to_robot(const Pose2& pose, double fx, double fy, float* rx, float* ry) {
  const double c = std::cos(pose.theta), s = std::sin(pose.theta);
  const double dx = fx - pose.x, dy = fy - pose.y;
  *rx = static_cast<float>(c * dx + s * dy);
  *ry = static_cast<float>(-s * dx + c * dy);
}

// What an ideal vision sees from `pose`: every beacon, post and corner within `range`, and the pieces
// of the field lines within it (clipped to a disc, crudely: both ends must be in range).
LocalizationPercepts ideal_percepts(const FieldModel& f, const Pose2& pose, double range = 2500.0) {
  LocalizationPercepts o;
  for (int i = 0; i < f.n_beacons; ++i) {
    float x, y;
    to_robot(pose, f.beacons[i].x, f.beacons[i].y, &x, &y);
    if (std::hypot(x, y) < range) o.add_beacon(f.beacons[i].top, f.beacons[i].bottom, x, y);
  }
  for (int i = 0; i < f.n_posts; ++i) {
    float x, y;
    to_robot(pose, f.posts[i].x, f.posts[i].y, &x, &y);
    if (std::hypot(x, y) < range) o.add_post(f.posts[i].color, x, y);
  }
  for (int i = 0; i < f.n_corners; ++i) {
    float x, y;
    to_robot(pose, f.corners[i].x, f.corners[i].y, &x, &y);
    if (std::hypot(x, y) < range)
      o.add_corner(f.corners[i].type, x, y, static_cast<float>(wrap_angle(f.corners[i].heading - pose.theta)));
  }
  for (int i = 0; i < f.n_segments; ++i) {
    const FieldSegment& g = f.segments[i];
    // Points of the segment within range: its sub-segment between the first and last such point.
    double t0 = 2, t1 = -1;
    for (int k = 0; k <= 50; ++k) {
      const double t = k / 50.0;
      const double x = g.x1 + t * (g.x2 - g.x1) - pose.x, y = g.y1 + t * (g.y2 - g.y1) - pose.y;
      if (std::hypot(x, y) < range) t0 = std::min(t0, t), t1 = std::max(t1, t);
    }
    if (t1 <= t0) continue;
    float x1, y1, x2, y2;
    to_robot(pose, g.x1 + t0 * (g.x2 - g.x1), g.y1 + t0 * (g.y2 - g.y1), &x1, &y1);
    to_robot(pose, g.x1 + t1 * (g.x2 - g.x1), g.y1 + t1 * (g.y2 - g.y1), &x2, &y2);
    o.add_line(x1, y1, x2, y2);
  }
  return o;
}

}  // namespace

TEST(LocalizationField, Field2005MatchesTheContract) {
  const FieldModel f = field_2005();
  EXPECT_EQ(f.n_segments, 11);
  EXPECT_EQ(f.n_corners, 16);
  EXPECT_EQ(f.n_posts, 4);
  EXPECT_EQ(f.n_beacons, 4);
  // Pink on top on the left half (y > 0), at the bottom on the right.
  for (int i = 0; i < f.n_beacons; ++i) EXPECT_EQ(f.beacons[i].top == kColorPink, f.beacons[i].y > 0);
}

TEST(LocalizationMotion, DeltaIsInTheOldRobotFrame) {
  const Pose2 a{100, 200, kPi / 2}, b{100, 500, kPi};
  const Pose2 d = odometry_delta(a, b);
  EXPECT_NEAR(d.x, 300, 1e-9);
  EXPECT_NEAR(d.y, 0, 1e-9);
  EXPECT_NEAR(d.theta, kPi / 2, 1e-12);
}

TEST(LocalizationMotion, NoiseGrowsWithTheMotion) {
  LocalizationParams p;
  Rng rng(3);
  auto spread = [&](const Pose2& delta) {
    SampleSet s;
    s.resize(2000);
    motion_update(p, delta, 0.0, &s, &rng);
    double mx = 0, vx = 0;
    for (int i = 0; i < s.n; ++i) mx += s.x[i];
    mx /= s.n;
    for (int i = 0; i < s.n; ++i) vx += (s.x[i] - mx) * (s.x[i] - mx);
    return std::make_pair(mx, std::sqrt(vx / s.n));
  };
  const auto still = spread(Pose2{0, 0, 0});
  const auto walk = spread(Pose2{100, 0, 0});
  EXPECT_NEAR(walk.first, 100, 2.0);
  EXPECT_NEAR(still.second, p.trans_floor, 0.5);
  EXPECT_NEAR(walk.second, p.trans_floor + p.trans_per_mm * 100, 1.0);
}

TEST(LocalizationMotion, AStuckShareStaysWhereItWas) {
  LocalizationParams p;
  Rng rng(5);
  SampleSet s;
  s.resize(4000);
  motion_update(p, Pose2{200, 0, 1.0}, 0.25, &s, &rng);
  int stayed = 0, moved = 0;
  for (int i = 0; i < s.n; ++i) {
    // Stuck: within a few floor sigmas of the start, heading unchanged; the others walked and turned.
    if (std::hypot(s.x[i], s.y[i]) < 5 * p.trans_floor && std::fabs(s.theta[i]) < 5 * p.rot_floor) ++stayed;
    if (std::fabs(s.x[i] - 200) < 5 * (p.trans_floor + p.trans_per_mm * 200 + p.trans_per_rad) &&
        std::fabs(s.theta[i] - 1.0) < 5 * (p.rot_floor + p.rot_per_rad * 1.0 + p.rot_per_mm * 200))
      ++moved;
  }
  EXPECT_NEAR(stayed / 4000.0, 0.25, 0.03);
  EXPECT_EQ(stayed + moved, s.n);
  // Being stuck lasts: with no new entries, stuck_stay of the stuck samples stand still again.
  int flagged = 0;
  for (int i = 0; i < s.n; ++i) flagged += s.stuck[i];
  EXPECT_EQ(flagged, stayed);
  const SampleSet before = s;
  motion_update(p, Pose2{200, 0, 1.0}, 0.0, &s, &rng);
  int still = 0;
  for (int i = 0; i < s.n; ++i)
    still += before.stuck[i] && std::hypot(s.x[i] - before.x[i], s.y[i] - before.y[i]) < 5 * p.trans_floor;
  EXPECT_NEAR(static_cast<double>(still) / stayed, p.stuck_stay, 0.06);
}

TEST(LocalizationSensor, DistanceTablesKnowTheLines) {
  LineDistanceTables t;
  ASSERT_TRUE(t.build(field_2005(), 20));
  EXPECT_LE(t.distance(0, 1000, 1800), 15);     // on the left sideline (runs along x)
  EXPECT_NEAR(t.distance(1, 1000, 1800), 1000, 15);  // the nearest line along y is the halfway line
  EXPECT_LE(t.distance(1, 0, 1000), 15);
  EXPECT_LE(t.distance(0, 180, 0), 15);         // the circle counts for both
  EXPECT_LE(t.distance(1, 0, -180), 15);
  // The 2005 field is symmetric about both axes: one quadrant is stored. A field that is not (one
  // penalty area's front line missing) keeps the whole carpet; both answer like the lines themselves.
  EXPECT_TRUE(t.quadrant());
  FieldModel lop = field_2005();
  for (int k = 0; k < lop.n_segments; ++k)
    if (lop.segments[k].x1 == -2050.0f && lop.segments[k].x2 == -2050.0f) lop.segments[k] = lop.segments[--lop.n_segments];
  LineDistanceTables u;
  ASSERT_TRUE(u.build(lop, 20));
  EXPECT_FALSE(u.quadrant());
  EXPECT_LE(t.distance(1, -2050, 300), 15);
  EXPECT_GT(u.distance(1, -2050, 300), 500);  // the goal line (x = -2700) or the halfway line is nearest
  EXPECT_LE(u.distance(1, 2050, 300), 15);
  Rng rng(4);
  for (int k = 0; k < 200; ++k) {
    const double x = (2 * rng.uniform() - 1) * 2900, y = (2 * rng.uniform() - 1) * 2000;
    for (int axis = 0; axis < 2; ++axis) {
      // The stored quadrant answers for the whole carpet, mirrored.
      EXPECT_NEAR(t.distance(axis, x, y), t.distance(axis, -x, y), 0.5);
      EXPECT_NEAR(t.distance(axis, x, y), t.distance(axis, x, -y), 0.5);
    }
  }
}

TEST(LocalizationSensor, TruePoseIsLikelierThanShiftedOnes) {
  const FieldModel f = field_2005();
  LineDistanceTables t;
  ASSERT_TRUE(t.build(f, 20));
  LocalizationParams p;
  const Pose2 truth{-800, 600, 0.7};
  const LocalizationPercepts o = ideal_percepts(f, truth);
  int terms = 0;
  const double at = percept_log_likelihood(p, f, t, o, truth, &terms);
  EXPECT_GT(terms, 5);
  for (const Pose2& off : {Pose2{200, 0, 0}, Pose2{0, -200, 0}, Pose2{0, 0, 0.15}, Pose2{-300, 300, -0.2}}) {
    const Pose2 q{truth.x + off.x, truth.y + off.y, truth.theta + off.theta};
    EXPECT_LT(percept_log_likelihood(p, f, t, o, q, nullptr), at - 1.0);
  }
}

TEST(LocalizationSensor, EachKindAloneAgreesWithItsModel) {
  const FieldModel f = field_2005();
  LineDistanceTables t;
  ASSERT_TRUE(t.build(f, 20));
  LocalizationParams p;
  const Pose2 truth{1800, -300, -0.4};
  const LocalizationPercepts all = ideal_percepts(f, truth, 3000);
  const Pose2 wrong{1500, 100, 0.1};
  // Beacons, posts, corners, lines: each alone prefers the true pose.
  LocalizationPercepts b, g, c, l;
  for (int i = 0; i < all.n_beacons; ++i) b.beacons[b.n_beacons++] = all.beacons[i];
  for (int i = 0; i < all.n_posts; ++i) g.posts[g.n_posts++] = all.posts[i];
  for (int i = 0; i < all.n_corners; ++i) c.corners[c.n_corners++] = all.corners[i];
  for (int i = 0; i < all.n_lines; ++i) l.lines[l.n_lines++] = all.lines[i];
  for (const LocalizationPercepts* o : {&b, &g, &c, &l}) {
    ASSERT_GT(o->count(), 0);
    EXPECT_GT(percept_log_likelihood(p, f, t, *o, truth, nullptr), percept_log_likelihood(p, f, t, *o, wrong, nullptr));
  }
  // The centre circle, modulo pi: both of its directions are equally likely.
  LocalizationPercepts circ;
  circ.has_circle = true;
  float x, y;
  const Pose2 near{400, 200, 2.0};
  to_robot(near, 0, 0, &x, &y);
  circ.circle_x = x, circ.circle_y = y;
  circ.circle_heading = static_cast<float>(wrap_angle(kPi / 2 - near.theta));
  const double ll = percept_log_likelihood(p, f, t, circ, near, nullptr);
  EXPECT_NEAR(ll, 0.0, 0.02);  // the tabulated mixture is within 1% of the exact one
  EXPECT_NEAR(percept_log_likelihood(p, f, t, circ, Pose2{-400, -200, 2.0 - kPi}, nullptr), ll, 1e-3);
}

TEST(LocalizationSensor, FarBeaconsCountFarLinesDoNot) {
  const FieldModel f = field_2005();
  LineDistanceTables t;
  ASSERT_TRUE(t.build(f, 20));
  LocalizationParams p;
  // 4.2 m from the beacon at (1350, 1950), beyond the lines' max_range but within landmark_max_range.
  const Pose2 truth{-2200, 0, 0.5};
  LocalizationPercepts o;
  float x, y;
  to_robot(truth, f.beacons[0].x, f.beacons[0].y, &x, &y);
  ASSERT_GT(std::hypot(x, y), p.max_range);
  o.add_beacon(f.beacons[0].top, f.beacons[0].bottom, x, y);
  o.add_line(x - 200, y, x + 200, y);  // a line as far away: dropped
  int terms = 0;
  const double at = percept_log_likelihood(p, f, t, o, truth, &terms);
  EXPECT_EQ(terms, 1);
  EXPECT_GT(at, percept_log_likelihood(p, f, t, o, Pose2{-2200, 0, 0.9}, nullptr) + 1.0);
  p.landmark_max_range = p.max_range;
  percept_log_likelihood(p, f, t, o, truth, &terms);
  EXPECT_EQ(terms, 0);
}

TEST(LocalizationSamples, HeadingsKeepTheirCosineAndSine) {
  // cos_t, sin_t are kept with theta by every step of an update (motion, resampling, resetting).
  const FieldModel f = field_2005();
  Localizer loc;
  ASSERT_EQ(loc.init(), LocalizationStatus::Ok);
  const Pose2 truth{-1900, -400, 2.5};
  LocalizationResult r;
  for (int k = 0; k < 20; ++k) {
    ASSERT_EQ(loc.update(Pose2{10.0 * k, 0, 0.05 * k}, ideal_percepts(f, truth, 2500), &r), LocalizationStatus::Ok);
    const SampleSet& s = loc.samples();
    for (int i = 0; i < s.n; ++i) {
      ASSERT_DOUBLE_EQ(s.cos_t[i], std::cos(s.theta[i]));
      ASSERT_DOUBLE_EQ(s.sin_t[i], std::sin(s.theta[i]));
    }
  }
  EXPECT_GT(r.resets + r.cluster, 0);
}

TEST(LocalizationResample, LowVarianceCopiesByWeight) {
  SampleSet s, scratch;
  s.resize(100);
  scratch.resize(100);
  for (int i = 0; i < 100; ++i) s.x[i] = i, s.w[i] = (i == 7) ? 0.5 : 0.5 / 99;
  Rng rng(5);
  resample_low_variance(&s, &scratch, &rng);
  int sevens = 0;
  for (int i = 0; i < 100; ++i) sevens += s.x[i] == 7;
  EXPECT_GE(sevens, 49);
  EXPECT_LE(sevens, 51);
  for (int i = 0; i < 100; ++i) EXPECT_DOUBLE_EQ(s.w[i], 0.01);
}

TEST(LocalizationReset, DrawsLieNearTheTruth) {
  const FieldModel f = field_2005();
  LocalizationParams p;
  p.reset_pos_sigma = 0, p.reset_rot_sigma = 0;
  const Pose2 truth{1000, 900, 0.9};
  LocalizationPercepts two;  // two beacons: one exact pose
  for (int i : {0, 2}) {
    float x, y;
    to_robot(truth, f.beacons[i].x, f.beacons[i].y, &x, &y);
    two.add_beacon(f.beacons[i].top, f.beacons[i].bottom, x, y);
  }
  Rng rng(9);
  int exact = 0;
  for (int k = 0; k < 50; ++k) {
    Pose2 q;
    if (!pose_from_percepts(p, f, two, &rng, &q)) continue;
    // A pair gives the truth; a single beacon a pose on its circle at the seen range.
    const double r0 = std::hypot(f.beacons[0].x - truth.x, f.beacons[0].y - truth.y);
    const double r2 = std::hypot(f.beacons[2].x - truth.x, f.beacons[2].y - truth.y);
    const double q0 = std::hypot(f.beacons[0].x - q.x, f.beacons[0].y - q.y);
    const double q2 = std::hypot(f.beacons[2].x - q.x, f.beacons[2].y - q.y);
    EXPECT_TRUE(std::fabs(q0 - r0) < 1e-3 || std::fabs(q2 - r2) < 1e-3);
    exact += std::hypot(q.x - truth.x, q.y - truth.y) < 1e-3 && std::fabs(wrap_angle(q.theta - truth.theta)) < 1e-6;
  }
  EXPECT_GT(exact, 5);
  // Lines alone imply nothing.
  LocalizationPercepts lines;
  lines.add_line(500, -500, 500, 500);
  Pose2 q;
  EXPECT_FALSE(pose_from_percepts(p, f, lines, &rng, &q));
}

TEST(LocalizationReset, ResettingKeepsTheLikeliestCandidate) {
  const FieldModel f = field_2005();
  LineDistanceTables t;
  ASSERT_TRUE(t.build(f, 20));
  LocalizationParams p;
  const Pose2 truth{-1900, -400, 2.5};
  const LocalizationPercepts o = ideal_percepts(f, truth, 2500);
  SampleSet s;
  s.resize(50);
  Rng rng(11);
  for (int i = 0; i < s.n; ++i) s.x[i] = 2000, s.y[i] = 1000, s.theta[i] = 0;
  PerceptEvaluator eval;
  eval.prepare(p, f, o);
  EXPECT_EQ(sensor_reset(p, f, t, o, eval, 20, &s, &rng), 20);
  int near = 0;
  for (int i = 0; i < s.n; ++i)
    near += std::hypot(s.x[i] - truth.x, s.y[i] - truth.y) < 300 && std::fabs(wrap_angle(s.theta[i] - truth.theta)) < 0.3;
  EXPECT_GE(near, 12);
}

TEST(LocalizationEstimate, PicksTheHeavierCluster) {
  const FieldModel f = field_2005();
  LocalizationParams p;
  SampleSet s;
  s.resize(100);
  Rng rng(2);
  for (int i = 0; i < 100; ++i) {
    const bool a = i < 60;
    s.x[i] = (a ? 1000 : -1000) + 30 * rng.normal();
    s.y[i] = (a ? 500 : -500) + 30 * rng.normal();
    s.theta[i] = (a ? 3.1 : 0.0) + 0.05 * rng.normal();  // cluster a straddles the +-pi seam
    s.w[i] = 0.01;
  }
  s.sync_trig();
  std::vector<double> cells;
  LocalizationResult r;
  estimate_pose(p, f, s, &cells, &r);
  EXPECT_NEAR(r.pose.x, 1000, 15);
  EXPECT_NEAR(r.pose.y, 500, 15);
  EXPECT_LT(std::fabs(wrap_angle(r.pose.theta - 3.1)), 0.03);
  EXPECT_EQ(r.cluster, 60);
  EXPECT_NEAR(std::sqrt(r.cov[0][0]), 30, 8);
  EXPECT_NEAR(std::sqrt(r.cov[2][2]), 0.05, 0.015);
}

TEST(Localizer, RefusesBadParamsAndInput) {
  LocalizationParams p;
  p.samples = 0;
  Localizer bad(p);
  EXPECT_EQ(bad.init(), LocalizationStatus::BadParams);
  LocalizationResult r;
  EXPECT_EQ(bad.update(Pose2{}, LocalizationPercepts{}, &r), LocalizationStatus::NotInitialised);
  Localizer ok;
  ASSERT_EQ(ok.init(), LocalizationStatus::Ok);
  EXPECT_EQ(ok.update(Pose2{NAN, 0, 0}, LocalizationPercepts{}, &r), LocalizationStatus::BadInput);
}

// A robot walking a circle with biased odometry, seeing ideal percepts: tracked within a few cm; then
// kidnapped, and found again by sensor resetting.
TEST(Localizer, TracksAndRecoversFromAKidnap) {
  const FieldModel f = field_2005();
  Localizer loc;
  ASSERT_EQ(loc.init(), LocalizationStatus::Ok);
  Pose2 truth{-1000, 0, kPi / 2}, odo{0, 0, 0};
  loc.reset_to(truth, 50, 0.05);
  LocalizationResult r;
  double worst_tracked = 0;
  for (int k = 0; k < 300; ++k) {
    if (k == 150) truth = Pose2{1500, -900, -2.0};  // kidnapped: odometry does not see it
    // 10 mm forward and 0.01 rad left per frame; odometry claims 8% more travel.
    const double c = std::cos(truth.theta), s = std::sin(truth.theta);
    truth.x += 10 * c, truth.y += 10 * s, truth.theta = wrap_angle(truth.theta + 0.01);
    const double co = std::cos(odo.theta), so = std::sin(odo.theta);
    odo.x += 10.8 * co, odo.y += 10.8 * so, odo.theta += 0.0108;
    ASSERT_EQ(loc.update(odo, ideal_percepts(f, truth, 2000), &r), LocalizationStatus::Ok);
    const double err = std::hypot(r.pose.x - truth.x, r.pose.y - truth.y);
    // Only while the robot is on the carpet: the circle takes it past the carpet's edge after frame 262
    // (y < -2000), where the filter's off-carpet factor rightly keeps the samples inside (200 mm behind).
    if (((k > 20 && k < 150) || k > 240) && f.on_carpet(truth.x, truth.y)) worst_tracked = std::max(worst_tracked, err);
  }
  EXPECT_LT(worst_tracked, 150);
  EXPECT_LT(std::fabs(wrap_angle(r.pose.theta - truth.theta)), 0.1);
}

TEST(Localizer, StartingAnywhereConverges) {
  const FieldModel f = field_2005();
  Localizer loc;
  ASSERT_EQ(loc.init(), LocalizationStatus::Ok);
  loc.reset_uniform();
  const Pose2 truth{700, 1200, -1.2};
  LocalizationResult r;
  for (int k = 0; k < 60; ++k) ASSERT_EQ(loc.update(Pose2{}, ideal_percepts(f, truth, 2500), &r), LocalizationStatus::Ok);
  EXPECT_LT(std::hypot(r.pose.x - truth.x, r.pose.y - truth.y), 100);
  EXPECT_LT(std::fabs(wrap_angle(r.pose.theta - truth.theta)), 0.08);
}

TEST(Localizer, NoPerceptsOnlyMovesAndSpreads) {
  Localizer loc;
  ASSERT_EQ(loc.init(), LocalizationStatus::Ok);
  loc.reset_to(Pose2{0, 0, 0}, 1, 0.001);
  LocalizationResult r;
  loc.update(Pose2{0, 0, 0}, LocalizationPercepts{}, &r);
  for (int k = 1; k <= 30; ++k) loc.update(Pose2{10.0 * k, 0, 0}, LocalizationPercepts{}, &r);
  EXPECT_NEAR(r.pose.x, 300, 20);
  EXPECT_EQ(r.terms, 0);
  EXPECT_EQ(r.resets, 0);
  EXPECT_GT(r.cov[0][0], 100.0);
}

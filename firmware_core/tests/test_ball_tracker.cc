// Tables 1 and 2 of the CMDash'05 report's world model, the five process-noise states (section 4.4)
// and the hypothesis sources (ball_tracker.h).
#include <gtest/gtest.h>

#include <cmath>

#include "cmdash/ball_tracker.h"
#include "ers7_camera.h"

using cmdash::BallGaussian;
using cmdash::BallReading;
using cmdash::BallSource;
using cmdash::BallTracker;
using cmdash::BallView;
using cmdash::NoiseState;
using cmdash::SeenRobot;

namespace {

// The robot at the field origin facing +x, its camera 250 mm up and tilted 0.3 rad down.
struct Scene {
  cmdash::Camera cam = cmdash_testing::ers7_camera(250.0, 0.3);
  SeenRobot robots[2];
  BallView view() {
    BallView v;
    v.camera = &cam;
    v.robots = robots;
    v.n_robots = 0;
    return v;
  }
};

BallReading reading(double x, double y, double sigma, BallSource s = BallSource::Vision) {
  BallReading r;
  r.z[0] = x;
  r.z[1] = y;
  r.R[0][0] = r.R[1][1] = sigma * sigma;
  r.source = s;
  return r;
}

// Variance added to x over dt by state s's process noise (ball at rest, so friction adds nothing).
double q_added(const cmdash::BallTrackerParams& p, int s, double dt) {
  return p.q_pos[s - 1] * dt + p.q_vel[s - 1] * dt * dt * dt / 3.0;
}

// One filter at rest at (x, y), sigma 50, propagated by dt with the given readings and view;
// returns its noise state and the x variance it gained.
std::pair<NoiseState, double> one_step(Scene& sc, double x, double y, const BallReading* r, int nr, bool possession,
                                       int n_robots, BallSource source = BallSource::Vision) {
  BallTracker tr;
  tr.update(reading(x, y, 50.0, source));
  tr.hyp[0].g.P[2][2] = tr.hyp[0].g.P[3][3] = 0.0;  // a ball known at rest: only the state's noise grows P
  const double before = tr.hyp[0].g.P[0][0];
  BallView v = sc.view();
  v.n_robots = n_robots;
  tr.propagate(0.1, r, nr, possession, v);
  EXPECT_EQ(tr.n, 1);
  return {tr.hyp[0].noise, tr.hyp[0].g.P[0][0] - before};
}

}  // namespace

TEST(BallFilter, RollingFrictionStopsTheBallWhereConstantDecelerationDoes) {
  // v0 = 1000 mm/s, a = 500 mm/s^2: stops after 2 s, 1000 mm on.
  BallGaussian g = cmdash::ball_at(0, 0, 10.0, 10.0);
  g.x[2] = 1000.0;
  for (int i = 0; i < 90; ++i) cmdash::ball_propagate(&g, 1.0 / 30.0, 500.0, 0, 0);
  EXPECT_NEAR(g.x[0], 1000.0, 1e-6);
  EXPECT_EQ(g.x[2], 0.0);
  // Without friction it would have rolled on.
  BallGaussian h = cmdash::ball_at(0, 0, 10.0, 10.0);
  h.x[2] = 1000.0;
  cmdash::ball_propagate(&h, 1.0, 0.0, 0, 0);
  EXPECT_NEAR(h.x[0], 1000.0, 1e-9);
  EXPECT_NEAR(h.x[2], 1000.0, 1e-9);
}

TEST(BallFilter, ABallAtRestKeepsTheVelocityUncertaintyFrictionCannotRemove) {
  // At rest with velocity sigma 300 mm/s: friction takes 500 / 30 = 16.7 mm/s off each possible
  // speed in a step, so most of the spread survives (it may have been set rolling); linearised at the
  // mean (k = 0) it would be wiped. The mean stays at rest.
  BallGaussian g = cmdash::ball_at(0, 0, 10.0, 300.0);
  cmdash::ball_propagate(&g, 1.0 / 30.0, 500.0, 0, 0);
  EXPECT_EQ(g.x[2], 0.0);
  EXPECT_GT(g.P[2][2], 0.9 * 300.0 * 300.0);
  EXPECT_LT(g.P[2][2], 300.0 * 300.0);
  // The position learns of the possible roll.
  EXPECT_GT(g.P[0][0], 100.0 + 0.9 * 300.0 * 300.0 / 900.0);
  // A spread smaller than friction * dt stops within the step.
  BallGaussian s = cmdash::ball_at(0, 0, 10.0, 5.0);
  cmdash::ball_propagate(&s, 1.0 / 30.0, 500.0, 0, 0);
  EXPECT_EQ(s.P[2][2], 0.0);
  // Under a steady velocity noise the friction bounds the spread: sigma ~ q_vel / (sqrt(2) friction).
  BallGaussian r = cmdash::ball_at(0, 0, 10.0, 0.0);
  for (int i = 0; i < 300; ++i) cmdash::ball_propagate(&r, 1.0 / 30.0, 500.0, 0, 2.0e5);
  EXPECT_NEAR(std::sqrt(r.P[2][2]), 2.0e5 / (std::sqrt(2.0) * 500.0), 40.0);
}

TEST(BallFilter, UpdatePullsTowardsTheReadingAndShrinksTheCovariance) {
  BallGaussian g = cmdash::ball_at(0, 0, 100.0, 10.0);
  const double z[2] = {100.0, 0.0}, R[2][2] = {{10000.0, 0}, {0, 10000.0}};
  EXPECT_NEAR(cmdash::ball_mahalanobis2(g, z, R), 100.0 * 100.0 / 20000.0, 1e-12);
  ASSERT_TRUE(cmdash::ball_update(&g, z, R));
  EXPECT_NEAR(g.x[0], 50.0, 1e-9);
  EXPECT_NEAR(g.P[0][0], 5000.0, 1e-6);
}

// ---- Table 1: propagation with the state's process noise, deletion ----

TEST(Table1, NoiseState1VisibleWhenAReadingGates) {
  Scene sc;
  const BallReading r = reading(1000, 0, 40.0);
  auto [state, added] = one_step(sc, 1000, 0, &r, 1, false, 0);
  EXPECT_EQ(state, NoiseState::Visible);
  EXPECT_NEAR(added, q_added(cmdash::BallTrackerParams{}, 1, 0.1), 1e-6);
}

TEST(Table1, NoiseState2PossessionMovesWithTheRobot) {
  Scene sc;
  auto [state, added] = one_step(sc, 110, 0, nullptr, 0, true, 0, BallSource::Possession);
  EXPECT_EQ(state, NoiseState::Possession);
  EXPECT_NEAR(added, q_added(cmdash::BallTrackerParams{}, 2, 0.1), 1e-6);
  // Without the possession belief the same filter is judged by the camera (under the chin: out of view).
  auto [s2, a2] = one_step(sc, 110, 0, nullptr, 0, false, 0, BallSource::Possession);
  EXPECT_EQ(s2, NoiseState::OutOfView);
  EXPECT_NEAR(a2, q_added(cmdash::BallTrackerParams{}, 3, 0.1), 1e-6);
}

TEST(Table1, NoiseState3OutOfViewBehindBelowOrTooFar) {
  Scene sc;
  const cmdash::BallTrackerParams p;
  for (auto xy : {std::pair<double, double>{-1000, 0}, {200, 0}, {1000, 2000}, {30000, 0}}) {
    auto [state, added] = one_step(sc, xy.first, xy.second, nullptr, 0, false, 0);
    EXPECT_EQ(state, NoiseState::OutOfView) << xy.first << "," << xy.second;
    EXPECT_NEAR(added, q_added(p, 3, 0.1), 1e-6);
  }
}

TEST(Table1, NoiseState4OccludedByANearerRobotSeenThere) {
  Scene sc;
  const double pt[3] = {1500.0, 0.0, 42.5};
  double u, v;
  ASSERT_TRUE(sc.cam.project(pt, &u, &v));
  sc.robots[0] = SeenRobot{u - 10, v - 10, u + 10, v + 10, 800.0, true};
  auto [state, added] = one_step(sc, 1500, 0, nullptr, 0, false, 1);
  EXPECT_EQ(state, NoiseState::Occluded);
  EXPECT_NEAR(added, q_added(cmdash::BallTrackerParams{}, 4, 0.1), 1e-6);
  // A robot behind the ball hides nothing; one beside it neither.
  sc.robots[0].distance = 2000.0;
  EXPECT_EQ(one_step(sc, 1500, 0, nullptr, 0, false, 1).first, NoiseState::InViewUnseen);
  sc.robots[0] = SeenRobot{u + 20, v - 10, u + 40, v + 10, 800.0, true};
  EXPECT_EQ(one_step(sc, 1500, 0, nullptr, 0, false, 1).first, NoiseState::InViewUnseen);
}

TEST(Table1, NoiseState5InViewUnseenGrowsFastest) {
  Scene sc;
  const cmdash::BallTrackerParams p;
  auto [state, added] = one_step(sc, 1500, 0, nullptr, 0, false, 0);
  EXPECT_EQ(state, NoiseState::InViewUnseen);
  EXPECT_NEAR(added, q_added(p, 5, 0.1), 1e-6);
  for (int s = 1; s <= 4; ++s) EXPECT_GT(q_added(p, 5, 0.1), 10 * q_added(p, s, 0.1));
  // A reading elsewhere (outside the gate) does not make it visible.
  const BallReading far = reading(1500, 900, 40.0);
  EXPECT_EQ(one_step(sc, 1500, 0, &far, 1, false, 0).first, NoiseState::InViewUnseen);
}

TEST(Table1, DeletesAFilterOnlyOnceItsUncertaintyPassesTheLimit) {
  Scene sc;
  BallTracker tr;
  tr.update(reading(1500, 0, 50.0));
  BallView v = sc.view();
  int steps = 0;
  while (tr.n == 1 && steps < 100) {
    const double sigma_before = cmdash::ball_sigma_max(tr.hyp[0].g);
    EXPECT_LE(sigma_before, tr.params.delete_sigma);
    tr.propagate(tr.t + 1.0 / 30.0, nullptr, 0, false, v);
    ++steps;
  }
  EXPECT_EQ(tr.n, 0);
  // In view and unseen: gone within about half a second.
  EXPECT_LE(steps, 20);
  EXPECT_GE(steps, 5);
  // Out of view the same filter survives far longer.
  BallTracker tr2;
  tr2.update(reading(-1500, 0, 50.0));
  for (int i = 0; i < 60; ++i) tr2.propagate(tr2.t + 1.0 / 30.0, nullptr, 0, false, v);
  EXPECT_EQ(tr2.n, 1);
}

TEST(Table1, PropagationMovesTheMeanWithItsVelocity) {
  Scene sc;
  BallTracker tr;
  tr.update(reading(-1000, 0, 50.0));
  tr.hyp[0].g.x[3] = 600.0;
  tr.propagate(0.5, nullptr, 0, false, sc.view());
  // 0.5 s at 600 mm/s decelerating at 500 mm/s^2: 600 * 0.5 - 0.5 * 500 * 0.25 = 237.5 mm.
  EXPECT_NEAR(tr.hyp[0].g.x[1], 237.5, 1e-6);
  EXPECT_NEAR(tr.hyp[0].g.x[3], 350.0, 1e-6);
}

// ---- Table 2: gating by Mahalanobis distance ----

TEST(Table2, AReadingWithinTheGateUpdatesTheClosestFilter) {
  BallTracker tr;
  tr.update(reading(0, 0, 100.0));
  tr.update(reading(1000, 0, 100.0));
  ASSERT_EQ(tr.n, 2);
  // 180 mm from the first (M = 180 / sqrt(2 * 100^2) = 1.27), also gated? no: 820 mm from the second.
  const int i = tr.update(reading(180, 0, 100.0));
  EXPECT_EQ(i, 0);
  EXPECT_EQ(tr.n, 2);
  EXPECT_GT(tr.hyp[0].g.x[0], 0.0);
  EXPECT_EQ(tr.hyp[1].g.x[0], 1000.0);
  EXPECT_EQ(tr.hyp[0].updates, 2);
}

TEST(Table2, OfTwoGatedFiltersTheCloserInMahalanobisTermsIsUpdated) {
  BallTracker tr;
  tr.update(reading(0, 0, 300.0));   // wide
  tr.update(reading(400, 0, 50.0));  // narrow
  // 250 mm from the wide one (M = 0.59), 150 mm from the narrow one (M = 1.73): the wide one is closer.
  EXPECT_EQ(tr.update(reading(250, 0, 50.0)), 0);
}

TEST(Table2, AReadingAtMExactly3UpdatesJustBeyondStartsANewFilter) {
  const double s = 100.0, edge = 3.0 * std::sqrt(2.0) * s;  // P + R = 2 s^2 per axis
  BallTracker a;
  a.update(reading(0, 0, s));
  EXPECT_EQ(a.update(reading(edge * (1 - 1e-9), 0, s)), 0);
  EXPECT_EQ(a.n, 1);
  BallTracker b;
  b.update(reading(0, 0, s));
  EXPECT_EQ(b.update(reading(edge * (1 + 1e-6), 0, s)), 1);
  EXPECT_EQ(b.n, 2);
}

TEST(Table2, TheUpdatedFilterTakesTheReadingsSourceAndVisionTimesTheSighting) {
  BallTracker tr;
  tr.t = 5.0;
  tr.update(reading(0, 0, 50.0, BallSource::Possession));
  EXPECT_LT(tr.last_seen, 0.0);
  tr.update(reading(10, 0, 50.0));
  EXPECT_EQ(tr.hyp[0].source, BallSource::Vision);
  EXPECT_EQ(tr.last_seen, 5.0);
}

TEST(Table2, AFullBankReplacesItsLeastCertainFilterOnly) {
  BallTracker tr;
  for (int i = 0; i < cmdash::kMaxBallHypotheses; ++i) tr.update(reading(1000.0 * i, 0, 50.0 + i));
  ASSERT_EQ(tr.n, cmdash::kMaxBallHypotheses);
  const int worst_id = tr.hyp[cmdash::kMaxBallHypotheses - 1].id;
  EXPECT_EQ(tr.update(reading(0, 5000, 40.0)), cmdash::kMaxBallHypotheses - 1);
  EXPECT_NE(tr.hyp[cmdash::kMaxBallHypotheses - 1].id, worst_id);
  EXPECT_EQ(tr.n, cmdash::kMaxBallHypotheses);
  // A reading less certain than every filter is dropped.
  EXPECT_EQ(tr.update(reading(0, -5000, 500.0)), -1);
}

// ---- Sources ----

TEST(Sources, AKickReplacesTheKickedBallByKickAndKickFailed) {
  BallTracker tr;
  tr.update(reading(110, 0, 30.0, BallSource::Possession));
  tr.update(reading(2000, 1000, 50.0));  // another, far from the chin: kept
  const double pose[3] = {0, 0, 0};
  const double disp[2] = {1800, 0}, C[2][2] = {{90000, 0}, {0, 40000}};
  tr.kick(pose, disp, C);
  ASSERT_EQ(tr.n, 3);
  EXPECT_EQ(tr.hyp[0].source, BallSource::Vision);
  EXPECT_EQ(tr.hyp[1].source, BallSource::Kick);
  EXPECT_EQ(tr.hyp[2].source, BallSource::KickFailed);
  // The kick hypothesis rolls to the table's displacement and stops there with about its covariance.
  BallGaussian k = tr.hyp[1].g;
  for (int i = 0; i < 150; ++i) cmdash::ball_propagate(&k, 1.0 / 30.0, tr.params.friction, 0, 0);
  EXPECT_NEAR(k.x[0], 110 + 1800, 1.0);
  EXPECT_NEAR(k.x[1], 0, 1e-6);
  EXPECT_NEAR(std::sqrt(k.P[0][0]), 300.0, 30.0);
  EXPECT_NEAR(std::sqrt(k.P[1][1]), 200.0, 20.0);
  // ... and, at rest, it is the more certain of the two.
  EXPECT_LT(cmdash::ball_sigma_geo(k), cmdash::ball_sigma_max(tr.hyp[2].g) * 2.0);
  EXPECT_NEAR(tr.hyp[2].g.x[0], 110.0, 1e-9);
}

TEST(Sources, AKickFromATurnedRobotGoesAlongItsHeading) {
  BallTracker tr;
  const double pose[3] = {500, -200, M_PI / 2};
  const double disp[2] = {1000, 0}, C[2][2] = {{10000, 0}, {0, 10000}};
  tr.kick(pose, disp, C);
  BallGaussian k = tr.hyp[0].g;
  for (int i = 0; i < 150; ++i) cmdash::ball_propagate(&k, 1.0 / 30.0, tr.params.friction, 0, 0);
  EXPECT_NEAR(k.x[0], 500, 1.0);
  EXPECT_NEAR(k.x[1], -200 + 110 + 1000, 1.0);
}

TEST(Sources, TheGameManagerReplacesEveryOwnFilter) {
  BallTracker tr;
  tr.update(reading(0, 0, 50.0));
  tr.update(reading(2000, 0, 50.0));
  tr.game_manager(-1000, 300);
  ASSERT_EQ(tr.n, 1);
  EXPECT_EQ(tr.hyp[0].source, BallSource::GameManager);
  EXPECT_EQ(tr.hyp[0].g.x[0], -1000);
}

TEST(Sources, TeammatesAreKeptApartFromOwnFilters) {
  Scene sc;
  BallTracker tr;
  tr.update(reading(1000, 0, 50.0));
  tr.begin_teammates(0.1);
  const double z[2] = {1010, 0}, C[2][2] = {{2500, 0}, {0, 2500}};
  tr.add_teammate(3, cmdash::Role::Defender, true, z, C, 0.5);
  tr.add_teammate(4, cmdash::Role::Supporter, false, z, C, 0.5);  // no estimate: no slot
  tr.end_teammates(nullptr, 0, sc.view(), 0.1);
  EXPECT_EQ(tr.n, 1);
  EXPECT_EQ(tr.hyp[0].updates, 1);
  ASSERT_EQ(tr.n_mates, 1);
  EXPECT_EQ(tr.mates[0].source, BallSource::Teammate);
  // The report's age inflates its covariance.
  EXPECT_NEAR(tr.mates[0].g.P[0][0], 2500 + tr.params.q_pos[2] * 0.5, 1e-9);
}

TEST(Sources, ATeammateReportTheCameraSeesEmptyIsContradictedUntilItMoves) {
  Scene sc;
  BallTracker tr;
  const double C[2][2] = {{2500, 0}, {0, 2500}};
  const double here[2] = {1500, 0}, there[2] = {-1500, 0};
  for (int i = 0; i < 3; ++i) {
    tr.begin_teammates(0.1);
    tr.add_teammate(2, cmdash::Role::Defender, true, here, C, 0.1);
    tr.end_teammates(nullptr, 0, sc.view(), 0.1);
  }
  EXPECT_NEAR(tr.mates[0].contradicted, 0.3, 1e-9);
  EXPECT_EQ(tr.mates[0].noise, NoiseState::InViewUnseen);
  // Seeing a ball there clears it.
  tr.begin_teammates(0.1);
  tr.add_teammate(2, cmdash::Role::Defender, true, here, C, 0.1);
  const BallReading r = reading(1500, 20, 40.0);
  tr.end_teammates(&r, 1, sc.view(), 0.1);
  EXPECT_EQ(tr.mates[0].contradicted, 0.0);
  // A report elsewhere (out of view) is news: contradiction reset.
  for (int i = 0; i < 2; ++i) {
    tr.begin_teammates(0.1);
    tr.add_teammate(2, cmdash::Role::Defender, true, here, C, 0.1);
    tr.end_teammates(nullptr, 0, sc.view(), 0.1);
  }
  EXPECT_GT(tr.mates[0].contradicted, 0.0);
  tr.begin_teammates(0.1);
  tr.add_teammate(2, cmdash::Role::Defender, true, there, C, 0.1);
  tr.end_teammates(nullptr, 0, sc.view(), 0.1);
  EXPECT_EQ(tr.mates[0].contradicted, 0.0);
  EXPECT_EQ(tr.mates[0].noise, NoiseState::OutOfView);
}

TEST(Sources, ATeammatesNewSightingsAreFilteredRepeatsOnlyAge) {
  Scene sc;
  BallTracker tr;
  const double C[2][2] = {{10000, 0}, {0, 10000}};
  double z[2] = {-1500, 0};
  tr.begin_teammates(0.1);
  tr.add_teammate(2, cmdash::Role::Defender, true, z, C, 0.0);
  tr.end_teammates(nullptr, 0, sc.view(), 0.1);
  const double p0 = tr.mates[0].g.P[0][0];
  // A second sighting 0.1 s later, 60 mm off: averaged in, the slot more certain than one report.
  tr.t = 0.1;
  z[0] = -1440;
  tr.begin_teammates(0.1);
  tr.add_teammate(2, cmdash::Role::Defender, true, z, C, 0.0);
  tr.end_teammates(nullptr, 0, sc.view(), 0.1);
  EXPECT_EQ(tr.mates[0].updates, 2);
  EXPECT_GT(tr.mates[0].g.x[0], -1500);
  EXPECT_LT(tr.mates[0].g.x[0], -1440);
  EXPECT_LT(tr.mates[0].g.P[0][0], p0);
  // The same sighting repeated (its age grown by the step): no update, the slot only ages.
  tr.t = 0.2;
  tr.begin_teammates(0.1);
  tr.add_teammate(2, cmdash::Role::Defender, true, z, C, 0.1);
  tr.end_teammates(nullptr, 0, sc.view(), 0.1);
  EXPECT_EQ(tr.mates[0].updates, 2);
  EXPECT_NEAR(tr.mates[0].age, 0.1, 1e-9);
}

TEST(Sources, AContradictionHealsWhileARobotHidesTheReportedPlace) {
  Scene sc;
  const double pt[3] = {1500.0, 0.0, 42.5};
  double u, v;
  ASSERT_TRUE(sc.cam.project(pt, &u, &v));
  sc.robots[0] = SeenRobot{u - 10, v - 10, u + 10, v + 10, 800.0, true};
  BallTracker tr;
  const double C[2][2] = {{2500, 0}, {0, 2500}}, here[2] = {1500, 0};
  for (int i = 0; i < 4; ++i) {
    tr.begin_teammates(0.1);
    tr.add_teammate(2, cmdash::Role::Defender, true, here, C, 0.1);
    tr.end_teammates(nullptr, 0, sc.view(), 0.1);
  }
  EXPECT_NEAR(tr.mates[0].contradicted, 0.4, 1e-9);
  BallView hidden = sc.view();
  hidden.n_robots = 1;
  tr.begin_teammates(0.1);
  tr.add_teammate(2, cmdash::Role::Defender, true, here, C, 0.1);
  tr.end_teammates(nullptr, 0, hidden, 0.1);
  EXPECT_EQ(tr.mates[0].noise, NoiseState::Occluded);
  EXPECT_NEAR(tr.mates[0].contradicted, 0.3, 1e-9);
}

namespace {

// An own vision filter the camera tracks at (x, y): `updates` readings in the same frame time t.
void track_ball(BallTracker* tr, double x, double y, int updates) {
  for (int i = 0; i < updates; ++i) tr->update(reading(x, y, 30.0));
}

}  // namespace

TEST(Sources, ATeammateReportingTheBallElsewhereThanTheCameraTracksItDisagreesUntilItAgrees) {
  Scene sc;
  BallTracker tr;
  const double C[2][2] = {{2500, 0}, {0, 2500}}, wrong[2] = {-1500, 900}, right[2] = {1500, 10};
  const BallReading r = reading(1500, 0, 30.0);
  // The camera tracks the ball at (1500, 0) (3 updates: a tracked ball); the teammate says (-1500, 900).
  track_ball(&tr, 1500, 0, 3);
  for (int i = 0; i < 4; ++i) {
    tr.t += 0.1;
    tr.begin_teammates(0.1);
    tr.add_teammate(2, cmdash::Role::Supporter, true, wrong, C, 0.1);
    tr.update(r);  // still tracked this frame
    tr.end_teammates(&r, 1, sc.view(), 0.1);
  }
  EXPECT_NEAR(tr.mates[0].disagreed, 0.4, 1e-9);
  EXPECT_FALSE(cmdash::teammate_usable(tr.mates[0], 3.0, 0.3));
  // Its report moving elsewhere keeps the disagreement (it is about the teammate, not a place) ...
  const double moved[2] = {-500, -900};
  tr.t += 0.1;
  tr.begin_teammates(0.1);
  tr.add_teammate(2, cmdash::Role::Supporter, true, moved, C, 0.1);
  tr.end_teammates(nullptr, 0, sc.view(), 0.1);  // the camera tracks nothing this frame: no change
  EXPECT_NEAR(tr.mates[0].disagreed, 0.4, 1e-9);
  // ... and its report where the camera tracks the ball clears it.
  tr.t += 0.1;
  tr.begin_teammates(0.1);
  tr.add_teammate(2, cmdash::Role::Supporter, true, right, C, 0.1);
  tr.update(r);
  tr.end_teammates(&r, 1, sc.view(), 0.1);
  EXPECT_EQ(tr.mates[0].disagreed, 0.0);
  EXPECT_TRUE(cmdash::teammate_usable(tr.mates[0], 3.0, 0.3));
}

TEST(Sources, AnOldTeammateSightingIsNotComparedWithTheCamerasTrack) {
  // Brought back 2 s, the own filter's velocity spread would let any report agree (or a late report of
  // a ball that moved since disagree): neither the disagreement nor its clearing counts it.
  Scene sc;
  BallTracker tr;
  const double C[2][2] = {{2500, 0}, {0, 2500}}, wrong[2] = {-1500, 900}, right[2] = {1500, 10};
  const BallReading r = reading(1500, 0, 30.0);
  track_ball(&tr, 1500, 0, 3);
  const double old_age = tr.params.compare_max_age + 1.0;
  tr.t += 0.1;
  tr.begin_teammates(0.1);
  tr.add_teammate(2, cmdash::Role::Supporter, true, wrong, C, old_age);
  tr.update(r);
  tr.end_teammates(&r, 1, sc.view(), 0.1);
  EXPECT_EQ(tr.mates[0].disagreed, 0.0);
  // A fresh one far off disagrees ...
  tr.t += 0.1;
  tr.begin_teammates(0.1);
  tr.add_teammate(2, cmdash::Role::Supporter, true, wrong, C, 0.1);
  tr.update(r);
  tr.end_teammates(&r, 1, sc.view(), 0.1);
  EXPECT_NEAR(tr.mates[0].disagreed, 0.1, 1e-9);
  // ... and an old one at the ball's place does not clear it.
  tr.t += 0.1;
  tr.begin_teammates(0.1);
  tr.add_teammate(2, cmdash::Role::Supporter, true, right, C, old_age);
  tr.update(r);
  tr.end_teammates(nullptr, 0, sc.view(), 0.1);
  EXPECT_NEAR(tr.mates[0].disagreed, 0.1, 1e-9);
}

TEST(Sources, OneFalseBallReadingDoesNotMakeATeammateDisagree) {
  Scene sc;
  BallTracker tr;
  const double C[2][2] = {{2500, 0}, {0, 2500}}, z[2] = {-1500, 900};
  const BallReading r = reading(1500, 0, 30.0);
  tr.update(r);  // a single reading: not a tracked ball
  tr.begin_teammates(0.1);
  tr.add_teammate(2, cmdash::Role::Supporter, true, z, C, 0.1);
  tr.end_teammates(&r, 1, sc.view(), 0.1);
  EXPECT_EQ(tr.mates[0].disagreed, 0.0);
}

TEST(Sources, ALaterTeammateSightingElsewhereExpiresAFailedKick) {
  Scene sc;
  BallTracker tr;
  const double pose[3] = {0, 0, 0}, disp[2] = {1800, 0}, Cd[2][2] = {{90000, 0}, {0, 40000}};
  tr.kick(pose, disp, Cd);
  ASSERT_EQ(tr.n, 2);
  const double C[2][2] = {{2500, 0}, {0, 2500}}, far[2] = {-1500, 1300}, chin[2] = {120, 0};
  // A sighting older than the kick says nothing about where the kick went.
  tr.t = 0.5;
  tr.begin_teammates(0.5);
  tr.add_teammate(1, cmdash::Role::Defender, true, far, C, 0.6);
  tr.end_teammates(nullptr, 0, sc.view(), 0.5);
  EXPECT_EQ(tr.overrule(3.0, 0.3), 0);
  EXPECT_EQ(tr.n, 2);
  // A second on (the camera elsewhere: out of view), the kick has rolled on; a sighting at the chin
  // agrees with kick_failed: the kick goes.
  BallView away;
  tr.propagate(1.5, nullptr, 0, false, away);
  ASSERT_EQ(tr.n, 2);
  tr.begin_teammates(1.0);
  tr.add_teammate(1, cmdash::Role::Defender, true, chin, C, 0.1);
  tr.end_teammates(nullptr, 0, away, 1.0);
  EXPECT_EQ(tr.overrule(3.0, 0.3), 1);
  ASSERT_EQ(tr.n, 1);
  EXPECT_EQ(tr.hyp[0].source, BallSource::KickFailed);
  // A later sighting far from the chin: the failed kick expires too.
  tr.propagate(2.0, nullptr, 0, false, away);
  tr.begin_teammates(0.5);
  tr.add_teammate(1, cmdash::Role::Defender, true, far, C, 0.1);
  tr.end_teammates(nullptr, 0, away, 0.5);
  EXPECT_EQ(tr.overrule(3.0, 0.3), 1);
  EXPECT_EQ(tr.n, 0);
}

TEST(Sources, AnUnusableTeammateOverrulesNothingAndPossessionIsNeverOverruled) {
  Scene sc;
  BallTracker tr;
  tr.update(reading(110, 0, 30.0, BallSource::Possession));
  track_ball(&tr, 1000, 0, 1);
  tr.hyp[1].t_updated = -1.0;
  const double C[2][2] = {{2500, 0}, {0, 2500}}, far[2] = {-1500, 1300};
  tr.t = 0.5;
  tr.begin_teammates(0.5);
  tr.add_teammate(1, cmdash::Role::Defender, true, far, C, 0.1);
  tr.end_teammates(nullptr, 0, sc.view(), 0.5);
  tr.mates[0].disagreed = 1.0;  // the camera caught it reporting the ball elsewhere
  EXPECT_EQ(tr.overrule(3.0, 0.3), 0);
  tr.mates[0].disagreed = 0.0;
  EXPECT_EQ(tr.overrule(3.0, 0.3), 1);  // usable: the stale vision filter goes, the possession one stays
  ASSERT_EQ(tr.n, 1);
  EXPECT_EQ(tr.hyp[0].source, BallSource::Possession);
}

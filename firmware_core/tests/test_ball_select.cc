// Every branch of the CMDash'05 report's Table 4 (ball_select.h), in its order.
#include <gtest/gtest.h>

#include "cmdash/ball_select.h"

using cmdash::BallReading;
using cmdash::BallSource;
using cmdash::BallTracker;
using cmdash::NoiseState;
using cmdash::Role;
using cmdash::SelectBranch;
using cmdash::SelectParams;

namespace {

BallReading reading(double x, double y, double sigma, BallSource s = BallSource::Vision) {
  BallReading r;
  r.z[0] = x;
  r.z[1] = y;
  r.R[0][0] = r.R[1][1] = sigma * sigma;
  r.source = s;
  return r;
}

void mate(BallTracker& tr, int player, Role role, double x, double sigma, double age = 0.2) {
  const double z[2] = {x, 0}, C[2][2] = {{sigma * sigma, 0}, {0, sigma * sigma}};
  tr.add_teammate(player, role, true, z, C, age);
}

SelectBranch branch(const BallTracker& tr, Role role = Role::Attacker) {
  return cmdash::select_ball(tr, role, SelectParams{}).branch;
}

}  // namespace

TEST(Table4, NothingToActOn) {
  BallTracker tr;
  const auto s = cmdash::select_ball(tr, Role::Attacker, SelectParams{});
  EXPECT_EQ(s.branch, SelectBranch::None);
  EXPECT_EQ(cmdash::selected(tr, s), nullptr);
}

TEST(Table4, PossessionComesFirst) {
  BallTracker tr;
  tr.t = 10;
  for (int i = 0; i < 3; ++i) tr.update(reading(500, 0, 30.0));  // a ball tracked just now
  tr.update(reading(110, 0, 30.0, BallSource::Possession));
  EXPECT_EQ(branch(tr), SelectBranch::Possession);
  // A possession filter the robot no longer believes in (noise state not 2) is not chosen this way.
  tr.hyp[1].noise = NoiseState::OutOfView;
  EXPECT_EQ(branch(tr), SelectBranch::SeenRecently);
}

TEST(Table4, SeenRecentlyPicksTheMostCertainRecentVisionFilter) {
  BallTracker tr;
  tr.t = 10;
  tr.update(reading(2500, 0, 20.0));  // a false ball seen once: not yet a ball seen ...
  EXPECT_EQ(branch(tr), SelectBranch::OwnRecent);
  for (int i = 0; i < 3; ++i) tr.update(reading(500, 0, 30.0));  // ... a tracked one is
  const auto s = cmdash::select_ball(tr, Role::Attacker, SelectParams{});
  EXPECT_EQ(s.branch, SelectBranch::SeenRecently);
  EXPECT_EQ(s.index, 1);
  // Seen more than seen_recent ago: not this branch.
  tr.t = 10 + SelectParams{}.seen_recent + 0.01;
  EXPECT_EQ(branch(tr), SelectBranch::OwnRecent);
}

TEST(Table4, KickThenKickFailedThenTeammate) {
  BallTracker tr;
  tr.t = 10;
  mate(tr, 1, Role::Defender, 0, 50.0);
  const double pose[3] = {0, 0, 0}, d[2] = {1800, 0}, C[2][2] = {{90000, 0}, {0, 40000}};
  tr.kick(pose, d, C);
  tr.t = 11;
  EXPECT_EQ(branch(tr), SelectBranch::Kick);
  tr.n = 1;
  tr.hyp[0] = tr.hyp[1];  // the kick hypothesis deleted
  ASSERT_EQ(tr.hyp[0].source, BallSource::KickFailed);
  EXPECT_EQ(branch(tr), SelectBranch::KickFailed);
  tr.n = 0;
  EXPECT_EQ(branch(tr), SelectBranch::Teammate);
}

TEST(Table4, AVisionSightingBeatsAKickHypothesis) {
  BallTracker tr;
  tr.t = 10;
  const double pose[3] = {0, 0, 0}, d[2] = {1800, 0}, C[2][2] = {{90000, 0}, {0, 40000}};
  tr.kick(pose, d, C);
  tr.update(reading(-2000, 0, 40.0));
  EXPECT_EQ(branch(tr), SelectBranch::Kick);  // one reading (perhaps a false ball) does not
  tr.update(reading(-2000, 0, 40.0));
  tr.update(reading(-2000, 0, 40.0));
  EXPECT_EQ(branch(tr), SelectBranch::SeenRecently);
}

TEST(Table4, GameManagerPlacementWhileNotSeen) {
  BallTracker tr;
  tr.t = 10;
  mate(tr, 1, Role::Defender, 0, 50.0);
  tr.game_manager(0, 0);
  EXPECT_EQ(branch(tr), SelectBranch::GameManager);
}

TEST(Table4, OwnRecentWithinOwnTrustElseTeammateElseOwnStale) {
  const SelectParams p;
  BallTracker tr;
  tr.t = 10;
  tr.update(reading(500, 0, 30.0));
  tr.begin_teammates(0.1);
  mate(tr, 1, Role::Defender, 1500, 20.0);
  tr.t = 10 + p.own_trust - 0.01;  // not seen recently, but within own_trust: the own filter
  EXPECT_EQ(branch(tr), SelectBranch::OwnRecent);
  tr.t = 10 + p.own_trust + 0.01;  // longer: a teammate's fresh report
  EXPECT_EQ(branch(tr), SelectBranch::Teammate);
  tr.n_mates = 0;                  // no teammate: the own filter after all
  EXPECT_EQ(branch(tr), SelectBranch::OwnStale);
}

TEST(Table4, TeammateRankedByTheRobotsRole) {
  BallTracker tr;
  tr.t = 10;
  mate(tr, 1, Role::Attacker, 1000, 20.0);   // most certain
  mate(tr, 2, Role::Defender, -1000, 200.0);
  mate(tr, 3, Role::Supporter, 0, 100.0);
  auto pick = [&](Role own) {
    const auto s = cmdash::select_ball(tr, own, SelectParams{});
    EXPECT_EQ(s.branch, SelectBranch::Teammate);
    return tr.mates[s.index].player;
  };
  EXPECT_EQ(pick(Role::Goalie), 2);     // a goalie prefers its defender, even a less certain one
  EXPECT_EQ(pick(Role::Attacker), 3);   // an attacker its supporter
  EXPECT_EQ(pick(Role::Supporter), 1);
  EXPECT_EQ(pick(Role::Unknown), 1);    // no preference: the most certain
}

TEST(Table4, StaleOrContradictedTeammatesAreSkipped) {
  const SelectParams p;
  BallTracker tr;
  tr.t = 10;
  mate(tr, 2, Role::Defender, -1000, 20.0, p.teammate_max_age + 0.1);  // too old
  mate(tr, 3, Role::Supporter, 0, 20.0);
  mate(tr, 4, Role::Attacker, 500, 500.0);
  tr.mates[1].contradicted = p.contradicted_max + 0.01;  // our camera saw nothing there
  const auto s = cmdash::select_ball(tr, Role::Goalie, p);
  EXPECT_EQ(s.branch, SelectBranch::Teammate);
  EXPECT_EQ(tr.mates[s.index].player, 4);
  // Only the too old and the contradicted left: nothing else, so the doubted (contradicted) report.
  tr.n_mates = 2;
  const auto d = cmdash::select_ball(tr, Role::Goalie, p);
  EXPECT_EQ(d.branch, SelectBranch::TeammateDoubted);
  EXPECT_EQ(tr.mates[d.index].player, 3);
  tr.mates[1].age = p.teammate_max_age + 0.1;  // too old even to doubt: only what was last known
  const auto l = cmdash::select_ball(tr, Role::Goalie, p);
  EXPECT_EQ(l.branch, SelectBranch::LastKnown);
  EXPECT_EQ(tr.mates[l.index].player, 3);  // the later of the two old sightings
}

TEST(Table4, WithNothingLeftTheRobotActsOnWhatItLastKnew) {
  const SelectParams p;
  BallTracker tr;
  tr.t = 10;
  for (int i = 0; i < 3; ++i) tr.update(reading(1500, 300, 30.0));
  // The camera looks away: state 3 grows the filter until Table 1 deletes it.
  cmdash::BallView away;  // no camera: out of view
  int steps = 0;
  while (tr.n > 0 && steps < 3000) tr.propagate(tr.t + 1.0 / 30.0, nullptr, 0, false, away), ++steps;
  ASSERT_EQ(tr.n, 0);
  ASSERT_TRUE(tr.has_last_known);
  const auto s = cmdash::select_ball(tr, Role::Attacker, p);
  EXPECT_EQ(s.branch, SelectBranch::LastKnown);
  const cmdash::BallHypothesis* h = cmdash::selected(tr, s);
  ASSERT_NE(h, nullptr);
  EXPECT_NEAR(h->g.x[0], 1500.0, 1.0);
  EXPECT_NEAR(h->g.x[1], 300.0, 1.0);
  // It keeps ageing: its uncertainty grows past the deletion limit, and it stays the answer.
  const double sigma = cmdash::ball_sigma_max(h->g);
  EXPECT_GT(sigma, tr.params.delete_sigma);
  for (int i = 0; i < 30; ++i) tr.propagate(tr.t + 1.0 / 30.0, nullptr, 0, false, away);
  EXPECT_GT(cmdash::ball_sigma_max(tr.last_known.g), sigma);
  EXPECT_EQ(branch(tr), SelectBranch::LastKnown);
  // A teammate's later sighting, however old, is newer knowledge ...
  tr.begin_teammates(0.1);
  mate(tr, 3, Role::Supporter, -800, 50.0, p.teammate_max_age + 1.0);
  const auto m = cmdash::select_ball(tr, Role::Attacker, p);
  EXPECT_EQ(m.branch, SelectBranch::LastKnown);
  EXPECT_TRUE(m.teammate);
  // ... any own hypothesis comes first, and the game manager's placement voids what was known.
  tr.begin_teammates(0.1);
  tr.update(reading(0, 0, 30.0));
  EXPECT_EQ(branch(tr), SelectBranch::OwnRecent);
  tr.game_manager(0, 0);
  EXPECT_FALSE(tr.has_last_known);
}

TEST(Table4, OfTwoDisagreeingTeammatesTheOneTheRobotsLastSightAgreesWithComesFirst) {
  const SelectParams p;
  BallTracker tr;
  tr.t = 10;
  for (int i = 0; i < 3; ++i) tr.update(reading(0, 0, 30.0));  // the robot saw the ball at (0, 0)
  tr.t = 10 + p.own_trust + 1.0;                              // long ago: past own_recent
  tr.begin_teammates(0.1);
  mate(tr, 2, Role::Defender, 100, 60.0);    // agrees with the robot's last sight
  mate(tr, 3, Role::Supporter, 1200, 40.0);  // an attacker's first choice, and claiming the smaller sigma
  auto s = cmdash::select_ball(tr, Role::Attacker, p);
  EXPECT_EQ(s.branch, SelectBranch::Teammate);
  EXPECT_EQ(tr.mates[s.index].player, 2);
  // When they agree with each other there is no conflict: the role ranking decides.
  tr.begin_teammates(0.1);
  mate(tr, 2, Role::Defender, 100, 60.0);
  mate(tr, 3, Role::Supporter, 150, 40.0);
  s = cmdash::select_ball(tr, Role::Attacker, p);
  EXPECT_EQ(tr.mates[s.index].player, 3);
  // Without any own sight nothing tells two disagreeing teammates apart: the role ranking decides.
  BallTracker blind;
  blind.t = 10;
  mate(blind, 2, Role::Defender, 100, 60.0);
  mate(blind, 3, Role::Supporter, 1200, 40.0);
  s = cmdash::select_ball(blind, Role::Attacker, p);
  EXPECT_EQ(blind.mates[s.index].player, 3);
}

TEST(Table4, ATeammateTheCameraCaughtReportingTheBallElsewhereIsSkipped) {
  const SelectParams p;
  BallTracker tr;
  tr.t = 10;
  mate(tr, 2, Role::Defender, -1000, 200.0);
  mate(tr, 3, Role::Supporter, 0, 20.0);
  EXPECT_EQ(tr.mates[cmdash::select_ball(tr, Role::Attacker, p).index].player, 3);
  tr.mates[1].disagreed = p.contradicted_max + 0.01;
  const auto s = cmdash::select_ball(tr, Role::Attacker, p);
  EXPECT_EQ(s.branch, SelectBranch::Teammate);
  EXPECT_EQ(tr.mates[s.index].player, 2);
}

TEST(Table4, AnOwnFilterLeftBeatsADoubtedTeammate) {
  const SelectParams p;
  BallTracker tr;
  tr.t = 10;
  tr.update(reading(500, 0, 30.0));
  mate(tr, 3, Role::Supporter, 0, 20.0);
  tr.mates[0].contradicted = 1.0;
  tr.t = 10 + p.own_trust + 0.01;
  EXPECT_EQ(branch(tr), SelectBranch::OwnStale);
  tr.n = 0;
  EXPECT_EQ(branch(tr), SelectBranch::TeammateDoubted);
}

TEST(Table4, OwnRecentHandsOverToATeammateSeeingTheSameBallMoreCertainly) {
  BallTracker tr;
  tr.t = 10;
  tr.update(reading(500, 0, 150.0));
  tr.t = 12;  // not seen for 2 s: own_recent
  tr.begin_teammates(0.1);
  mate(tr, 1, Role::Defender, 3000, 20.0);   // elsewhere: not the same ball
  EXPECT_EQ(branch(tr), SelectBranch::OwnRecent);
  mate(tr, 2, Role::Defender, 560, 20.0);    // the same ball, seen better
  const auto s = cmdash::select_ball(tr, Role::Attacker, SelectParams{});
  EXPECT_EQ(s.branch, SelectBranch::Teammate);
  EXPECT_EQ(tr.mates[s.index].player, 2);
  tr.mates[1].contradicted = 1.0;            // ... unless our camera contradicts it
  EXPECT_EQ(branch(tr), SelectBranch::OwnRecent);
}

TEST(Table4, SeenRecentlyPicksTheTrackedBallSeenLast) {
  BallTracker tr;
  tr.t = 10;
  for (int i = 0; i < 6; ++i) tr.update(reading(500, 0, 30.0));   // tracked, very certain
  tr.t = 10.3;                                                     // kicked: its readings left the gate
  for (int i = 0; i < 3; ++i) tr.update(reading(1500, 0, 80.0));
  ASSERT_EQ(tr.n, 2);
  const auto s = cmdash::select_ball(tr, Role::Attacker, SelectParams{});
  EXPECT_EQ(s.branch, SelectBranch::SeenRecently);
  EXPECT_EQ(s.index, 1);  // the one seen last, though less certain
}

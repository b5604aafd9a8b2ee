// One world-model step (CMDash'05 report, section 4; docs/worldmodel.md): a frame's percepts, the
// robot's actions and its teammates' messages in, the ball hypotheses, the chosen one (Table 4) and
// the opponent store out. Runs the single-filter baseline beside it on the same readings (each
// teammate sighting once, as its raw report).
//
//   readings   vision ball (robot frame -> field frame with the pose; a covariance growing with
//              distance, plus the pose's), the possession reading (the chin)
//   Table 1    BallTracker::propagate with the noise states from the camera pose and the robots seen
//   events     a kick (the kick table's row), the game manager's ball put back
//   Table 2    BallTracker::update for each reading
//   teammates  their slots (kept apart), contradiction and disagreement by the own camera
//   overrule   own hypotheses a usable teammate has since seen the ball away from are deleted
//   Table 4    select_ball
//   opponents  seen opponents (own, teammates') into the store, expired at 4 s
#pragma once

#include "cmdash/ball_baseline.h"
#include "cmdash/ball_select.h"
#include "cmdash/ball_tracker.h"
#include "cmdash/camera.h"
#include "cmdash/kick_table.h"
#include "cmdash/opponents.h"

namespace cmdash {

constexpr int kMaxSeenRobots = 8;
constexpr int kMaxTeammateOpponents = 16;
constexpr int kMaxReadings = 2 + kMaxTeammates;

struct TeammateMessage {
  int player = 0;
  Role role = Role::Unknown;
  bool has_ball = false;
  double ball[2] = {0, 0};                  // field frame, mm
  double cov[2][2] = {{0, 0}, {0, 0}};      // mm^2
  double age = 0;                            // s since the teammate saw the ball, latency included
};

struct WorldInput {
  double t = 0;                               // s
  double pose[3] = {0, 0, 0};                 // the robot's own estimate, field frame
  bool has_pose_cov = false;
  double pose_cov[3][3] = {{0, 0, 0}, {0, 0, 0}, {0, 0, 0}};
  Camera camera;                              // intrinsics and T_robot_camera of this frame
  bool has_ball = false;
  double ball[2] = {0, 0};                    // the ball percept's ground point, robot frame, mm
  SeenRobot robots[kMaxSeenRobots];
  double robot_points[kMaxSeenRobots][2] = {};  // robot frame ground points of the robots seen
  int n_robots = 0;
  bool possession = false;
  int kick = -1;                              // row of the kick table of a kick started now, else -1
  bool replaced = false;
  double replaced_at[2] = {0, 0};             // field frame
  TeammateMessage mates[kMaxTeammates];
  int n_mates = 0;
  double mate_opponents[kMaxTeammateOpponents][3] = {};  // x, y (field), age (s)
  int mate_opponent_from[kMaxTeammateOpponents] = {};
  int n_mate_opponents = 0;
};

struct WorldParams {
  BallTrackerParams tracker;
  SelectParams select;
  OpponentParams opponents;
  BallViewParams view;
  SingleFilterParams baseline;
  Role role = Role::Attacker;
  // The ball percept's sigma along the viewing ray and across it: sigma = a + b * distance (mm): the
  // distance comes from the ball's size or its ground point, both worse with range.
  double radial_sigma0 = 30.0, radial_sigma_per_mm = 0.10;
  double tangential_sigma0 = 15.0, tangential_sigma_per_mm = 0.03;
  double chin_sigma = 30.0;   // mm, the possession reading
};

class WorldModel {
 public:
  WorldParams params;
  KickTable kicks;
  BallTracker tracker;
  OpponentStore opponents;
  SingleBallFilter baseline;
  Selection selection;
  BallReading readings[kMaxReadings];
  int n_readings = 0;
  bool started = false;

  void reset();
  // Copies the parameters into the stages (call after changing params).
  void configure();
  // One frame. Returns false (nothing changed) when t goes backwards.
  bool step(const WorldInput& in);

 private:
  // The baseline is fed each teammate sighting once: the time (s) of the last one per player.
  int seen_player_[kMaxTeammates] = {};
  double seen_t_[kMaxTeammates] = {};
  int n_seen_ = 0;
  // Whether the message's sighting (seen at t_seen) is new for the baseline; records it.
  bool new_sighting(int player, double t_seen);
};

// The vision reading of a ball at robot-frame (rx, ry): field position and covariance (mm^2).
BallReading vision_reading(const WorldParams& p, const double pose[3], const double* pose_cov3x3, double rx, double ry);

}  // namespace cmdash

// The multi-hypothesis ball tracker of the CMDash'05 report, section 4 (docs/worldmodel.md):
// a fixed bank of ball Kalman filters (ball_filter.h), each tagged by the source that made it.
//
//   Table 1, propagate():  every filter is propagated with the process noise of its state
//                          (ball_view.h: visible, possession, out of view, occluded, in view unseen),
//                          and a filter whose worst-axis sigma grew past `delete_sigma` is deleted.
//   Table 2, update():     a reading is gated by Mahalanobis distance against the own filters; the
//                          closest at M <= gate is updated (and takes the reading's source), else the
//                          reading starts a new filter.
//   Sources:               vision, possession (the ball moves with the robot), kick and kick_failed
//                          (after a kick: where the kick table puts the ball, and near the head),
//                          game_manager (a ball put back in play), teammate (kept apart in their own
//                          slots, one per teammate, never gated with the robot's own filters).
//
// Field frame, mm, mm/s, s. Fixed capacities, nothing allocates, no exceptions.
#pragma once

#include "cmdash/ball_filter.h"
#include "cmdash/ball_view.h"

namespace cmdash {

enum class BallSource : int { Vision = 0, Possession, Kick, KickFailed, GameManager, Teammate };
constexpr int kBallSourceCount = 6;
const char* ball_source_name(BallSource s);

// A robot's role in the team (the teammate ranking of Table 4 depends on it).
enum class Role : int { Goalie = 0, Defender, Supporter, Attacker, Unknown };
constexpr int kRoleCount = 5;
const char* role_name(Role r);

constexpr int kMaxBallHypotheses = 16;
constexpr int kMaxTeammates = 4;

struct BallTrackerParams {
  double friction = 500.0;      // mm/s^2, rolling deceleration of the ball on the carpet
  double gate = 3.0;            // Table 2: update the closest filter at Mahalanobis distance <= gate
  double delete_sigma = 1000.0; // Table 1: delete a filter whose worst-axis sigma exceeds this (mm)
  // Process noise per state (index = NoiseState - 1): position random walk (mm^2/s) and velocity
  // white-noise acceleration (mm^2/s^3). State 5 (in view, not seen) grows a filter to delete_sigma
  // within about half a second: the camera looked and the ball was not there.
  double q_pos[5] = {2.0e3, 1.0e3, 3.0e4, 4.0e4, 2.0e6};
  double q_vel[5] = {2.0e5, 1.0e4, 2.0e4, 2.0e4, 2.0e5};
  double new_vel_sigma = 300.0;   // mm/s, velocity sigma of a filter started from a reading
  double chin_x = 110.0;          // mm, robot-frame x of the ball under the chin (y = 0)
  double kick_failed_sigma = 150.0;  // mm, the kick-failed hypothesis near the head
  double kick_clear_radius = 400.0;  // mm, own filters this near the chin at a kick were the kicked ball
  double replace_sigma = 150.0;      // mm, where the game manager puts the ball back
  double contradict_reset_gate = 3.0;  // a teammate report this far (Mahalanobis) from its slot restarts the slot
  double contradict_reset_mm = 500.0;  // ... and one this far (mm) from it clears the slot's contradiction
  int tracked_updates = 3;  // an own vision filter updated this often is a tracked ball (not one false ball)
  // A teammate's sighting is compared with the robot's own track (disagreed, and its clearing) only
  // when at most this old (s): brought back further, the own filter's velocity spread (~280 mm/s while
  // visible) would let any report agree.
  double compare_max_age = 1.0;
};

struct BallHypothesis {
  int id = 0;
  BallSource source = BallSource::Vision;
  BallGaussian g;
  NoiseState noise = NoiseState::OutOfView;
  double t_created = 0;   // s
  double t_updated = 0;   // s, last reading (or the creation)
  int updates = 0;
  // Teammate slots only: who reported it, their role, the report's age (s), and how long (s) the
  // robot's own camera has looked at the reported place and seen nothing there.
  int player = 0;
  Role role = Role::Unknown;
  double age = 0;
  double contradicted = 0;
  // How long (s) the robot's own camera has tracked the ball elsewhere than this teammate reports it
  // (one ball: the teammate's localization is off). It is about the teammate, not a place: a report
  // that moves keeps it; only the robot's own camera seeing the ball where the teammate says clears it.
  double disagreed = 0;
};

// A position reading (field frame) with its covariance; the source is Vision or Possession.
struct BallReading {
  double z[2] = {0, 0};
  double R[2][2] = {{0, 0}, {0, 0}};
  BallSource source = BallSource::Vision;
};

// What the camera saw this frame, for the noise states: the camera (T_robot_camera), the robot's pose
// (field frame) to bring a hypothesis into the robot frame, and the robots seen.
struct BallView {
  const Camera* camera = nullptr;
  double pose[3] = {0, 0, 0};
  const SeenRobot* robots = nullptr;
  int n_robots = 0;
  BallViewParams params;
};

class BallTracker {
 public:
  BallTrackerParams params;
  BallHypothesis hyp[kMaxBallHypotheses];
  int n = 0;
  BallHypothesis mates[kMaxTeammates];
  int n_mates = 0;
  double last_seen = -1e300;   // s, last vision update of an own filter
  // What the robot last knew (Table 1 deleted it as past use): the most recently confirmed own filter
  // that Table 1 deleted, propagated since with the noise of its state. Not in the bank (never gated,
  // never updated); Table 4 falls back to it only when nothing else is left.
  BallHypothesis last_known;
  bool has_last_known = false;
  double t = 0;                // s, time of the last propagate()
  int next_id = 1;

  void reset();

  // Table 1 to time t_now (s): readings are this frame's (their gating decides Visible), possession
  // the robot's belief. Returns the number of filters deleted.
  int propagate(double t_now, const BallReading* readings, int n_readings, bool possession, const BallView& view);
  // Brings `last_known` to the tracker's time (called by propagate()).
  void age_last_known(double dt, const BallView& view);
  // Table 2 for one reading: returns the index of the filter updated or created (-1 when the bank is
  // full of more certain filters than the new one).
  int update(const BallReading& r);

  // A kick started now: the kicked ball's filters (near the chin) are replaced by two: `Kick`, rolling
  // from the chin to the kick table's mean displacement `disp` (robot frame, mm) with its covariance,
  // and `KickFailed` at the chin with kick_failed_sigma (the larger uncertainty).
  void kick(const double pose[3], const double disp[2], const double disp_cov[2][2]);
  // The game manager put the ball back at (x, y): there is one ball, so every own filter is replaced.
  void game_manager(double x, double y);
  // This frame's teammate reports (dt: s since the last frame). Each teammate's slot is a filter fed
  // by its reports: a new sighting (age says when) updates it, a repeated one only ages it, a report
  // outside the gate restarts it; a slot keeps its contradiction time while the teammate reports the
  // same place. `has_ball` false (or no message): the slot goes.
  void begin_teammates(double dt);
  void add_teammate(int player, Role role, bool has_ball, const double z[2], const double C[2][2], double age);
  void end_teammates(const BallReading* readings, int n_readings, const BallView& view, double dt);
  // One ball, the newest evidence: an own hypothesis (any source but possession, which the robot
  // feels under its chin) last confirmed before a usable teammate's sighting, that does not gate with
  // that sighting (M > gate, the hypothesis brought back to when the teammate saw the ball), describes
  // where the ball was: it is deleted. This is how a failed kick's hypothesis (and a kick's) expires
  // when a teammate has seen the ball elsewhere since. Returns the number deleted.
  int overrule(double teammate_max_age, double contradicted_max);

 private:
  BallHypothesis prev_mates_[kMaxTeammates];
  int n_prev_mates_ = 0;
  double mate_dt_ = 0;
  int add(BallSource s, const BallGaussian& g);
  // +1 when an own filter the camera tracks this frame agrees with the teammate's report (M <= gate),
  // -1 when such filters exist and none agrees, 0 when the camera tracks no ball this frame.
  int check_against_own(const BallHypothesis* mate) const;
  void remove(int i);
  NoiseState classify(const BallGaussian& g, const BallView& view) const;
};

// A teammate slot is usable when its report is at most max_age s old and the robot's own camera has
// contradicted it neither by seeing its place empty nor by tracking the ball elsewhere for longer than
// contradicted_max s.
bool teammate_usable(const BallHypothesis& mate, double max_age, double contradicted_max);

// Squared Mahalanobis distance of a teammate slot's report from an own hypothesis brought back to
// when the teammate saw the ball (mate.age s ago): x - v age, covariance J P J^T + the report's.
double mate_gate2(const BallHypothesis& own, const BallHypothesis& mate);

// The ball's field position (x, y) in the robot frame of `pose` (field frame [x, y, theta]).
void field_to_robot(const double pose[3], double fx, double fy, double* rx, double* ry);
void robot_to_field(const double pose[3], double rx, double ry, double* fx, double* fy);

}  // namespace cmdash

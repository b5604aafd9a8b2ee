#include "cmdash/world_model.h"

#include <cmath>

namespace cmdash {

BallReading vision_reading(const WorldParams& p, const double pose[3], const double* pc, double rx, double ry) {
  BallReading r;
  r.source = BallSource::Vision;
  robot_to_field(pose, rx, ry, &r.z[0], &r.z[1]);
  const double d = std::hypot(rx, ry);
  const double sr = p.radial_sigma0 + p.radial_sigma_per_mm * d;
  const double st = p.tangential_sigma0 + p.tangential_sigma_per_mm * d;
  // Radial unit vector in the field frame.
  const double bearing = pose[2] + (d > 1e-9 ? std::atan2(ry, rx) : 0.0);
  const double c = std::cos(bearing), s = std::sin(bearing);
  r.R[0][0] = sr * sr * c * c + st * st * s * s;
  r.R[1][1] = sr * sr * s * s + st * st * c * c;
  r.R[0][1] = r.R[1][0] = (sr * sr - st * st) * c * s;
  if (pc != nullptr) {
    // The pose's uncertainty moves the reading: J = [I | dz/dtheta], dz/dtheta = R(theta) (-ry, rx).
    const double ct = std::cos(pose[2]), sn = std::sin(pose[2]);
    const double j[2] = {-ct * ry - sn * rx, -sn * ry + ct * rx};
    double J[2][3] = {{1, 0, j[0]}, {0, 1, j[1]}};
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b)
        for (int m = 0; m < 3; ++m)
          for (int k = 0; k < 3; ++k) r.R[a][b] += J[a][m] * pc[3 * m + k] * J[b][k];
  }
  return r;
}

void WorldModel::reset() {
  tracker.reset();
  opponents.reset();
  baseline.reset();
  selection = Selection{};
  n_readings = 0;
  started = false;
  n_seen_ = 0;
}

bool WorldModel::new_sighting(int player, double t_seen) {
  for (int i = 0; i < n_seen_; ++i)
    if (seen_player_[i] == player) {
      if (!(t_seen > seen_t_[i] + 1e-9)) return false;
      seen_t_[i] = t_seen;
      return true;
    }
  if (n_seen_ == kMaxTeammates) return false;
  seen_player_[n_seen_] = player;
  seen_t_[n_seen_++] = t_seen;
  return true;
}

void WorldModel::configure() {
  tracker.params = params.tracker;
  opponents.params = params.opponents;
  baseline.params = params.baseline;
}

bool WorldModel::step(const WorldInput& in) {
  if (started && in.t < tracker.t) return false;
  if (!started) {
    configure();
    tracker.t = in.t;
    started = true;
  }
  const double dt = in.t - tracker.t;
  // This frame's own readings.
  n_readings = 0;
  if (in.has_ball)
    readings[n_readings++] = vision_reading(params, in.pose, in.has_pose_cov ? &in.pose_cov[0][0] : nullptr,
                                            in.ball[0], in.ball[1]);
  if (in.possession && in.kick < 0) {
    BallReading r;
    r.source = BallSource::Possession;
    robot_to_field(in.pose, params.tracker.chin_x, 0.0, &r.z[0], &r.z[1]);
    r.R[0][0] = r.R[1][1] = params.chin_sigma * params.chin_sigma;
    readings[n_readings++] = r;
  }
  BallView view;
  view.camera = &in.camera;
  for (int i = 0; i < 3; ++i) view.pose[i] = in.pose[i];
  view.robots = in.robots;
  view.n_robots = in.n_robots < kMaxSeenRobots ? in.n_robots : kMaxSeenRobots;
  view.params = params.view;
  // Table 1.
  tracker.propagate(in.t, readings, n_readings, in.possession && in.kick < 0, view);
  // Events.
  if (in.kick >= 0 && in.kick < kicks.n) tracker.kick(in.pose, kicks.kicks[in.kick].mean, kicks.kicks[in.kick].cov);
  if (in.replaced) tracker.game_manager(in.replaced_at[0], in.replaced_at[1]);
  // Table 2.
  for (int k = 0; k < n_readings; ++k) tracker.update(readings[k]);
  // Teammates, kept apart.
  tracker.begin_teammates(dt);
  const int nm = in.n_mates < kMaxTeammates ? in.n_mates : kMaxTeammates;
  for (int k = 0; k < nm; ++k) {
    const TeammateMessage& m = in.mates[k];
    tracker.add_teammate(m.player, m.role, m.has_ball, m.ball, m.cov, m.age);
  }
  tracker.end_teammates(readings, n_readings, view, dt);
  tracker.overrule(params.select.teammate_max_age, params.select.contradicted_max);
  // Table 4.
  selection = select_ball(tracker, params.role, params.select);
  // The baseline: the same readings, the game manager's placement and the teammates' reports merged.
  BallReading all[kMaxReadings + 1];
  int na = 0;
  for (int k = 0; k < n_readings; ++k) all[na++] = readings[k];
  if (in.replaced) {
    BallReading r;
    r.z[0] = in.replaced_at[0];
    r.z[1] = in.replaced_at[1];
    r.R[0][0] = r.R[1][1] = params.tracker.replace_sigma * params.tracker.replace_sigma;
    all[na++] = r;
  }
  // Each teammate's report once, when it is a new sighting (a message repeating the last one is not a
  // new reading), with the covariance grown by its age as the tracker's slot has it.
  for (int k = 0; k < nm && na < kMaxReadings + 1; ++k) {
    const TeammateMessage& m = in.mates[k];
    if (!m.has_ball || !(m.age >= 0) || !new_sighting(m.player, in.t - m.age)) continue;
    BallReading r;
    r.source = BallSource::Teammate;
    r.z[0] = m.ball[0];
    r.z[1] = m.ball[1];
    const double grow = params.tracker.q_pos[2] * m.age;
    for (int a = 0; a < 2; ++a)
      for (int b = 0; b < 2; ++b) r.R[a][b] = m.cov[a][b] + (a == b ? grow : 0.0);
    all[na++] = r;
  }
  baseline.step(in.t, all, na);
  // Opponents: own sightings and teammates', one store.
  opponents.expire(in.t);
  for (int i = 0; i < view.n_robots; ++i) {
    if (!in.robots[i].opponent) continue;
    double fx = 0, fy = 0;
    robot_to_field(in.pose, in.robot_points[i][0], in.robot_points[i][1], &fx, &fy);
    opponents.add(fx, fy, in.t, 0);
  }
  const int no = in.n_mate_opponents < kMaxTeammateOpponents ? in.n_mate_opponents : kMaxTeammateOpponents;
  for (int i = 0; i < no; ++i)
    opponents.add(in.mate_opponents[i][0], in.mate_opponents[i][1], in.t - in.mate_opponents[i][2],
                  in.mate_opponent_from[i]);
  opponents.expire(in.t);
  return true;
}

}  // namespace cmdash

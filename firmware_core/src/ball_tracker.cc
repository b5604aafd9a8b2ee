#include "cmdash/ball_tracker.h"

#include <cmath>

namespace cmdash {

const char* ball_source_name(BallSource s) {
  switch (s) {
    case BallSource::Vision: return "vision";
    case BallSource::Possession: return "possession";
    case BallSource::Kick: return "kick";
    case BallSource::KickFailed: return "kick_failed";
    case BallSource::GameManager: return "game_manager";
    case BallSource::Teammate: return "teammate";
  }
  return "unknown";
}

const char* role_name(Role r) {
  switch (r) {
    case Role::Goalie: return "goalie";
    case Role::Defender: return "defender";
    case Role::Supporter: return "supporter";
    case Role::Attacker: return "attacker";
    case Role::Unknown: return "unknown";
  }
  return "unknown";
}

void field_to_robot(const double pose[3], double fx, double fy, double* rx, double* ry) {
  const double c = std::cos(pose[2]), s = std::sin(pose[2]);
  const double dx = fx - pose[0], dy = fy - pose[1];
  *rx = c * dx + s * dy;
  *ry = -s * dx + c * dy;
}

void robot_to_field(const double pose[3], double rx, double ry, double* fx, double* fy) {
  const double c = std::cos(pose[2]), s = std::sin(pose[2]);
  *fx = pose[0] + c * rx - s * ry;
  *fy = pose[1] + s * rx + c * ry;
}

bool teammate_usable(const BallHypothesis& m, double max_age, double contradicted_max) {
  return m.age <= max_age && m.contradicted <= contradicted_max && m.disagreed <= contradicted_max;
}

void BallTracker::reset() {
  n = 0;
  n_mates = 0;
  n_prev_mates_ = 0;
  last_seen = -1e300;
  has_last_known = false;
  t = 0;
  next_id = 1;
}

int BallTracker::add(BallSource s, const BallGaussian& g) {
  int slot = n;
  if (n == kMaxBallHypotheses) {
    // Full: the new filter replaces the least certain one, if that one is less certain than it.
    slot = 0;
    for (int i = 1; i < n; ++i)
      if (ball_sigma_max(hyp[i].g) > ball_sigma_max(hyp[slot].g)) slot = i;
    if (ball_sigma_max(hyp[slot].g) <= ball_sigma_max(g)) return -1;
  } else {
    ++n;
  }
  BallHypothesis& h = hyp[slot];
  h = BallHypothesis{};
  h.id = next_id++;
  h.source = s;
  h.g = g;
  h.noise = s == BallSource::Possession ? NoiseState::Possession : NoiseState::Visible;
  h.t_created = h.t_updated = t;
  h.updates = 1;
  return slot;
}

void BallTracker::remove(int i) {
  // Order is kept (ids stay in creation order), so outputs do not shuffle when a filter goes.
  for (int k = i; k + 1 < n; ++k) hyp[k] = hyp[k + 1];
  --n;
}

NoiseState BallTracker::classify(const BallGaussian& g, const BallView& view) const {
  if (view.camera == nullptr) return NoiseState::OutOfView;
  double rx = 0, ry = 0;
  field_to_robot(view.pose, g.x[0], g.x[1], &rx, &ry);
  return unseen_noise_state(*view.camera, rx, ry, view.robots, view.n_robots, view.params);
}

int BallTracker::propagate(double t_now, const BallReading* readings, int n_readings, bool possession,
                           const BallView& view) {
  const double dt = t_now - t;
  t = t_now;
  const BallTrackerParams& p = params;
  for (int i = 0; i < n; ++i) {
    BallHypothesis& h = hyp[i];
    // State 2: the ball under the chin moves with the robot (the possession reading moves it).
    if (possession && h.source == BallSource::Possession) {
      h.noise = NoiseState::Possession;
      ball_propagate(&h.g, dt, p.friction, p.q_pos[1], p.q_vel[1]);
      continue;
    }
    // State 1 when one of this frame's readings gates to the filter as propagated with the visible noise.
    BallGaussian seen = h.g;
    ball_propagate(&seen, dt, p.friction, p.q_pos[0], p.q_vel[0]);
    bool visible = false;
    for (int k = 0; k < n_readings && !visible; ++k)
      visible = ball_mahalanobis2(seen, readings[k].z, readings[k].R) <= p.gate * p.gate;
    if (visible) {
      h.noise = NoiseState::Visible;
      h.g = seen;
      continue;
    }
    // States 3-5 from where the mean will be: the camera's view of it, and the robots in front of it.
    BallGaussian mean_only = h.g;
    ball_propagate(&mean_only, dt, p.friction, 0.0, 0.0);
    h.noise = classify(mean_only, view);
    const int s = static_cast<int>(h.noise) - 1;
    ball_propagate(&h.g, dt, p.friction, p.q_pos[s], p.q_vel[s]);
  }
  age_last_known(dt, view);
  int deleted = 0;
  for (int i = n - 1; i >= 0; --i)
    if (!(ball_sigma_max(hyp[i].g) <= p.delete_sigma)) {
      // Past use among the hypotheses, but still what the robot last knew of the ball, if it is the
      // newest such knowledge.
      if (!has_last_known || hyp[i].t_updated >= last_known.t_updated) {
        last_known = hyp[i];
        has_last_known = true;
      }
      remove(i);
      ++deleted;
    }
  return deleted;
}

void BallTracker::age_last_known(double dt, const BallView& view) {
  if (!has_last_known) return;
  BallGaussian mean_only = last_known.g;
  ball_propagate(&mean_only, dt, params.friction, 0.0, 0.0);
  last_known.noise = classify(mean_only, view);
  const int s = static_cast<int>(last_known.noise) - 1;
  ball_propagate(&last_known.g, dt, params.friction, params.q_pos[s], params.q_vel[s]);
}

int BallTracker::update(const BallReading& r) {
  int best = -1;
  double best_m2 = params.gate * params.gate;
  for (int i = 0; i < n; ++i) {
    const double m2 = ball_mahalanobis2(hyp[i].g, r.z, r.R);
    if (m2 <= best_m2) {
      best_m2 = m2;
      best = i;
    }
  }
  if (r.source == BallSource::Vision) last_seen = t;
  if (best >= 0) {
    BallHypothesis& h = hyp[best];
    ball_update(&h.g, r.z, r.R);
    h.source = r.source;
    h.t_updated = t;
    ++h.updates;
    h.noise = r.source == BallSource::Possession ? NoiseState::Possession : NoiseState::Visible;
    return best;
  }
  return add(r.source, ball_at(r.z[0], r.z[1], r.R, params.new_vel_sigma));
}

void BallTracker::kick(const double pose[3], const double disp[2], const double disp_cov[2][2]) {
  double cx = 0, cy = 0;
  robot_to_field(pose, params.chin_x, 0.0, &cx, &cy);
  for (int i = n - 1; i >= 0; --i)
    if (std::hypot(hyp[i].g.x[0] - cx, hyp[i].g.x[1] - cy) <= params.kick_clear_radius) remove(i);
  // The kicked ball rolls from the chin and stops at disp: under constant deceleration a, v0 = D c with
  // c = sqrt(2 a / |D|). The filter's linearised friction maps a velocity error dv to a rest-position
  // error dv / c, so a velocity covariance c^2 C brings it to rest with (about) the kick's covariance C.
  const double d = std::hypot(disp[0], disp[1]);
  const double c = d > 1e-9 ? std::sqrt(2.0 * params.friction / d) : 0.0;
  const double co = std::cos(pose[2]), si = std::sin(pose[2]);
  const double Rm[2][2] = {{co, -si}, {si, co}};
  double Cf[2][2];  // the kick's covariance in the field frame
  for (int i = 0; i < 2; ++i)
    for (int j = 0; j < 2; ++j) {
      Cf[i][j] = 0;
      for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b) Cf[i][j] += Rm[i][a] * disp_cov[a][b] * Rm[j][b];
    }
  BallGaussian k = ball_at(cx, cy, 30.0, 0.0);
  if (c > 0) {
    k.x[2] = c * (Rm[0][0] * disp[0] + Rm[0][1] * disp[1]);
    k.x[3] = c * (Rm[1][0] * disp[0] + Rm[1][1] * disp[1]);
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j) k.P[i + 2][j + 2] = c * c * Cf[i][j];
  } else {
    for (int i = 0; i < 2; ++i)
      for (int j = 0; j < 2; ++j) k.P[i][j] += Cf[i][j];
  }
  const int ik = add(BallSource::Kick, k);
  if (ik >= 0) hyp[ik].noise = NoiseState::OutOfView;
  const int iff = add(BallSource::KickFailed, ball_at(cx, cy, params.kick_failed_sigma, params.new_vel_sigma));
  if (iff >= 0) hyp[iff].noise = NoiseState::OutOfView;
}

void BallTracker::game_manager(double x, double y) {
  n = 0;
  has_last_known = false;  // one ball, put back at a known point: what was known before is void
  add(BallSource::GameManager, ball_at(x, y, params.replace_sigma, 0.0));
}

void BallTracker::begin_teammates(double dt) {
  for (int i = 0; i < n_mates; ++i) prev_mates_[i] = mates[i];
  n_prev_mates_ = n_mates;
  n_mates = 0;
  mate_dt_ = dt > 0 ? dt : 0.0;
}

void BallTracker::add_teammate(int player, Role role, bool has_ball, const double z[2], const double C[2][2],
                               double age) {
  if (!has_ball || n_mates == kMaxTeammates || !(age >= 0)) return;
  BallHypothesis& h = mates[n_mates];
  h = BallHypothesis{};
  // An older report is less certain: the ball may have moved since, as an own filter out of view would.
  const double Ca[2][2] = {{C[0][0] + params.q_pos[2] * age, C[0][1]}, {C[1][0], C[1][1] + params.q_pos[2] * age}};
  const double t_seen = t - age;
  const BallHypothesis* o = nullptr;
  for (int i = 0; i < n_prev_mates_; ++i)
    if (prev_mates_[i].player == player) o = &prev_mates_[i];
  h.source = BallSource::Teammate;
  h.player = player;
  h.role = role;
  h.noise = NoiseState::OutOfView;
  if (o != nullptr) {
    // The teammate's slot is a filter of its own, fed by its reports: a new sighting (a later t_seen)
    // is a reading; a message repeating the last sighting only ages it.
    h.id = o->id;
    h.g = o->g;
    h.t_created = o->t_created;
    h.t_updated = o->t_updated;
    h.updates = o->updates;
    // The teammate's readings follow the ball (state 1's position noise), but the slot's velocity is
    // nothing the robot's camera sees: with state 1's velocity noise, now that friction no longer wipes
    // a resting ball's velocity spread, the slot would read a roll into the noise of successive reports
    // of a ball at rest (figure6's p90 40-50 -> 66-81 mm on development seeds 0-4).
    ball_propagate(&h.g, mate_dt_, params.friction, params.q_pos[0], params.q_vel[2]);
    const bool same_place =
        ball_mahalanobis2(h.g, z, Ca) <= params.contradict_reset_gate * params.contradict_reset_gate;
    if (t_seen > o->t_updated + 1e-9 || !same_place) {
      if (same_place) {
        ball_update(&h.g, z, Ca);
        ++h.updates;
      } else {
        h.g = ball_at(z[0], z[1], Ca, params.new_vel_sigma);  // elsewhere: news, a fresh start
        h.t_created = t_seen;
        h.updates = 1;
      }
      h.t_updated = t_seen;
    }
    // The contradiction holds while the teammate reports about the same place (its noise moves the
    // report a little); a report that moved farther than a ball's width times a few is a new claim.
    const double moved = std::hypot(z[0] - o->g.x[0], z[1] - o->g.x[1]);
    h.contradicted = moved > params.contradict_reset_mm ? 0.0 : o->contradicted;
    h.disagreed = o->disagreed;
  } else {
    h.id = next_id++;
    h.g = ball_at(z[0], z[1], Ca, params.new_vel_sigma);
    h.t_created = h.t_updated = t_seen;
    h.updates = 1;
  }
  h.age = t - h.t_updated;
  ++n_mates;
}

double mate_gate2(const BallHypothesis& own, const BallHypothesis& mate) {
  // The teammate saw the ball mate.age s ago: bring the own filter back to then (x - v age, covariance
  // J P J^T with J = [I | -age I]) and gate the report (the slot's mean and covariance) against it.
  const double a = mate.age;
  double S[2][2];
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 2; ++c)
      S[r][c] = own.g.P[r][c] - a * (own.g.P[r][c + 2] + own.g.P[r + 2][c]) + a * a * own.g.P[r + 2][c + 2] +
                mate.g.P[r][c];
  const double d[2] = {mate.g.x[0] - (own.g.x[0] - a * own.g.x[2]), mate.g.x[1] - (own.g.x[1] - a * own.g.x[3])};
  const double det = S[0][0] * S[1][1] - S[0][1] * S[1][0];
  if (!(det > 0)) return 1e300;
  return (S[1][1] * d[0] * d[0] - (S[0][1] + S[1][0]) * d[0] * d[1] + S[0][0] * d[1] * d[1]) / det;
}

int BallTracker::check_against_own(const BallHypothesis* mate) const {
  int result = 0;
  for (int i = 0; i < n; ++i) {
    const BallHypothesis& o = hyp[i];
    if (o.source != BallSource::Vision || o.t_updated < t || o.updates < params.tracked_updates) continue;
    if (mate_gate2(o, *mate) <= params.gate * params.gate) return 1;
    result = -1;
  }
  return result;
}

void BallTracker::end_teammates(const BallReading* readings, int n_readings, const BallView& view, double dt) {
  for (int i = 0; i < n_mates; ++i) {
    BallHypothesis& h = mates[i];
    bool agrees = false;
    for (int k = 0; k < n_readings && !agrees; ++k)
      agrees = readings[k].source == BallSource::Vision &&
               ball_mahalanobis2(h.g, readings[k].z, readings[k].R) <= params.gate * params.gate;
    const int own = h.age <= params.compare_max_age ? check_against_own(&h) : 0;
    if (own > 0 || agrees) h.disagreed = 0;
    if (own < 0 && dt > 0) h.disagreed += dt;
    if (agrees) {
      h.noise = NoiseState::Visible;
      h.contradicted = 0;
      continue;
    }
    h.noise = classify(h.g, view);
    // Seeing the place empty contradicts the report; a robot standing there (occluded) means the
    // camera cannot tell, and an old contradiction (a late report of a ball that moved on) heals.
    if (h.noise == NoiseState::InViewUnseen && dt > 0) h.contradicted += dt;
    if (h.noise == NoiseState::Occluded && dt > 0) h.contradicted = std::fmax(0.0, h.contradicted - dt);
  }
}

}  // namespace cmdash

namespace cmdash {

int BallTracker::overrule(double teammate_max_age, double contradicted_max) {
  int deleted = 0;
  for (int i = n - 1; i >= 0; --i) {
    const BallHypothesis& h = hyp[i];
    if (h.source == BallSource::Possession) continue;
    for (int k = 0; k < n_mates; ++k) {
      const BallHypothesis& m = mates[k];
      if (!teammate_usable(m, teammate_max_age, contradicted_max) || m.t_updated <= h.t_updated) continue;
      if (mate_gate2(h, m) > params.gate * params.gate) {
        remove(i);
        ++deleted;
        break;
      }
    }
  }
  return deleted;
}

}  // namespace cmdash

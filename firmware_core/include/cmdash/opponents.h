// Opponent observations (CMDash'05 report, section 4.6): every sighting of an opponent, the robot's
// own and its teammates', kept in one store for `keep` seconds (4 s) and queried by any rectangle of
// the field. Fixed capacity: when full, the oldest observation is replaced. Field frame, mm, s.
#pragma once

namespace cmdash {

constexpr int kMaxOpponentObservations = 64;

struct OpponentParams {
  double keep = 4.0;  // s: an observation seen at t0 is in the store for t in [t0, t0 + keep)
};

struct OpponentObservation {
  double x = 0, y = 0;  // field frame, mm
  double t_seen = 0;    // s, when it was seen (a teammate's: the receiving robot's time minus the age)
  int from = 0;         // 0: the robot itself, else the teammate's player number
};

class OpponentStore {
 public:
  OpponentParams params;
  OpponentObservation obs[kMaxOpponentObservations];
  int n = 0;
  int replaced = 0;  // observations that overflow replaced (counted, never written past the buffer)

  void reset() { n = 0; replaced = 0; }
  // Add an observation seen at t_seen; when full, it replaces the oldest (unless it is older still).
  void add(double x, double y, double t_seen, int from);
  // Drop what is `keep` old or older at time t.
  void expire(double t);
  // Indices of the observations inside the rectangle [x0, x1] x [y0, y1] (edges included, corners in
  // any order) that are younger than `keep` at time t; writes at most max_out, returns the count found.
  int query(double t, double x0, double y0, double x1, double y1, int* out, int max_out) const;
};

}  // namespace cmdash

#include "cmdash/ball_select.h"

namespace cmdash {

const char* select_branch_name(SelectBranch b) {
  switch (b) {
    case SelectBranch::None: return "none";
    case SelectBranch::Possession: return "possession";
    case SelectBranch::SeenRecently: return "seen_recently";
    case SelectBranch::Kick: return "kick";
    case SelectBranch::KickFailed: return "kick_failed";
    case SelectBranch::GameManager: return "game_manager";
    case SelectBranch::OwnRecent: return "own_recent";
    case SelectBranch::Teammate: return "teammate";
    case SelectBranch::OwnStale: return "own_stale";
    case SelectBranch::TeammateDoubted: return "teammate_doubted";
    case SelectBranch::LastKnown: return "last_known";
  }
  return "unknown";
}

namespace {

// The most certain own filter of `source` (any source when `any`), optionally only those updated
// since `since`; -1 when none.
int most_certain(const BallTracker& tr, BallSource source, bool any, double since) {
  int best = -1;
  double best_s = 0;
  for (int i = 0; i < tr.n; ++i) {
    const BallHypothesis& h = tr.hyp[i];
    if (!any && h.source != source) continue;
    if (h.t_updated < since) continue;
    const double s = ball_sigma_geo(h.g);
    if (best < 0 || s < best_s) {
      best = i;
      best_s = s;
    }
  }
  return best;
}

// The tracked vision filter (at least min_updates readings) the camera saw last, since `since`; ties
// by the smaller uncertainty. One ball: the one seen last is where it is (a kicked ball's readings
// that left the old filter's gate started a new one, and the old one only remembers). -1 when none.
int most_recent(const BallTracker& tr, double since, int min_updates) {
  int best = -1;
  for (int i = 0; i < tr.n; ++i) {
    const BallHypothesis& h = tr.hyp[i];
    if (h.source != BallSource::Vision || h.t_updated < since || h.updates < min_updates) continue;
    if (best < 0 || h.t_updated > tr.hyp[best].t_updated ||
        (h.t_updated == tr.hyp[best].t_updated && ball_sigma_geo(h.g) < ball_sigma_geo(tr.hyp[best].g)))
      best = i;
  }
  return best;
}

Selection pick(SelectBranch b, int i, bool mate = false) {
  Selection s;
  if (i >= 0) {
    s.branch = b;
    s.index = i;
    s.teammate = mate;
  }
  return s;
}

// A usable teammate slot (fresh, not contradicted) that sees the same ball as own filter i (M <= gate)
// more certainly: the same ball, better seen now than the robot's own memory of it. -1 when none.
int confirming_teammate(const BallTracker& tr, int i, const SelectParams& p) {
  int best = -1;
  double best_s = ball_sigma_geo(tr.hyp[i].g);
  for (int k = 0; k < tr.n_mates; ++k) {
    const BallHypothesis& h = tr.mates[k];
    if (!teammate_usable(h, p.teammate_max_age, p.contradicted_max)) continue;
    double C[2][2] = {{h.g.P[0][0], h.g.P[0][1]}, {h.g.P[1][0], h.g.P[1][1]}};
    if (ball_mahalanobis2(tr.hyp[i].g, h.g.x, C) > tr.params.gate * tr.params.gate) continue;
    const double s = ball_sigma_geo(h.g);
    if (s < best_s) {
      best = k;
      best_s = s;
    }
  }
  return best;
}

// The robot's own last sight of the ball: the own vision filter updated last, else the last known
// one; nullptr when the robot has never seen it.
const BallHypothesis* own_last_sight(const BallTracker& tr) {
  const BallHypothesis* best = nullptr;
  for (int i = 0; i < tr.n; ++i)
    if (tr.hyp[i].source == BallSource::Vision && (best == nullptr || tr.hyp[i].t_updated > best->t_updated))
      best = &tr.hyp[i];
  if (best == nullptr && tr.has_last_known && tr.last_known.source == BallSource::Vision) best = &tr.last_known;
  return best;
}

// Squared Mahalanobis distance between two teammate slots' reports.
double mates_gate2(const BallHypothesis& a, const BallHypothesis& b) {
  const double C[2][2] = {{b.g.P[0][0], b.g.P[0][1]}, {b.g.P[1][0], b.g.P[1][1]}};
  return ball_mahalanobis2(a.g, b.g.x, C);
}

// Whether teammate k loses a conflict: another usable teammate's report disagrees with k's (M > gate)
// and agrees with the robot's own last sight, while k's does not.
bool loses_conflict(const BallTracker& tr, int k, const SelectParams& p) {
  const BallHypothesis* own = own_last_sight(tr);
  if (own == nullptr) return false;
  const double g2 = tr.params.gate * tr.params.gate;
  if (mate_gate2(*own, tr.mates[k]) <= g2) return false;
  for (int j = 0; j < tr.n_mates; ++j) {
    if (j == k || !teammate_usable(tr.mates[j], p.teammate_max_age, p.contradicted_max)) continue;
    if (mates_gate2(tr.mates[k], tr.mates[j]) > g2 && mate_gate2(*own, tr.mates[j]) <= g2) return true;
  }
  return false;
}

// The best ranked teammate report: first not losing a conflict with another teammate over the robot's
// own last sight, then by the robot's role, ties by the smaller uncertainty: usable ones, or (doubted)
// any at most teammate_max_age old. -1 when none.
int best_teammate(const BallTracker& tr, Role own_role, const SelectParams& p, bool doubted) {
  int best = -1, best_rank = 0;
  double best_s = 0;
  const int own = static_cast<int>(own_role);
  for (int k = 0; k < tr.n_mates; ++k) {
    const BallHypothesis& h = tr.mates[k];
    if (doubted ? h.age > p.teammate_max_age : !teammate_usable(h, p.teammate_max_age, p.contradicted_max)) continue;
    const int r = p.rank[own][static_cast<int>(h.role)] + (loses_conflict(tr, k, p) ? kRoleCount : 0);
    const double s = ball_sigma_geo(h.g);
    if (best < 0 || r < best_rank || (r == best_rank && s < best_s)) {
      best = k;
      best_rank = r;
      best_s = s;
    }
  }
  return best;
}

// Branch 10: the newest of what the robot last knew: the last known own filter, or a teammate report
// of any age (the later sighting wins).
Selection last_known(const BallTracker& tr) {
  int k = -1;
  for (int j = 0; j < tr.n_mates; ++j)
    if (k < 0 || tr.mates[j].t_updated > tr.mates[k].t_updated) k = j;
  if (tr.has_last_known && (k < 0 || tr.last_known.t_updated >= tr.mates[k].t_updated)) {
    Selection s = pick(SelectBranch::LastKnown, 0);
    s.last_known = true;
    return s;
  }
  return pick(SelectBranch::LastKnown, k, true);
}

}  // namespace

Selection select_ball(const BallTracker& tr, Role own_role, const SelectParams& p) {
  const double none = -1e300;
  int i = most_certain(tr, BallSource::Possession, false, none);
  if (i >= 0 && tr.hyp[i].noise == NoiseState::Possession) return pick(SelectBranch::Possession, i);
  if (tr.t - tr.last_seen <= p.seen_recent) {
    // A ball seen: a filter vision has updated tracked_updates times (one reading, perhaps a false
    // ball, is not yet a ball seen; it competes in the later branches).
    i = most_recent(tr, tr.t - p.seen_recent, tr.params.tracked_updates);
    if (i >= 0) return pick(SelectBranch::SeenRecently, i);
  }
  i = most_certain(tr, BallSource::Kick, false, none);
  if (i >= 0) return pick(SelectBranch::Kick, i);
  i = most_certain(tr, BallSource::KickFailed, false, none);
  if (i >= 0) return pick(SelectBranch::KickFailed, i);
  i = most_certain(tr, BallSource::GameManager, false, none);
  if (i >= 0) return pick(SelectBranch::GameManager, i);
  if (tr.t - tr.last_seen <= p.own_trust) {
    i = most_certain(tr, BallSource::Vision, true, none);
    if (i >= 0) {
      const int k = confirming_teammate(tr, i, p);
      return k >= 0 ? pick(SelectBranch::Teammate, k, true) : pick(SelectBranch::OwnRecent, i);
    }
  }
  int best = best_teammate(tr, own_role, p, false);
  if (best >= 0) return pick(SelectBranch::Teammate, best, true);
  i = most_certain(tr, BallSource::Vision, true, none);
  if (i >= 0) return pick(SelectBranch::OwnStale, i);
  const int k = best_teammate(tr, own_role, p, true);
  if (k >= 0) return pick(SelectBranch::TeammateDoubted, k, true);
  return last_known(tr);
}

const BallHypothesis* selected(const BallTracker& tr, const Selection& s) {
  if (s.index < 0) return nullptr;
  if (s.last_known) return tr.has_last_known ? &tr.last_known : nullptr;
  return s.teammate ? &tr.mates[s.index] : &tr.hyp[s.index];
}

}  // namespace cmdash

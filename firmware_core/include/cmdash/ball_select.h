// The decision of the CMDash'05 report's Table 4: which ball hypothesis the behaviours act on
// (docs/worldmodel.md gives the branches and why they are in this order).
//
//   1 Possession     the robot holds the ball: the possession filter.
//   2 SeenRecently   an own filter was updated by vision within `seen_recent` s: of the tracked ones
//                    (tracker.params.tracked_updates readings; one reading, perhaps a false ball, is
//                    not yet a ball seen), the one seen last, ties by certainty.
//   3 Kick           a kick hypothesis exists (Figure 6: kick first ...
//   4 KickFailed     ... then kick failed ...
//   5 GameManager    the ball was put back in play and not seen since.
//   6 OwnRecent      the ball was seen within `own_trust` s: the most certain own filter, unless a
//                    usable teammate sees the same ball (M <= gate) more certainly: then that teammate.
//   7 Teammate       ... then the teammate: of the reports not older than `teammate_max_age` and
//                    neither contradicted (place seen empty) nor disagreed (ball tracked elsewhere)
//                    by the robot's own camera for more than `contradicted_max` s (teammate_usable),
//                    the best ranked by the robot's role (a goalie prefers its defender), ties by
//                    the smaller uncertainty.
//   8 OwnStale       any own filter left, the most certain.
//   9 TeammateDoubted nothing else: a report at most `teammate_max_age` old that the robot's camera
//                    contradicted, best ranked (a doubted report still says roughly where the ball is;
//                    nothing says nothing).
//  10 LastKnown      nothing else: what the robot last knew, the newest of the own filter Table 1
//                    deleted last (aged since, its uncertainty growing) and any teammate report older
//                    than `teammate_max_age`.
//   0 None           nothing to act on (the robot has never known where the ball is).
//
// Among teammates (branches 7 and 9; in 6 the teammate must agree with the own filter already), two usable teammates whose reports disagree (M > gate): the one
// that agrees with the robot's own last sight of the ball (the own vision filter updated last, or the
// last known one) is ranked first, before the role ranking: there is one ball, and the robot's own
// camera is the judge the messages lack (they carry no localization confidence).
#pragma once

#include "cmdash/ball_tracker.h"

namespace cmdash {

enum class SelectBranch : int {
  None = 0, Possession, SeenRecently, Kick, KickFailed, GameManager, OwnRecent, Teammate, OwnStale,
  TeammateDoubted, LastKnown
};
const char* select_branch_name(SelectBranch b);

struct SelectParams {
  double seen_recent = 1.0;        // s
  double own_trust = 4.0;          // s
  double teammate_max_age = 3.0;   // s
  double contradicted_max = 0.3;   // s
  // rank[own role][teammate role]: 0 is preferred. A goalie prefers its defender; a defender the
  // goalie (who sees the own half); the forwards each other. Unknown roles rank last.
  int rank[kRoleCount][kRoleCount] = {
      {3, 0, 1, 2, 4},  // goalie:    defender, supporter, attacker, goalie
      {0, 3, 1, 2, 4},  // defender:  goalie, supporter, attacker
      {2, 1, 3, 0, 4},  // supporter: attacker, defender, goalie
      {2, 1, 0, 3, 4},  // attacker:  supporter, defender, goalie
      {0, 0, 0, 0, 4},  // unknown:   no preference
  };
};

struct Selection {
  SelectBranch branch = SelectBranch::None;
  int index = -1;          // into tracker.hyp, or tracker.mates when teammate
  bool teammate = false;
  bool last_known = false; // tracker.last_known (index 0)
};

// Table 4 at the tracker's current time (tracker.t).
Selection select_ball(const BallTracker& tracker, Role own_role, const SelectParams& p);

// The chosen hypothesis, or nullptr for none.
const BallHypothesis* selected(const BallTracker& tracker, const Selection& s);

}  // namespace cmdash

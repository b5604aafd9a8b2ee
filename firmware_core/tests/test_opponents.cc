// The opponent store (opponents.h): 4 s expiry, rectangle edges, teammates' observations, overflow.
#include <gtest/gtest.h>

#include "cmdash/opponents.h"

using cmdash::OpponentStore;

namespace {
int count(const OpponentStore& s, double t, double x0, double y0, double x1, double y1) {
  int idx[cmdash::kMaxOpponentObservations];
  return s.query(t, x0, y0, x1, y1, idx, cmdash::kMaxOpponentObservations);
}
}  // namespace

TEST(Opponents, KeptForExactlyFourSeconds) {
  OpponentStore s;
  s.add(100, 200, 10.0, 0);
  EXPECT_EQ(count(s, 13.999, -3000, -2000, 3000, 2000), 1);
  s.expire(13.999);
  EXPECT_EQ(s.n, 1);
  EXPECT_EQ(count(s, 14.0, -3000, -2000, 3000, 2000), 0);  // the query alone already drops it
  s.expire(14.0);
  EXPECT_EQ(s.n, 0);
}

TEST(Opponents, RectangleEdgesAreInsideAndCornersInAnyOrder) {
  OpponentStore s;
  s.add(0, 0, 1.0, 0);        // corner
  s.add(1000, 500, 1.0, 0);   // opposite corner
  s.add(1000, 250, 1.0, 0);   // on an edge
  s.add(1000.001, 250, 1.0, 0);  // just outside
  s.add(500, -0.001, 1.0, 0);    // just outside
  EXPECT_EQ(count(s, 1.0, 0, 0, 1000, 500), 3);
  EXPECT_EQ(count(s, 1.0, 1000, 500, 0, 0), 3);
  EXPECT_EQ(count(s, 1.0, 1000, 0, 0, 500), 3);
  // A degenerate rectangle (a line) still finds what is on it.
  EXPECT_EQ(count(s, 1.0, 1000, 0, 1000, 500), 2);
}

TEST(Opponents, TeammatesObservationsShareTheStoreAndAgeFromWhenTheyWereSeen) {
  OpponentStore s;
  s.add(0, 0, 10.0, 0);
  s.add(50, 0, 10.0 - 3.5, 2);  // a teammate's, 3.5 s old on arrival
  EXPECT_EQ(count(s, 10.0, -100, -100, 100, 100), 2);
  int idx[4];
  EXPECT_EQ(s.query(10.6, -100, -100, 100, 100, idx, 4), 1);
  EXPECT_EQ(s.obs[idx[0]].from, 0);
}

TEST(Opponents, OverflowReplacesTheOldestAndCountsIt) {
  OpponentStore s;
  for (int i = 0; i < cmdash::kMaxOpponentObservations; ++i) s.add(i, 0, 1.0 + 0.01 * i, 0);
  EXPECT_EQ(s.n, cmdash::kMaxOpponentObservations);
  s.add(-500, 0, 2.0, 1);
  EXPECT_EQ(s.n, cmdash::kMaxOpponentObservations);
  EXPECT_EQ(s.replaced, 1);
  EXPECT_EQ(count(s, 2.0, -0.5, -1, 0.5, 1), 0);  // the oldest (x = 0) is gone
  EXPECT_EQ(count(s, 2.0, -501, -1, -499, 1), 1);
  // An observation older than everything in a full store is the one dropped.
  s.add(-900, 0, 0.5, 1);
  EXPECT_EQ(count(s, 2.0, -901, -1, -899, 1), 0);
  // The query writes at most max_out indices but counts them all.
  int idx[3];
  EXPECT_EQ(s.query(2.0, -3000, -1, 3000, 1, idx, 3), cmdash::kMaxOpponentObservations);
}

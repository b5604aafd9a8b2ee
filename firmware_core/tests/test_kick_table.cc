// The kick table loader (kick_table.h) and the world-model step around it (world_model.h).
#include <gtest/gtest.h>

#include <cstring>
#include <vector>

#include "cmdash/kick_table.h"
#include "cmdash/world_model.h"
#include "ers7_camera.h"

using cmdash::KickStatus;
using cmdash::KickTable;

namespace {

std::vector<std::uint8_t> kick_file(const std::vector<float>& v, std::uint32_t rows, std::uint32_t cols) {
  std::vector<std::uint8_t> b(32 + 4 * v.size(), 0);
  std::memcpy(b.data(), "CMDT", 4);
  auto u16 = [&](std::size_t at, std::uint16_t x) { b[at] = x & 0xff; b[at + 1] = static_cast<std::uint8_t>(x >> 8); };
  auto u32 = [&](std::size_t at, std::uint32_t x) { for (int i = 0; i < 4; ++i) b[at + i] = static_cast<std::uint8_t>(x >> (8 * i)); };
  u16(4, 2);
  u16(6, static_cast<std::uint16_t>(cmdash::TableKind::Kick));
  u32(8, rows);
  u32(12, cols);
  u32(16, 1);
  u16(20, static_cast<std::uint16_t>(cmdash::DType::F32));
  u32(24, static_cast<std::uint32_t>(4 * v.size()));
  std::memcpy(b.data() + 32, v.data(), 4 * v.size());
  u32(28, cmdash::table_crc32(b.data(), 4 * v.size()));
  return b;
}

}  // namespace

TEST(KickTable, LoadsRowsInOrder) {
  const auto b = kick_file({1800, 0, 90000, 0, 40000, 20, 600, 300, 10000, 500, 20000, 12}, 2, 6);
  KickTable t;
  cmdash::TableStatus ts;
  int bad = 0;
  ASSERT_EQ(cmdash::load_kick_table(b.data(), b.size(), &t, &ts, &bad), KickStatus::Ok);
  EXPECT_EQ(t.n, 2);
  EXPECT_EQ(t.kicks[1].mean[1], 300.0);
  EXPECT_EQ(t.kicks[1].cov[0][1], 500.0);
  EXPECT_EQ(t.kicks[1].cov[1][0], 500.0);
  EXPECT_EQ(bad, -1);
}

TEST(KickTable, RefusesABadContainerShapeOrValue) {
  KickTable t;
  cmdash::TableStatus ts;
  int bad = -1;
  auto b = kick_file({1800, 0, 90000, 0, 40000, 20}, 1, 6);
  b[40] ^= 1;
  EXPECT_EQ(cmdash::load_kick_table(b.data(), b.size(), &t, &ts, &bad), KickStatus::BadTable);
  EXPECT_EQ(ts, cmdash::TableStatus::BadChecksum);
  const auto five = kick_file({1800, 0, 90000, 0, 40000}, 1, 5);
  EXPECT_EQ(cmdash::load_kick_table(five.data(), five.size(), &t, &ts, &bad), KickStatus::BadShape);
  const auto notpsd = kick_file({1800, 0, 90000, 0, 40000, 20, 1, 1, 100, 200, 100, 5}, 2, 6);
  EXPECT_EQ(cmdash::load_kick_table(notpsd.data(), notpsd.size(), &t, &ts, &bad), KickStatus::BadValue);
  EXPECT_EQ(bad, 1);
  const auto neg = kick_file({1800, 0, -1, 0, 40000, 20}, 1, 6);
  EXPECT_EQ(cmdash::load_kick_table(neg.data(), neg.size(), &t, &ts, &bad), KickStatus::BadValue);
  const auto nan = kick_file({1800, 0, 90000, 0, 40000, 0}, 1, 6);  // no trials
  EXPECT_EQ(cmdash::load_kick_table(nan.data(), nan.size(), &t, &ts, &bad), KickStatus::BadValue);
  EXPECT_EQ(t.n, 0);  // untouched by every refusal
  EXPECT_EQ(cmdash::load_kick_table(b.data(), 10, &t, &ts, &bad), KickStatus::BadTable);
  EXPECT_EQ(ts, cmdash::TableStatus::TooShort);
}

TEST(WorldModel, VisionReadingsAreLessCertainFartherAway) {
  cmdash::WorldParams p;
  const double pose[3] = {0, 0, 0};
  const auto near = cmdash::vision_reading(p, pose, nullptr, 500, 0);
  const auto far = cmdash::vision_reading(p, pose, nullptr, 3000, 0);
  EXPECT_GT(far.R[0][0], 4 * near.R[0][0]);
  EXPECT_GT(far.R[0][0], far.R[1][1]);  // along the ray more than across it
  // A heading uncertainty moves a far reading sideways.
  const double pc[9] = {0, 0, 0, 0, 0, 0, 0, 0, 0.01};
  const auto rot = cmdash::vision_reading(p, pose, pc, 3000, 0);
  EXPECT_NEAR(rot.R[1][1] - far.R[1][1], 0.01 * 3000 * 3000, 1e-6);
}

TEST(WorldModel, OneStepTracksTheBallAndStoresOpponents) {
  cmdash::WorldModel w;
  cmdash::WorldInput in;
  in.camera = cmdash_testing::ers7_camera(250.0, 0.3);
  in.pose[0] = 1000;
  in.has_ball = true;
  in.ball[0] = 800;
  in.n_robots = 2;
  in.robots[0] = cmdash::SeenRobot{10, 10, 30, 40, 1200, true};
  in.robot_points[0][0] = 1200;
  in.robots[1] = cmdash::SeenRobot{50, 10, 70, 40, 900, false};  // a teammate: not stored
  ASSERT_TRUE(w.step(in));
  ASSERT_EQ(w.tracker.n, 1);
  EXPECT_NEAR(w.tracker.hyp[0].g.x[0], 1800, 1e-9);
  EXPECT_EQ(w.selection.branch, cmdash::SelectBranch::OwnRecent);  // one reading: not yet a ball seen
  ASSERT_EQ(w.opponents.n, 1);
  EXPECT_NEAR(w.opponents.obs[0].x, 2200, 1e-9);
  EXPECT_TRUE(w.baseline.active);
  for (int k = 1; k <= 2; ++k) {  // two frames more: a tracked ball
    in.t = k / 30.0;
    ASSERT_TRUE(w.step(in));
  }
  ASSERT_EQ(w.tracker.n, 1);
  EXPECT_EQ(w.selection.branch, cmdash::SelectBranch::SeenRecently);
  in.t = -1;
  EXPECT_FALSE(w.step(in));
}

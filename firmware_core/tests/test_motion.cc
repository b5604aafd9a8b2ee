#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "cmdash/motion.h"

using cmdash::Command;
using cmdash::MotionParams;
using cmdash::MotionPipeline;
using cmdash::MotionStatus;
using cmdash::TableStatus;

namespace {

MotionParams fitted() {
  MotionParams p;
  p.tick_dt = 1.0 / 30.0;
  p.accel_x = 900.0;
  p.accel_y = 600.0;
  p.accel_a = 6.0;
  p.max_forward = 350.0;
  p.max_backward = 250.0;
  p.max_left = 200.0;
  p.max_right = 220.0;
  p.max_turn_left = 2.5;
  p.max_turn_right = 2.0;
  p.scale_x = 0.9;
  p.scale_y = 1.1;
  p.scale_a = 0.95;
  p.strafe_turn = -4e-4;
  return p;
}

void put_u32(std::vector<std::uint8_t>& b, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
}

// An odometry table as the Python writer builds it: header, then `values` as little-endian f32.
std::vector<std::uint8_t> make_table(const std::vector<double>& values, std::uint16_t kind = 4) {
  const auto n = static_cast<std::uint32_t>(values.size());
  std::vector<std::uint8_t> b(cmdash::kTableHeaderSize + 4 * n);
  std::memcpy(b.data(), "CMDT", 4);
  b[4] = cmdash::kTableVersion;
  b[6] = static_cast<std::uint8_t>(kind);
  put_u32(b, 8, n);
  put_u32(b, 12, 1);
  put_u32(b, 16, 1);
  b[20] = 4;
  put_u32(b, 24, 4 * n);
  for (std::uint32_t i = 0; i < n; ++i) {
    const float f = static_cast<float>(values[i]);
    std::uint32_t bits;
    std::memcpy(&bits, &f, 4);
    put_u32(b, cmdash::kTableHeaderSize + 4 * i, bits);
  }
  put_u32(b, 28, cmdash::table_crc32(b.data(), 4 * n));
  return b;
}

std::vector<double> values_of(const MotionParams& p) {
  std::vector<double> v(cmdash::kMotionParamCount);
  p.to_array(v.data());
  return v;
}

bool inside_speed_box(const Command& c, const MotionParams& p, double eps) {
  return c.x <= p.max_forward + eps && -c.x <= p.max_backward + eps && c.y <= p.max_left + eps &&
         -c.y <= p.max_right + eps && c.a <= p.max_turn_left + eps && -c.a <= p.max_turn_right + eps;
}

}  // namespace

TEST(Motion, ClampKeepsDirectionAndRespectsEachLimit) {
  const MotionParams p = fitted();
  bool clamped = true;
  Command c = cmdash::clamp_speed(Command{100.0, -50.0, 1.0}, p, &clamped);
  EXPECT_FALSE(clamped);
  EXPECT_DOUBLE_EQ(c.x, 100.0);
  EXPECT_DOUBLE_EQ(c.y, -50.0);

  c = cmdash::clamp_speed(Command{700.0, 100.0, 0.0}, p, &clamped);
  EXPECT_TRUE(clamped);
  EXPECT_DOUBLE_EQ(c.x, 350.0);
  EXPECT_DOUBLE_EQ(c.y, 50.0);  // same direction as the request

  c = cmdash::clamp_speed(Command{-500.0, 0.0, 0.0}, p, nullptr);
  EXPECT_DOUBLE_EQ(c.x, -250.0);
  c = cmdash::clamp_speed(Command{0.0, -440.0, -1.0}, p, nullptr);
  EXPECT_DOUBLE_EQ(c.y, -220.0);
  EXPECT_DOUBLE_EQ(c.a, -0.5);
  c = cmdash::clamp_speed(Command{0.0, 0.0, -8.0}, p, nullptr);
  EXPECT_DOUBLE_EQ(c.a, -2.0);
  c = cmdash::clamp_speed(Command{0.0, 0.0, 5.0}, p, nullptr);
  EXPECT_DOUBLE_EQ(c.a, 2.5);
}

TEST(Motion, AccelerationBoundRampsAtThePhysicalLimit) {
  const MotionParams p = fitted();
  MotionPipeline pipe;
  ASSERT_EQ(pipe.configure(p), MotionStatus::Ok);
  Command odo, motor;
  const double per_tick = p.accel_x * p.tick_dt;  // 30 mm/s per tick
  for (int k = 1; k <= 11; ++k) {
    const unsigned flags = pipe.step(Command{300.0, 0.0, 0.0}, &odo, &motor);
    EXPECT_NEAR(odo.x, std::fmin(300.0, k * per_tick), 1e-9) << "tick " << k;
    EXPECT_EQ((flags & cmdash::kMotionAccelBounded) != 0, k < 10) << "tick " << k;
  }
  // Stopping ramps down at the same rate.
  pipe.step(Command{}, &odo, &motor);
  EXPECT_NEAR(odo.x, 300.0 - per_tick, 1e-9);
}

TEST(Motion, AccelerationBoundKeepsTheDirectionOfTheChange) {
  const MotionParams p = fitted();
  bool bounded = false;
  // x could change by 30 per tick, a by 0.2: the turn limits the whole change to a tenth.
  const Command c = cmdash::bound_acceleration(Command{}, Command{300.0, 0.0, 2.0}, p, &bounded);
  EXPECT_TRUE(bounded);
  EXPECT_NEAR(c.a, 0.2, 1e-12);
  EXPECT_NEAR(c.x, 30.0, 1e-9);
  EXPECT_NEAR(c.x / c.a, 150.0, 1e-9);  // the requested curvature
}

TEST(Motion, OutputsStayWithinBothLimitsForAnyRequests) {
  const MotionParams p = fitted();
  MotionPipeline pipe;
  ASSERT_EQ(pipe.configure(p), MotionStatus::Ok);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(-900, 900), ua(-8, 8);
  Command prev, odo, motor;
  for (int k = 0; k < 5000; ++k) {
    const Command req{ux(rng), ux(rng), ua(rng)};
    pipe.step(req, &odo, &motor);
    ASSERT_TRUE(inside_speed_box(odo, p, 1e-9)) << "tick " << k;
    ASSERT_LE(std::fabs(odo.x - prev.x), p.accel_x * p.tick_dt + 1e-9);
    ASSERT_LE(std::fabs(odo.y - prev.y), p.accel_y * p.tick_dt + 1e-9);
    ASSERT_LE(std::fabs(odo.a - prev.a), p.accel_a * p.tick_dt + 1e-12);
    prev = odo;
  }
}

TEST(Motion, ConversionIsTheInverseOfTheWalkModel) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> us(0.7, 1.3), uk(-1e-3, 1e-3), uv(-400, 400), ua(-3, 3);
  for (int k = 0; k < 1000; ++k) {
    MotionParams p = fitted();
    p.scale_x = us(rng);
    p.scale_y = us(rng);
    p.scale_a = us(rng);
    p.strafe_turn = uk(rng);
    const Command m{uv(rng), uv(rng), ua(rng)};
    const Command back = cmdash::motor_to_motion(cmdash::motion_to_motor(m, p), p);
    ASSERT_NEAR(back.x, m.x, 1e-9);
    ASSERT_NEAR(back.y, m.y, 1e-9);
    ASSERT_NEAR(back.a, m.a, 1e-12);
  }
}

TEST(Motion, StrafingGetsTheTurnCancellingTerm) {
  MotionParams p = fitted();
  MotionPipeline pipe;
  ASSERT_EQ(pipe.configure(p), MotionStatus::Ok);
  pipe.reset(Command{0.0, 150.0, 0.0});
  Command odo, motor;
  pipe.step(Command{0.0, 150.0, 0.0}, &odo, &motor);
  EXPECT_DOUBLE_EQ(odo.y, 150.0);
  EXPECT_DOUBLE_EQ(odo.a, 0.0);
  EXPECT_NEAR(motor.y, 150.0 / p.scale_y, 1e-9);
  EXPECT_NEAR(motor.a, -p.strafe_turn * motor.y / p.scale_a, 1e-12);
  EXPECT_GT(motor.a, 0.0);  // strafe_turn < 0: the walk turns clockwise, so ask for counter-clockwise
}

TEST(Motion, NonFiniteRequestStopsThatAxis) {
  MotionPipeline pipe;
  ASSERT_EQ(pipe.configure(fitted()), MotionStatus::Ok);
  pipe.reset(Command{20.0, 10.0, 0.1});
  Command odo, motor;
  const unsigned flags = pipe.step(Command{std::numeric_limits<double>::quiet_NaN(), 10.0, 0.1}, &odo, &motor);
  EXPECT_NE(flags & cmdash::kMotionBadRequest, 0u);
  EXPECT_DOUBLE_EQ(odo.x, 0.0);
  EXPECT_DOUBLE_EQ(odo.y, 10.0);
  EXPECT_TRUE(std::isfinite(motor.a));
}

TEST(Motion, TableRoundTrip) {
  const MotionParams p = fitted();
  const auto buf = make_table(values_of(p));
  MotionParams got;
  TableStatus ts = TableStatus::BadMagic;
  ASSERT_EQ(cmdash::load_motion_params(buf.data(), buf.size(), &got, &ts), MotionStatus::Ok);
  EXPECT_EQ(ts, TableStatus::Ok);
  EXPECT_NEAR(got.scale_x, 0.9, 1e-6);
  EXPECT_NEAR(got.strafe_turn, -4e-4, 1e-9);
  EXPECT_NEAR(got.max_right, 220.0, 1e-4);
}

TEST(Motion, TableRefusals) {
  const MotionParams p = fitted();
  MotionParams out;
  out.scale_x = 123.0;  // a marker: refused loads must leave `out` untouched
  TableStatus ts;
  int bad = -1;

  auto buf = make_table(values_of(p));
  buf[0] = 'X';
  EXPECT_EQ(cmdash::load_motion_params(buf.data(), buf.size(), &out, &ts), MotionStatus::BadTable);
  EXPECT_EQ(ts, TableStatus::BadMagic);

  buf = make_table(values_of(p), 5);  // a kick table
  EXPECT_EQ(cmdash::load_motion_params(buf.data(), buf.size(), &out, &ts), MotionStatus::BadTable);
  EXPECT_EQ(ts, TableStatus::BadKind);

  buf = make_table(values_of(p));
  buf.pop_back();
  EXPECT_EQ(cmdash::load_motion_params(buf.data(), buf.size(), &out, &ts), MotionStatus::BadTable);
  EXPECT_EQ(ts, TableStatus::BadLength);

  buf = make_table(values_of(p));
  buf[cmdash::kTableHeaderSize + 9] ^= 0x40;
  EXPECT_EQ(cmdash::load_motion_params(buf.data(), buf.size(), &out, &ts), MotionStatus::BadTable);
  EXPECT_EQ(ts, TableStatus::BadChecksum);

  auto v = values_of(p);
  v.push_back(0.0);
  buf = make_table(v);
  EXPECT_EQ(cmdash::load_motion_params(buf.data(), buf.size(), &out, &ts), MotionStatus::BadSize);

  v = values_of(p);
  v[cmdash::kParamLayout] = 2.0;
  buf = make_table(v);
  EXPECT_EQ(cmdash::load_motion_params(buf.data(), buf.size(), &out, &ts, &bad), MotionStatus::BadLayout);

  v = values_of(p);
  v[cmdash::kParamScaleY] = std::numeric_limits<double>::quiet_NaN();
  buf = make_table(v);
  EXPECT_EQ(cmdash::load_motion_params(buf.data(), buf.size(), &out, &ts, &bad), MotionStatus::BadValue);
  EXPECT_EQ(bad, cmdash::kParamScaleY);
  EXPECT_STREQ(cmdash::motion_param_name(bad), "scale_y");

  v = values_of(p);
  v[cmdash::kParamMaxLeft] = -200.0;
  buf = make_table(v);
  EXPECT_EQ(cmdash::load_motion_params(buf.data(), buf.size(), &out, &ts, &bad), MotionStatus::BadValue);
  EXPECT_EQ(bad, cmdash::kParamMaxLeft);

  v = values_of(p);
  v[cmdash::kParamTickDt] = 0.0;
  buf = make_table(v);
  EXPECT_EQ(cmdash::load_motion_params(buf.data(), buf.size(), &out, &ts, &bad), MotionStatus::BadValue);
  EXPECT_EQ(bad, cmdash::kParamTickDt);

  EXPECT_EQ(cmdash::load_motion_params(buf.data(), 10, &out, &ts), MotionStatus::BadTable);
  EXPECT_EQ(ts, TableStatus::TooShort);
  EXPECT_DOUBLE_EQ(out.scale_x, 123.0);
}

TEST(Motion, RefusedConfigurationKeepsThePipeline) {
  MotionPipeline pipe;
  ASSERT_EQ(pipe.configure(fitted()), MotionStatus::Ok);
  MotionParams bad = fitted();
  bad.scale_a = 0.0;
  int idx = -1;
  EXPECT_EQ(pipe.configure(bad, &idx), MotionStatus::BadValue);
  EXPECT_EQ(idx, cmdash::kParamScaleA);
  EXPECT_DOUBLE_EQ(pipe.params.scale_a, 0.95);
}

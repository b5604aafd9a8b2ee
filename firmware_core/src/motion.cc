#include "cmdash/motion.h"

#include <cmath>
#include <cstring>

namespace cmdash {
namespace {

struct Range {
  double lo, hi;
};

// Physically sensible ranges; anything outside is a broken fit or a corrupted table, not a robot.
Range param_range(int i) {
  switch (i) {
    case kParamTickDt: return {1e-4, 1.0};
    case kParamAccelX:
    case kParamAccelY: return {1.0, 1e5};
    case kParamAccelA: return {1e-3, 1e3};
    case kParamMaxForward:
    case kParamMaxBackward:
    case kParamMaxLeft:
    case kParamMaxRight: return {1.0, 1e4};
    case kParamMaxTurnLeft:
    case kParamMaxTurnRight: return {1e-3, 50.0};
    case kParamScaleX:
    case kParamScaleY:
    case kParamScaleA: return {0.2, 5.0};
    case kParamStrafeTurn: return {-0.02, 0.02};
    default: return {0.0, 0.0};
  }
}

bool finite3(const Command& c) { return std::isfinite(c.x) && std::isfinite(c.y) && std::isfinite(c.a); }

// The largest factor in (0, 1] that brings |v| within `limit` (limit > 0).
double shrink(double v, double limit) {
  const double m = std::fabs(v);
  return m > limit ? limit / m : 1.0;
}

}  // namespace

const char* motion_param_name(int index) {
  switch (index) {
    case kParamLayout: return "layout";
    case kParamTickDt: return "tick_dt";
    case kParamAccelX: return "accel_x";
    case kParamAccelY: return "accel_y";
    case kParamAccelA: return "accel_theta";
    case kParamMaxForward: return "max_forward";
    case kParamMaxBackward: return "max_backward";
    case kParamMaxLeft: return "max_left";
    case kParamMaxRight: return "max_right";
    case kParamMaxTurnLeft: return "max_turn_left";
    case kParamMaxTurnRight: return "max_turn_right";
    case kParamScaleX: return "scale_x";
    case kParamScaleY: return "scale_y";
    case kParamScaleA: return "scale_theta";
    case kParamStrafeTurn: return "strafe_turn";
    default: return "unknown";
  }
}

const char* motion_status_name(MotionStatus s) {
  switch (s) {
    case MotionStatus::Ok: return "ok";
    case MotionStatus::BadTable: return "odometry table refused";
    case MotionStatus::BadSize: return "odometry table does not hold the expected number of parameters";
    case MotionStatus::BadLayout: return "unsupported odometry parameter layout";
    case MotionStatus::BadValue: return "odometry parameter not finite or out of range";
  }
  return "unknown status";
}

void MotionParams::to_array(double v[kMotionParamCount]) const {
  v[kParamLayout] = kOdometryLayout;
  v[kParamTickDt] = tick_dt;
  v[kParamAccelX] = accel_x;
  v[kParamAccelY] = accel_y;
  v[kParamAccelA] = accel_a;
  v[kParamMaxForward] = max_forward;
  v[kParamMaxBackward] = max_backward;
  v[kParamMaxLeft] = max_left;
  v[kParamMaxRight] = max_right;
  v[kParamMaxTurnLeft] = max_turn_left;
  v[kParamMaxTurnRight] = max_turn_right;
  v[kParamScaleX] = scale_x;
  v[kParamScaleY] = scale_y;
  v[kParamScaleA] = scale_a;
  v[kParamStrafeTurn] = strafe_turn;
}

MotionStatus check_motion_params(const MotionParams& p, int* bad_index) {
  double v[kMotionParamCount];
  p.to_array(v);
  for (int i = kParamTickDt; i < kMotionParamCount; ++i) {
    const Range r = param_range(i);
    if (!std::isfinite(v[i]) || v[i] < r.lo || v[i] > r.hi) {
      if (bad_index) *bad_index = i;
      return MotionStatus::BadValue;
    }
  }
  return MotionStatus::Ok;
}

MotionStatus motion_params_from_array(const double* v, std::size_t count, MotionParams* out, int* bad_index) {
  if (v == nullptr || count != static_cast<std::size_t>(kMotionParamCount)) return MotionStatus::BadSize;
  if (!std::isfinite(v[kParamLayout]) || v[kParamLayout] != kOdometryLayout) {
    if (bad_index) *bad_index = kParamLayout;
    return MotionStatus::BadLayout;
  }
  MotionParams p;
  p.tick_dt = v[kParamTickDt];
  p.accel_x = v[kParamAccelX];
  p.accel_y = v[kParamAccelY];
  p.accel_a = v[kParamAccelA];
  p.max_forward = v[kParamMaxForward];
  p.max_backward = v[kParamMaxBackward];
  p.max_left = v[kParamMaxLeft];
  p.max_right = v[kParamMaxRight];
  p.max_turn_left = v[kParamMaxTurnLeft];
  p.max_turn_right = v[kParamMaxTurnRight];
  p.scale_x = v[kParamScaleX];
  p.scale_y = v[kParamScaleY];
  p.scale_a = v[kParamScaleA];
  p.strafe_turn = v[kParamStrafeTurn];
  const MotionStatus s = check_motion_params(p, bad_index);
  if (s == MotionStatus::Ok && out) *out = p;
  return s;
}

MotionStatus load_motion_params(const std::uint8_t* buffer, std::size_t length, MotionParams* out,
                                TableStatus* table_status, int* bad_index) {
  TableHeader h;
  const std::uint8_t* payload = nullptr;
  const TableStatus ts = parse_table(buffer, length, TableKind::Odometry, &h, &payload);
  if (table_status) *table_status = ts;
  if (ts != TableStatus::Ok) return MotionStatus::BadTable;
  if (h.dims[0] != static_cast<std::uint32_t>(kMotionParamCount) || h.dims[1] != 1 || h.dims[2] != 1)
    return MotionStatus::BadSize;
  double v[kMotionParamCount];
  for (int i = 0; i < kMotionParamCount; ++i) {
    // Little-endian f32, read bytewise: the payload need not be aligned.
    std::uint32_t bits = 0;
    for (int k = 0; k < 4; ++k) bits |= static_cast<std::uint32_t>(payload[4 * i + k]) << (8 * k);
    float f;
    std::memcpy(&f, &bits, sizeof f);
    v[i] = static_cast<double>(f);
  }
  return motion_params_from_array(v, kMotionParamCount, out, bad_index);
}

Command clamp_speed(const Command& r, const MotionParams& p, bool* clamped) {
  double g = 1.0;
  g = std::fmin(g, shrink(r.x, r.x >= 0.0 ? p.max_forward : p.max_backward));
  g = std::fmin(g, shrink(r.y, r.y >= 0.0 ? p.max_left : p.max_right));
  g = std::fmin(g, shrink(r.a, r.a >= 0.0 ? p.max_turn_left : p.max_turn_right));
  if (clamped) *clamped = g < 1.0;
  if (g >= 1.0) return r;
  return Command{r.x * g, r.y * g, r.a * g};
}

Command bound_acceleration(const Command& prev, const Command& target, const MotionParams& p, bool* bounded) {
  const Command d{target.x - prev.x, target.y - prev.y, target.a - prev.a};
  double f = 1.0;
  f = std::fmin(f, shrink(d.x, p.accel_x * p.tick_dt));
  f = std::fmin(f, shrink(d.y, p.accel_y * p.tick_dt));
  f = std::fmin(f, shrink(d.a, p.accel_a * p.tick_dt));
  if (bounded) *bounded = f < 1.0;
  if (f >= 1.0) return target;
  return Command{prev.x + f * d.x, prev.y + f * d.y, prev.a + f * d.a};
}

Command motion_to_motor(const Command& m, const MotionParams& p) {
  Command c;
  c.x = m.x / p.scale_x;
  c.y = m.y / p.scale_y;
  c.a = (m.a - p.strafe_turn * c.y) / p.scale_a;
  return c;
}

Command motor_to_motion(const Command& c, const MotionParams& p) {
  return Command{p.scale_x * c.x, p.scale_y * c.y, p.scale_a * c.a + p.strafe_turn * c.y};
}

MotionStatus MotionPipeline::configure(const MotionParams& p, int* bad_index) {
  const MotionStatus s = check_motion_params(p, bad_index);
  if (s != MotionStatus::Ok) return s;
  params = p;
  last = Command{};
  return s;
}

unsigned MotionPipeline::step(const Command& request, Command* odometry_out, Command* motor_out) {
  unsigned flags = 0;
  Command r = request;
  if (!finite3(r)) {
    flags |= kMotionBadRequest;
    if (!std::isfinite(r.x)) r.x = 0.0;
    if (!std::isfinite(r.y)) r.y = 0.0;
    if (!std::isfinite(r.a)) r.a = 0.0;
  }
  bool clamped = false, bounded = false;
  const Command target = clamp_speed(r, params, &clamped);
  last = bound_acceleration(last, target, params, &bounded);
  if (clamped) flags |= kMotionSpeedClamped;
  if (bounded) flags |= kMotionAccelBounded;
  if (odometry_out) *odometry_out = last;
  if (motor_out) *motor_out = motion_to_motor(last, params);
  return flags;
}

}  // namespace cmdash

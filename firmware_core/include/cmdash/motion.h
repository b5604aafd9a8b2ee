// The onboard motion command pipeline (CMDash'05 report, section 6.3).
//
//   behaviour request (x, y, a)
//     -> clamp to the measured maximum speeds (direction kept)
//     -> bound the change per tick by the robot's physical accelerations (direction kept)
//     =  (x', y', a'): the motion the robot will really make; the localization integrates it as odometry
//     -> conversion with the fitted odometry parameters
//     =  (x'', y'', a''): the motor command handed to the walk engine, which produces (x', y', a'),
//        including the angular term that cancels the turn the walk makes while strafing.
//
// Units and frame: robot frame, x forward and y left in mm/s, a counter-clockwise in rad/s.
// The clamp is applied to the request before the acceleration bound (the order the report lists
// is the other way round): since the previous output is inside the speed box and the box is convex,
// the bounded output then satisfies both limits exactly; bounding first and clamping after would
// let a direction-keeping clamp change the other axes by more than the physical accelerations.
//
// The parameters come from the odometry table (TableKind::Odometry, f32, dims (kMotionParamCount, 1, 1))
// that `cmdash fit odometry` writes; docs/odometry.md gives the payload's order. The walk model they
// describe (what the robot does for a motor command m):
//   true x = scale_x * m.x,  true y = scale_y * m.y,  true a = scale_a * m.a + strafe_turn * m.y
// so the conversion is m.y = y'/scale_y, m.x = x'/scale_x, m.a = (a' - strafe_turn * m.y) / scale_a.
#pragma once
#include <cstddef>
#include <cstdint>

#include "cmdash/table.h"

namespace cmdash {

// A walk request, a motion or a motor command: mm/s, mm/s, rad/s in the robot frame.
struct Command {
  double x = 0.0;
  double y = 0.0;
  double a = 0.0;
};

// Index of each parameter in the odometry table's payload (layout version kOdometryLayout).
enum MotionParam : int {
  kParamLayout = 0,      // layout version of this payload, kOdometryLayout
  kParamTickDt,          // s, the period of step()
  kParamAccelX,          // mm/s^2, physical acceleration limit forward/backward
  kParamAccelY,          // mm/s^2, sideways
  kParamAccelA,          // rad/s^2, turning
  kParamMaxForward,      // mm/s, measured maximum speeds, all positive magnitudes
  kParamMaxBackward,     // mm/s
  kParamMaxLeft,         // mm/s
  kParamMaxRight,        // mm/s
  kParamMaxTurnLeft,     // rad/s
  kParamMaxTurnRight,    // rad/s
  kParamScaleX,          // true travel / commanded travel, forward axis
  kParamScaleY,          // sideways axis
  kParamScaleA,          // turning
  kParamStrafeTurn,      // rad/s of turn per mm/s of sideways motor command, counter-clockwise positive
  kMotionParamCount
};

constexpr int kOdometryLayout = 1;

const char* motion_param_name(int index);

struct MotionParams {
  double tick_dt = 1.0 / 30.0;
  double accel_x = 1000.0;
  double accel_y = 1000.0;
  double accel_a = 8.0;
  double max_forward = 400.0;
  double max_backward = 300.0;
  double max_left = 280.0;
  double max_right = 280.0;
  double max_turn_left = 3.0;
  double max_turn_right = 3.0;
  double scale_x = 1.0;
  double scale_y = 1.0;
  double scale_a = 1.0;
  double strafe_turn = 0.0;

  // The parameter vector in table order (values[kParamLayout] = kOdometryLayout).
  void to_array(double values[kMotionParamCount]) const;
};

enum class MotionStatus {
  Ok = 0,
  BadTable,    // the container was refused: see the TableStatus
  BadSize,     // the payload does not hold exactly kMotionParamCount values in one dimension
  BadLayout,   // the payload's layout version is not kOdometryLayout
  BadValue,    // a parameter is not finite or outside its physical range: see the index
};

const char* motion_status_name(MotionStatus s);

// Checks that every parameter is finite and physically sensible (positive times, accelerations and
// speeds; scales in [0.2, 5]; |strafe_turn| <= 0.02 rad/s per mm/s). On BadValue, `bad_index`
// (if given) is set to the MotionParam index of the first bad one.
MotionStatus check_motion_params(const MotionParams& p, int* bad_index = nullptr);

// Parameters from a value vector in table order; checked as above. `out` is untouched unless Ok.
MotionStatus motion_params_from_array(const double* values, std::size_t count, MotionParams* out,
                                      int* bad_index = nullptr);

// Parameters from an odometry table file's bytes. On BadTable, `table_status` says which check
// failed; on BadValue, `bad_index` names the parameter. `out` is untouched unless Ok.
MotionStatus load_motion_params(const std::uint8_t* buffer, std::size_t length, MotionParams* out,
                                TableStatus* table_status = nullptr, int* bad_index = nullptr);

// Flags step() returns: what it had to change in the request.
enum MotionFlags : unsigned {
  kMotionSpeedClamped = 1u,   // the request exceeded a measured maximum speed
  kMotionAccelBounded = 2u,   // the change from the last output exceeded a physical acceleration
  kMotionBadRequest = 4u,     // a request component was not finite; it was replaced by 0 (stop)
};

// The separate steps (pure functions), for tests and tools.
Command clamp_speed(const Command& request, const MotionParams& p, bool* clamped = nullptr);
Command bound_acceleration(const Command& previous, const Command& target, const MotionParams& p,
                           bool* bounded = nullptr);
Command motion_to_motor(const Command& motion, const MotionParams& p);
// The walk model: the motion a motor command produces (the inverse of motion_to_motor).
Command motor_to_motion(const Command& motor, const MotionParams& p);

// The pipeline with its state (the last output). Holds no buffers; step() allocates nothing.
struct MotionPipeline {
  MotionParams params;
  Command last;  // the previous (x', y', a')

  // Installs checked parameters and stops (last = 0). Refused parameters leave the pipeline as it was.
  MotionStatus configure(const MotionParams& p, int* bad_index = nullptr);
  void reset(const Command& current = Command{}) { last = current; }

  // One tick: `odometry_out` gets (x', y', a'), `motor_out` gets (x'', y'', a''). Returns MotionFlags.
  unsigned step(const Command& request, Command* odometry_out, Command* motor_out);
};

}  // namespace cmdash

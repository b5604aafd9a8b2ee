// What the camera does and does not see of a ball hypothesis: the five process-noise states of the
// CMDash'05 report's section 4.4, from the camera pose and the camera model (camera.h).
#pragma once

#include "cmdash/camera.h"

namespace cmdash {

enum class NoiseState : int {
  Visible = 1,       // a reading updated the hypothesis this frame
  Possession = 2,    // the ball is under the robot's chin and moves with it
  OutOfView = 3,     // the ball would not project into the image (or too small to be seen)
  Occluded = 4,      // in view, but a robot seen there stands between the camera and the ball
  InViewUnseen = 5,  // in view, nothing hides it, and it was not seen: the hypothesis is likely wrong
};

// A robot the camera saw this frame: inclusive pixel box and its ground distance (mm, robot frame).
struct SeenRobot {
  double u0 = 0, v0 = 0, u1 = 0, v1 = 0;
  double distance = 0;
  bool opponent = false;
};

struct BallViewParams {
  double ball_radius = 42.5;   // mm; the ball's centre is this high above the carpet
  double min_radius_px = 1.5;  // a ball that images smaller than this is not detectable: out of view
  double margin_px = 2.0;      // a centre this close to the border is only partly imaged: out of view
};

// Where the ball centre at robot-frame ground point (x, y) (mm) images: (u, v) and its radius in
// pixels. False when it is behind the camera.
bool ball_image(const Camera& cam, double x, double y, const BallViewParams& p, double* u, double* v,
                double* radius_px);

// Whether a ball at robot-frame ground point (x, y) would be imaged whole and large enough to be seen.
bool ball_in_view(const Camera& cam, double x, double y, const BallViewParams& p);

// The noise state of a hypothesis at robot-frame (x, y) that no reading updated this frame:
// OutOfView, Occluded (a seen robot's box contains the ball's image point and the robot is nearer
// than the ball) or InViewUnseen. (Visible and Possession are decided by the tracker, which knows
// the readings.)
NoiseState unseen_noise_state(const Camera& cam, double x, double y, const SeenRobot* robots, int n_robots,
                              const BallViewParams& p);

}  // namespace cmdash

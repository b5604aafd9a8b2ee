// The field model on the onboard side: what the localization matches percepts against (lines, corners
// by type, the centre circle, goal posts, beacons), field frame, mm and rad (docs/formats.md).
//
// The one source of these numbers is calib_data/field_2005.json: the Python side reads it
// (cmdash_tools/model/field.py) and hands it to the core (cmdash_tools/localize/field.py); field_2005()
// is the same field for the core's own tests and benchmarks, and a parity test checks the two agree.
#pragma once

namespace cmdash {

// Landmark colours of the field model (goal posts and beacon bands), as ints; the landmark stage has its
// own LandmarkColor (landmarks.h): one name per type, or a build with -flto reports an ODR violation.
enum FieldColor : int { kColorPink = 0, kColorYellow = 1, kColorSkyblue = 2 };

struct FieldSegment {
  float x1 = 0, y1 = 0, x2 = 0, y2 = 0;
};

struct FieldCorner {
  char type = 'L';   // 'L', 'T' or 'X'
  float x = 0, y = 0;
  float heading = 0;  // L: along the bisector of its arms; T: along the stem away from the bar; X: halfway line
};

struct FieldPost {
  int color = kColorYellow;  // the goal's colour
  float x = 0, y = 0;        // the middle of a side wall's front face at the carpet
};

struct FieldBeacon {
  int top = kColorPink, bottom = kColorYellow;  // band colours, top first
  float x = 0, y = 0;                           // its axis on the ground
};

struct FieldModel {
  static constexpr int kMaxSegments = 24;
  static constexpr int kMaxCorners = 32;
  static constexpr int kMaxPosts = 4;
  static constexpr int kMaxBeacons = 4;

  float line_width = 25.0f;
  float half_length = 2700.0f, half_width = 1800.0f;  // to the outer lines' centres
  float carpet_margin = 200.0f;
  float circle_radius = 180.0f;                       // centred on the centre spot
  int n_segments = 0;
  FieldSegment segments[kMaxSegments];
  int n_corners = 0;
  FieldCorner corners[kMaxCorners];
  int n_posts = 0;
  FieldPost posts[kMaxPosts];
  int n_beacons = 0;
  FieldBeacon beacons[kMaxBeacons];

  // Whether (x, y) is on the carpet (mm).
  bool on_carpet(double x, double y) const {
    return x >= -(half_length + carpet_margin) && x <= half_length + carpet_margin &&
           y >= -(half_width + carpet_margin) && y <= half_width + carpet_margin;
  }
};

// The 2005 Four-Legged League field (calib_data/field_2005.json).
FieldModel field_2005();

}  // namespace cmdash

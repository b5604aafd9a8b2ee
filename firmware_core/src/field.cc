#include "cmdash/field.h"

namespace cmdash {

FieldModel field_2005() {
  // calib_data/field_2005.json, value for value (tests/test_localization_binding.py checks it).
  FieldModel f;
  const float L = 2700.0f, W = 1800.0f, P = 2050.0f, PW = 650.0f;
  const FieldSegment segs[] = {
      {-L, W, L, W},     {-L, -W, L, -W},  {-L, -W, -L, W},  {L, -W, L, W},    {0, -W, 0, W},    {-P, -PW, -P, PW},
      {-L, PW, -P, PW},  {-L, -PW, -P, -PW}, {P, -PW, P, PW}, {P, PW, L, PW},   {P, -PW, L, -PW},
  };
  for (const auto& s : segs) f.segments[f.n_segments++] = s;
  const float q = 0.7853981633974483f, h = 1.5707963267948966f, pi = 3.141592653589793f;
  const FieldCorner corners[] = {
      {'L', L, W, -3 * q},  {'L', L, -W, 3 * q},   {'L', -L, W, -q},     {'L', -L, -W, q},
      {'T', 0, W, -h},      {'T', 0, -W, h},       {'T', -L, PW, 0},     {'T', -L, -PW, 0},
      {'T', L, PW, pi},     {'T', L, -PW, pi},     {'L', -P, PW, -3 * q}, {'L', -P, -PW, 3 * q},
      {'L', P, PW, -q},     {'L', P, -PW, q},      {'X', 0, 180.0f, h},  {'X', 0, -180.0f, h},
  };
  for (const auto& c : corners) f.corners[f.n_corners++] = c;
  const float gx = 2712.5f, gy = 410.0f;
  const FieldPost posts[] = {{kColorYellow, gx, gy}, {kColorYellow, gx, -gy}, {kColorSkyblue, -gx, gy},
                             {kColorSkyblue, -gx, -gy}};
  for (const auto& p : posts) f.posts[f.n_posts++] = p;
  const FieldBeacon beacons[] = {{kColorPink, kColorYellow, 1350.0f, 1950.0f},
                                 {kColorYellow, kColorPink, 1350.0f, -1950.0f},
                                 {kColorPink, kColorSkyblue, -1350.0f, 1950.0f},
                                 {kColorSkyblue, kColorPink, -1350.0f, -1950.0f}};
  for (const auto& b : beacons) f.beacons[f.n_beacons++] = b;
  return f;
}

}  // namespace cmdash

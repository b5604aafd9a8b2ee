#include "bindings.h"

NB_MODULE(_core, m) {
  m.doc() = "cmdash onboard core (firmware_core) binding: the per-frame code the robot runs.";
  cmdash_bind::bind_table(m);
  cmdash_bind::bind_camera(m);
  cmdash_bind::bind_correction(m);
  cmdash_bind::bind_segmentation(m);
  cmdash_bind::bind_lines(m);
  cmdash_bind::bind_robots(m);
  cmdash_bind::bind_motion(m);
  cmdash_bind::bind_localization(m);
}

"""World-model workflows around the core's world model (firmware_core/include/cmdash/world_model.h):
scenario synthesis (`synth`), tracking glue (`track`), scoring and reports (`evaluate`), and the kick
table fit (`kicks`). docs/worldmodel.md describes them."""

"""The field, the camera and the colour classes, loaded from `calib_data/`."""

from .camera import Camera, camera_pose, load_camera
from .classes import CANONICAL_CLASSES, CLASS_COLORS_RGB, class_index
from .field import Field, load_field

__all__ = ["Camera", "camera_pose", "load_camera", "Field", "load_field",
           "CANONICAL_CLASSES", "CLASS_COLORS_RGB", "class_index"]

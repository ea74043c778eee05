#include "source_options.h"

#include <cmath>
#include <string>

#include "egoexo/common/error.h"
#include "egoexo/renderer/procedural_rov.h"

namespace egoexo::server {

Isometry3 CameraMount::T_body_cam() const {
  return NoseCameraMount(position_body_m, tilt_down_deg);
}

void CameraMount::Check() const {
  if (!position_body_m.allFinite() || position_body_m.norm() > 10)
    throw InputError("the camera mount's position must be finite, within 10 m of the body origin");
  if (!(tilt_down_deg >= -90 && tilt_down_deg <= 90))
    throw InputError("the camera mount's tilt must be within [-90, 90] degrees, got " +
                     std::to_string(tilt_down_deg));
}

void SourceOptions::Check() const {
  mount.Check();
  if (camera_quality < 1 || camera_quality > 100) throw InputError("camera JPEG quality: 1-100");
  buffer.Check();
  ground_options.Check();
}

}  // namespace egoexo::server

// A recorded dive read from an MCAP file (--replay FILE.mcap, issue 25): ours (egoexo-export,
// --record-mcap) or another system's that follows the same conventions (proto/MCAP.md "Replay").
// Channels are recognised by their schema name, JSON encoded:
//   foxglove.CompressedImage   the camera's JPEG frames (the channel on /camera/image if there
//                              are several)
//   foxglove.CameraCalibration the camera (required: the views need its intrinsics)
//   foxglove.FrameTransform(s) world -> base_link and base_link -> camera, or world -> camera:
//                              each frame's pose, the nearest within 0.1 s (else no pose)
//   egoexo.Frame               our frames.csv line per frame, exactly (preferred over /tf)
//   foxglove.SceneUpdate on /ground/tiles, with egoexo.GroundTexture: the fused tiles
//   egoexo.GroundMetrics       the ground metrics per keyframe
// Other channels are skipped and named in Recording::notes. A channel of a read schema with
// another encoding (protobuf, CDR) is an error, as are a damaged file (a failed CRC), a frame that
// is not a JPEG of the calibration's size, and a file with no frames. A file cut off (no data end
// record) replays its complete frames, said in the notes.
//
// Threading: the Recording's McapReader is for one thread at a time (the replay's).
#pragma once

#include <string>

#include "egoexo/common/transform.h"
#include "recording.h"

namespace egoexo::server {

// `T_body_cam`: the camera's mount, for a file whose transforms give the camera but not the
// vehicle (or the vehicle but not the camera). Throws InputError naming the file and the problem.
Recording ReadMcapRecording(const std::string& path, const Isometry3& T_body_cam);

// The JPEG of `frame`, read again from the MCAP (the replay loads frames lazily).
Expected<std::string> McapFrameJpeg(const Recording& recording, const RecordedFrame& frame);

}  // namespace egoexo::server

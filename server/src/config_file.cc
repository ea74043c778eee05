#include "config_file.h"

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <set>

#include "egoexo/common/error.h"

namespace egoexo::server {
namespace {

using nlohmann::json;

void RejectUnknown(const json& object, const std::set<std::string>& known, const std::string& where,
                   const std::string& path) {
  for (const auto& [key, value] : object.items()) {
    if (!known.count(key)) {
      std::string list;
      for (const auto& k : known) list += (list.empty() ? "" : ", ") + k;
      throw InputError(path + ": unknown key '" + where + key + "' (known: " + list + ")");
    }
  }
}

double Number(const json& j, const std::string& key, const std::string& path) {
  if (!j.is_number()) throw InputError(path + ": '" + key + "' must be a number");
  return j.get<double>();
}

Eigen::Vector3d Vector3(const json& j, const std::string& key, const std::string& path) {
  if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() ||
      !j[2].is_number()) {
    throw InputError(path + ": '" + key + "' must be an array of 3 numbers");
  }
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

}  // namespace

void ApplyConfigFile(const std::string& path, ServerOptions* o) {
  // A folder, a device or a huge file is a mistake to name, not something to read (issue 22: a
  // folder ended the server with an uncaught std::ios_base::failure).
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::exists(status))
    throw InputError("config file '" + path + "' does not exist");
  if (!std::filesystem::is_regular_file(status))
    throw InputError("config file '" + path + "' is not a file");
  if (std::filesystem::file_size(path, ec) > (1u << 20))
    throw InputError("config file '" + path + "' is over 1 MiB: not a config file");
  std::ifstream in(path);
  if (!in) throw InputError("cannot open config file '" + path + "'");
  json root = json::parse(in, nullptr, /*allow_exceptions=*/false, /*ignore_comments=*/true);
  if (root.is_discarded()) throw InputError(path + ": not valid JSON");
  if (!root.is_object()) throw InputError(path + ": must be a JSON object");
  RejectUnknown(root, {"rov", "buffer", "ground"}, "", path);
  if (root.contains("rov")) {
    const json& rov = root["rov"];
    if (!rov.is_object()) throw InputError(path + ": 'rov' must be an object");
    RejectUnknown(
        rov,
        {"model", "scale", "rotate_deg", "points", "camera_position_m", "camera_tilt_down_deg"},
        "rov.", path);
    if (rov.contains("model")) {
      if (!rov["model"].is_string()) throw InputError(path + ": 'rov.model' must be a file name");
      // Relative to the config file, as users expect of a file that names other files.
      std::filesystem::path model = rov["model"].get<std::string>();
      if (model.is_relative()) model = std::filesystem::path(path).parent_path() / model;
      o->rov_model = model.string();
    }
    if (rov.contains("points")) {
      if (!rov["points"].is_number_unsigned() || rov["points"].get<uint64_t>() > 1000000) {
        throw InputError(path + ": 'rov.points' must be an integer within [0, 1000000]");
      }
      o->rov_points = rov["points"].get<int>();
    }
    if (rov.contains("scale")) o->rov_file.scale = Number(rov["scale"], "rov.scale", path);
    if (rov.contains("rotate_deg"))
      o->rov_file.rotate_deg = Vector3(rov["rotate_deg"], "rov.rotate_deg", path);
    auto& camera = o->source.mount;
    if (rov.contains("camera_position_m")) {
      camera.position_body_m = Vector3(rov["camera_position_m"], "rov.camera_position_m", path);
    }
    if (rov.contains("camera_tilt_down_deg")) {
      camera.tilt_down_deg = Number(rov["camera_tilt_down_deg"], "rov.camera_tilt_down_deg", path);
    }
  }
  if (root.contains("buffer")) {
    const json& b = root["buffer"];
    if (!b.is_object()) throw InputError(path + ": 'buffer' must be an object");
    RejectUnknown(b, {"frames", "min_translation", "min_rotation_deg"}, "buffer.", path);
    auto& buffer = o->source.buffer;
    if (b.contains("frames")) {
      if (!b["frames"].is_number_unsigned())
        throw InputError(path + ": 'buffer.frames' must be a positive integer");
      buffer.capacity = b["frames"].get<size_t>();
    }
    if (b.contains("min_translation"))
      buffer.min_translation = Number(b["min_translation"], "buffer.min_translation", path);
    if (b.contains("min_rotation_deg"))
      buffer.min_rotation_deg = Number(b["min_rotation_deg"], "buffer.min_rotation_deg", path);
  }
  if (root.contains("ground")) {
    // {"every_s": 0.5, "plane.inlier_threshold_u": 0.1, ...}: the names of ground::SetOption.
    const json& g = root["ground"];
    if (!g.is_object()) throw InputError(path + ": 'ground' must be an object");
    for (const auto& [key, value] : g.items()) {
      if (key == "every_s") {
        o->demo_options.ground_every_s = Number(value, "ground.every_s", path);
        continue;
      }
      if (!value.is_number()) throw InputError(path + ": 'ground." + key + "' must be a number");
      try {
        ground::SetOption(&o->source.ground_options, key, value.dump());
      } catch (const InputError& e) {
        throw InputError(path + ": " + e.what());
      }
    }
  }
}

}  // namespace egoexo::server

#include "egoexo/slam/external_poses.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>

#include "egoexo/common/error.h"

namespace egoexo::slam {
namespace {

// PLY scalar types by both of their names; the size in bytes of each.
int ScalarSize(const std::string& type) {
  if (type == "char" || type == "uchar" || type == "int8" || type == "uint8") return 1;
  if (type == "short" || type == "ushort" || type == "int16" || type == "uint16") return 2;
  if (type == "int" || type == "uint" || type == "int32" || type == "uint32") return 4;
  if (type == "float" || type == "float32") return 4;
  if (type == "double" || type == "float64") return 8;
  return 0;
}

struct PlyProperty {
  std::string name;
  std::string type;        // scalar type, or the item type of a list
  std::string count_type;  // non-empty for a list property
};

struct PlyElement {
  std::string name;
  size_t count = 0;
  std::vector<PlyProperty> properties;
};

// A little-endian scalar at `p` as a double.
double ReadScalar(const char* p, const std::string& type) {
  static_assert(std::endian::native == std::endian::little,
                "binary_little_endian PLY reading assumes a little-endian host");
  const auto get = [p](auto v) {
    std::memcpy(&v, p, sizeof(v));
    return static_cast<double>(v);
  };
  if (type == "char" || type == "int8") return get(int8_t{});
  if (type == "uchar" || type == "uint8") return get(uint8_t{});
  if (type == "short" || type == "int16") return get(int16_t{});
  if (type == "ushort" || type == "uint16") return get(uint16_t{});
  if (type == "int" || type == "int32") return get(int32_t{});
  if (type == "uint" || type == "uint32") return get(uint32_t{});
  if (type == "float" || type == "float32") return get(float{});
  return get(double{});
}

}  // namespace

std::vector<Eigen::Vector3d> ReadPlyPoints(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError("cannot open point cloud '" + path + "'");
  std::ostringstream buffer;
  buffer << in.rdbuf();
  const std::string data = buffer.str();
  const auto fail = [&path](const std::string& problem) {
    return InputError("point cloud '" + path + "': " + problem);
  };

  // Header: text lines up to "end_header".
  size_t pos = 0;
  int line_number = 0;
  const auto next_line = [&](std::string* line) {
    if (pos >= data.size()) return false;
    size_t eol = data.find('\n', pos);
    if (eol == std::string::npos) eol = data.size();
    *line = data.substr(pos, eol - pos);
    if (!line->empty() && line->back() == '\r') line->pop_back();
    pos = std::min(data.size(), eol + 1);
    ++line_number;
    return true;
  };
  std::string line;
  if (!next_line(&line) || line != "ply") throw fail("not a PLY file (no 'ply' first line)");
  std::string format;
  std::vector<PlyElement> elements;
  bool header_ended = false;
  while (next_line(&line)) {
    std::istringstream words(line);
    std::string keyword;
    words >> keyword;
    const std::string where = "header line " + std::to_string(line_number) + " ";
    if (keyword.empty() || keyword == "comment" || keyword == "obj_info") continue;
    if (keyword == "end_header") {
      header_ended = true;
      break;
    }
    if (keyword == "format") {
      std::string version;
      words >> format >> version;
      if (format != "ascii" && format != "binary_little_endian") {
        throw fail(where + "format '" + format +
                   "' is not supported (ascii or binary_little_endian only)");
      }
    } else if (keyword == "element") {
      PlyElement element;
      long long count = -1;
      if (!(words >> element.name >> count) || count < 0) {
        throw fail(where + "expected 'element NAME COUNT'");
      }
      element.count = static_cast<size_t>(count);
      elements.push_back(element);
    } else if (keyword == "property") {
      if (elements.empty()) throw fail(where + "property before any element");
      PlyProperty property;
      std::string type;
      words >> type;
      if (type == "list") {
        words >> property.count_type >> property.type >> property.name;
        if (ScalarSize(property.count_type) == 0 || ScalarSize(property.type) == 0 ||
            property.name.empty()) {
          throw fail(where + "expected 'property list COUNT_TYPE ITEM_TYPE NAME'");
        }
      } else {
        property.type = type;
        words >> property.name;
        if (ScalarSize(type) == 0 || property.name.empty()) {
          throw fail(where + "expected 'property TYPE NAME' with a PLY scalar type");
        }
      }
      elements.back().properties.push_back(property);
    } else {
      throw fail(where + "unknown keyword '" + keyword + "'");
    }
  }
  if (!header_ended) throw fail("the header has no 'end_header'");
  if (format.empty()) throw fail("the header has no 'format' line");

  const auto vertex_it = std::find_if(elements.begin(), elements.end(),
                                      [](const PlyElement& e) { return e.name == "vertex"; });
  if (vertex_it == elements.end()) throw fail("no 'vertex' element");
  int xyz_index[3] = {-1, -1, -1};
  for (size_t i = 0; i < vertex_it->properties.size(); ++i) {
    const PlyProperty& property = vertex_it->properties[i];
    for (int axis = 0; axis < 3; ++axis) {
      if (property.name != std::string(1, "xyz"[axis])) continue;
      if (!property.count_type.empty() ||
          (property.type != "float" && property.type != "float32" && property.type != "double" &&
           property.type != "float64")) {
        throw fail("vertex property '" + property.name + "' must be float or double");
      }
      xyz_index[axis] = static_cast<int>(i);
    }
  }
  if (xyz_index[0] < 0 || xyz_index[1] < 0 || xyz_index[2] < 0) {
    throw fail("the vertex element lacks one of x, y, z");
  }

  std::vector<Eigen::Vector3d> points;
  // Each vertex takes at least 2 bytes (ASCII "0 ") or its binary size: a header that claims
  // more vertices than the file can hold is rejected before anything is allocated.
  const size_t remaining = data.size() - pos;
  if (format == "ascii") {
    // Elements before "vertex" are skipped line by line (one line per item in ASCII PLY).
    for (auto it = elements.begin(); it != vertex_it; ++it) {
      for (size_t k = 0; k < it->count; ++k) {
        if (!next_line(&line)) throw fail("the file ends inside element '" + it->name + "'");
      }
    }
    if (vertex_it->count > remaining / 2 + 1) {
      throw fail("the header claims " + std::to_string(vertex_it->count) +
                 " vertices, more than the file holds");
    }
    points.reserve(vertex_it->count);
    for (size_t k = 0; k < vertex_it->count; ++k) {
      if (!next_line(&line)) {
        throw fail("the file ends after " + std::to_string(k) + " of " +
                   std::to_string(vertex_it->count) + " vertices");
      }
      std::istringstream values(line);
      Eigen::Vector3d p;
      for (size_t i = 0; i < vertex_it->properties.size(); ++i) {
        const PlyProperty& property = vertex_it->properties[i];
        double v = 0;
        if (!property.count_type.empty()) {
          long long n = 0;
          bool ok = static_cast<bool>(values >> n) && n >= 0;
          for (long long j = 0; ok && j < n; ++j) ok = static_cast<bool>(values >> v);
          if (ok) continue;
        }
        if (!property.count_type.empty() || !(values >> v)) {
          throw fail("line " + std::to_string(line_number) + ": expected " +
                     std::to_string(vertex_it->properties.size()) + " numbers per vertex");
        }
        for (int axis = 0; axis < 3; ++axis) {
          if (xyz_index[axis] == static_cast<int>(i)) p[axis] = v;
        }
      }
      if (!p.allFinite()) {
        throw fail("line " + std::to_string(line_number) + ": vertex is not finite");
      }
      points.push_back(p);
    }
    return points;
  }

  // binary_little_endian: walk the bytes, element by element.
  const auto need = [&](size_t bytes, const std::string& what) {
    if (data.size() - pos < bytes) throw fail("the file ends inside " + what);
  };
  const auto skip_element_item = [&](const PlyElement& element) {
    for (const PlyProperty& property : element.properties) {
      if (property.count_type.empty()) {
        need(ScalarSize(property.type), "element '" + element.name + "'");
        pos += ScalarSize(property.type);
      } else {
        need(ScalarSize(property.count_type), "element '" + element.name + "'");
        const double n = ReadScalar(data.data() + pos, property.count_type);
        pos += ScalarSize(property.count_type);
        if (!(n >= 0)) throw fail("negative list length in element '" + element.name + "'");
        const size_t bytes = static_cast<size_t>(n) * ScalarSize(property.type);
        need(bytes, "element '" + element.name + "'");
        pos += bytes;
      }
    }
  };
  for (auto it = elements.begin(); it != vertex_it; ++it) {
    for (size_t k = 0; k < it->count; ++k) skip_element_item(*it);
  }
  size_t min_vertex_bytes = 0;
  for (const PlyProperty& property : vertex_it->properties) {
    min_vertex_bytes +=
        ScalarSize(property.count_type.empty() ? property.type : property.count_type);
  }
  if (vertex_it->count > (data.size() - pos) / min_vertex_bytes) {
    throw fail("the header claims " + std::to_string(vertex_it->count) +
               " vertices, more than the file holds");
  }
  points.reserve(vertex_it->count);
  for (size_t k = 0; k < vertex_it->count; ++k) {
    Eigen::Vector3d p;
    for (size_t i = 0; i < vertex_it->properties.size(); ++i) {
      const PlyProperty& property = vertex_it->properties[i];
      if (!property.count_type.empty()) {
        need(ScalarSize(property.count_type), "the vertices");
        const double n = ReadScalar(data.data() + pos, property.count_type);
        pos += ScalarSize(property.count_type);
        if (!(n >= 0)) throw fail("negative list length in the vertices");
        const size_t bytes = static_cast<size_t>(n) * ScalarSize(property.type);
        need(bytes, "the vertices");
        pos += bytes;
        continue;
      }
      need(ScalarSize(property.type), "vertex " + std::to_string(k));
      const double v = ReadScalar(data.data() + pos, property.type);
      pos += ScalarSize(property.type);
      for (int axis = 0; axis < 3; ++axis) {
        if (xyz_index[axis] == static_cast<int>(i)) p[axis] = v;
      }
    }
    if (!p.allFinite()) throw fail("vertex " + std::to_string(k) + " is not finite");
    points.push_back(p);
  }
  return points;
}

ExternalPoses ExternalPoses::Load(const std::string& tum_path, const std::string& ply_path) {
  ExternalPoses result;
  result.poses_ = ReadTumTrajectory(tum_path);
  if (result.poses_.empty()) throw InputError("trajectory '" + tum_path + "' has no poses");
  if (!ply_path.empty()) result.points_world_ = ReadPlyPoints(ply_path);
  return result;
}

std::optional<Isometry3> ExternalPoses::PoseAt(double t_s, double max_dt_s) const {
  if (poses_.empty() || !std::isfinite(t_s)) return std::nullopt;
  // poses_ is sorted by time (ReadTumTrajectory insists): the nearest is at or before the first
  // pose not earlier than t_s.
  const auto after = std::lower_bound(poses_.begin(), poses_.end(), t_s,
                                      [](const StampedPose& p, double t) { return p.t_s < t; });
  auto best = poses_.end();
  if (after != poses_.end()) best = after;
  if (after != poses_.begin()) {
    const auto before = std::prev(after);
    if (best == poses_.end() || t_s - before->t_s < best->t_s - t_s) best = before;
  }
  if (best == poses_.end() || std::abs(best->t_s - t_s) > max_dt_s) return std::nullopt;
  return best->T_world_cam;
}

}  // namespace egoexo::slam

#pragma once
// The vertices of a collision mesh file (STL, binary or ASCII; Wavefront OBJ), for the soles a
// mapping draft reads from a foot's shapes (init_map/sole_guess.hpp), and where a URDF's
// `package://` or relative file name points. Only the vertices are kept: what touches the
// ground is outlined by them.

#include <cctype>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include "retarget/core/error.hpp"
#include "retarget/lie/so3.hpp"

namespace retarget::detail {

/// The vertices of an STL or OBJ file (by its extension, case-insensitive). Throws naming the
/// file when it cannot be read or is not such a mesh.
inline std::vector<Vector3> readMeshVertices(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw Error(path.string() + ": cannot open mesh file");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::string ext = path.extension().string();
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  std::vector<Vector3> vertices;
  const auto finite = [&](const Vector3& v) {
    if (!v.allFinite()) throw Error(path.string() + ": a vertex is not finite");
    vertices.push_back(v);
  };
  if (ext == ".stl") {
    // Binary: an 80-byte header, a uint32 triangle count, 50 bytes per triangle (normal, three
    // vertices as little-endian floats, a 2-byte attribute). ASCII starts with "solid" too,
    // so the size decides.
    std::uint32_t count = 0;
    if (bytes.size() >= 84) std::memcpy(&count, bytes.data() + 80, 4);
    if (bytes.size() >= 84 && bytes.size() == 84 + 50 * std::size_t(count)) {
      vertices.reserve(3 * std::size_t(count));
      for (std::size_t t = 0; t < count; ++t)
        for (int v = 0; v < 3; ++v) {
          float xyz[3];
          std::memcpy(xyz, bytes.data() + 84 + 50 * t + 12 + 12 * std::size_t(v), 12);
          finite(Vector3(xyz[0], xyz[1], xyz[2]));
        }
      return vertices;
    }
    std::istringstream text(bytes);
    std::string word;
    while (text >> word)
      if (word == "vertex") {
        Vector3 v;
        if (!(text >> v.x() >> v.y() >> v.z()))
          throw Error(path.string() + ": an ASCII STL 'vertex' without three numbers");
        finite(v);
      }
    if (vertices.empty()) throw Error(path.string() + ": not an STL mesh (no vertex)");
    return vertices;
  }
  if (ext == ".obj") {
    std::istringstream text(bytes);
    std::string line;
    while (std::getline(text, line)) {
      if (line.size() < 2 || line[0] != 'v' || (line[1] != ' ' && line[1] != '\t')) continue;
      std::istringstream numbers(line.substr(2));
      Vector3 v;
      if (!(numbers >> v.x() >> v.y() >> v.z()))
        throw Error(path.string() + ": an OBJ 'v' line without three numbers");
      finite(v);
    }
    if (vertices.empty()) throw Error(path.string() + ": not an OBJ mesh (no vertex)");
    return vertices;
  }
  throw Error(path.string() + ": mesh format '" + ext + "' is not read (STL and OBJ are)");
}

/// Where a URDF's mesh file name points, from the URDF's directory: a relative name beside it,
/// `file://` as given, `package://NAME/REST` in the nearest directory above it called NAME (or
/// holding NAME/REST). Empty when the file is not there.
inline std::filesystem::path resolveMeshFile(const std::string& name,
                                             const std::filesystem::path& urdfDirectory) {
  namespace fs = std::filesystem;
  std::error_code ec;
  const auto exists = [&](const fs::path& p) { return fs::is_regular_file(p, ec); };
  if (name.rfind("file://", 0) == 0) {
    const fs::path p = name.substr(7);
    return exists(p) ? p : fs::path();
  }
  if (urdfDirectory.empty()) return {};
  if (name.rfind("package://", 0) == 0) {
    const std::string rest = name.substr(10);
    const std::size_t slash = rest.find('/');
    if (slash == std::string::npos) return {};
    const std::string package = rest.substr(0, slash), inside = rest.substr(slash + 1);
    fs::path dir = fs::absolute(urdfDirectory, ec);
    for (int up = 0; up < 6 && !dir.empty(); ++up, dir = dir.parent_path()) {
      if (dir.filename() == package && exists(dir / inside)) return dir / inside;
      if (exists(dir / package / inside)) return dir / package / inside;
      if (dir == dir.parent_path()) break;
    }
    return {};
  }
  const fs::path p = fs::path(name).is_absolute() ? fs::path(name) : urdfDirectory / name;
  return exists(p) ? p : fs::path();
}

}  // namespace retarget::detail

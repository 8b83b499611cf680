#include "fusemap/io/ply.h"

#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include "fusemap/core/error.h"
#include "xyzi_records.h"

namespace fusemap {

void WritePlyBinary(const std::string& path, const std::vector<LidarPoint>& points) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw InputError(path, 0, "cannot open PLY file for writing");
  out << "ply\nformat binary_little_endian 1.0\nelement vertex " << points.size()
      << "\nproperty float x\nproperty float y\nproperty float z\nproperty float intensity\n"
      << "end_header\n";
  detail::WriteXyziFloat32(out, points, path);
}

namespace {
int PlyTypeSize(const std::string& t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32")
    return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}
}  // namespace

LidarScan ReadPly(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open PLY file");
  std::string line;
  int line_no = 0;
  if (!std::getline(in, line) || line.rfind("ply", 0) != 0) {
    throw InputError(path, 1, "not a PLY file (no 'ply' magic)");
  }
  ++line_no;
  std::string format;
  size_t n = 0;
  bool in_vertex = false;
  struct Prop {
    std::string name;
    int size;
    bool is_float;
  };
  std::vector<Prop> props;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ss(line);
    std::string key;
    ss >> key;
    if (key == "format") {
      ss >> format;
    } else if (key == "element") {
      std::string name;
      ss >> name;
      in_vertex = name == "vertex";
      if (in_vertex)
        ss >> n;
      else if (n == 0)
        throw InputError(path, line_no, "PLY element before 'vertex' unsupported");
    } else if (key == "property" && in_vertex) {
      std::string type, name;
      ss >> type >> name;
      if (type == "list") throw InputError(path, line_no, "PLY vertex list property unsupported");
      const int size = PlyTypeSize(type);
      if (size == 0) throw InputError(path, line_no, "PLY property type '" + type + "' unknown");
      props.push_back({name, size, type == "float" || type == "float32"});
    } else if (key == "end_header") {
      break;
    }
  }
  if (format != "binary_little_endian" && format != "ascii") {
    throw InputError(path, 0, "PLY format '" + format + "' unsupported");
  }
  int ix = -1, iy = -1, iz = -1, ii = -1;
  size_t record = 0;
  std::vector<size_t> off(props.size());
  for (size_t k = 0; k < props.size(); ++k) {
    off[k] = record;
    record += static_cast<size_t>(props[k].size);
    const int idx = static_cast<int>(k);
    if (props[k].name == "x") ix = idx;
    if (props[k].name == "y") iy = idx;
    if (props[k].name == "z") iz = idx;
    if (props[k].name == "intensity") ii = idx;
  }
  if (ix < 0 || iy < 0 || iz < 0) throw InputError(path, 0, "PLY vertex has no x/y/z");
  for (int idx : {ix, iy, iz, ii}) {
    if (idx >= 0 && !props[static_cast<size_t>(idx)].is_float) {
      throw InputError(
          path, 0, "PLY property '" + props[static_cast<size_t>(idx)].name + "' is not float32");
    }
  }
  // Refused before anything is allocated: more vertices than the rest of the file can hold
  // (`record` bytes each in binary, a character per value in ascii).
  const uint64_t remaining = detail::RemainingBytes(in);
  size_t least = 0;
  if (__builtin_mul_overflow(n, format == "ascii" ? props.size() : record, &least) ||
      least > remaining) {
    throw InputError(path, line_no,
                     "PLY declares " + std::to_string(n) + " vertices, more than the " +
                         std::to_string(remaining) + " bytes after the header hold");
  }
  // A vertex with a coordinate or intensity that is not a finite float is refused, naming it.
  const auto check = [&](size_t k, const LidarPoint& p) {
    if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z) &&
          std::isfinite(p.intensity))) {
      throw InputError(
          path, 0,
          "PLY vertex " + std::to_string(k) + " has a non-finite value (or one beyond float)");
    }
  };
  LidarScan scan;
  scan.points.resize(n);
  if (format == "ascii") {
    for (size_t k = 0; k < n; ++k) {
      if (!std::getline(in, line)) throw InputError(path, line_no, "PLY body truncated");
      ++line_no;
      std::istringstream ss(line);
      std::vector<double> v(props.size());
      for (auto& x : v) {
        if (!(ss >> x)) throw InputError(path, line_no, "PLY vertex has too few values");
      }
      auto& p = scan.points[k];
      p.x = static_cast<float>(v[static_cast<size_t>(ix)]);
      p.y = static_cast<float>(v[static_cast<size_t>(iy)]);
      p.z = static_cast<float>(v[static_cast<size_t>(iz)]);
      if (ii >= 0) p.intensity = static_cast<float>(v[static_cast<size_t>(ii)]);
      check(k, p);
    }
    return scan;
  }
  std::vector<unsigned char> body(n * record);
  in.read(reinterpret_cast<char*>(body.data()), static_cast<std::streamsize>(body.size()));
  if (static_cast<size_t>(in.gcount()) != body.size()) {
    throw InputError(path, 0,
                     "PLY body truncated: expected " + std::to_string(body.size()) +
                         " bytes, got " + std::to_string(in.gcount()));
  }
  auto getf = [&](size_t k, int idx) {
    float v;
    std::memcpy(&v, body.data() + k * record + off[static_cast<size_t>(idx)], 4);
    return v;
  };
  for (size_t k = 0; k < n; ++k) {
    auto& p = scan.points[k];
    p.x = getf(k, ix);
    p.y = getf(k, iy);
    p.z = getf(k, iz);
    if (ii >= 0) p.intensity = getf(k, ii);
    check(k, p);
  }
  return scan;
}

}  // namespace fusemap

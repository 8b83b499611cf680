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

struct PlyProp {
  std::string name;
  int size;
  bool is_float;
};

// What the header declares: the format, the vertex count and properties, and where the x, y, z
// and intensity properties sit in a binary record.
struct PlyHeader {
  std::string format;
  size_t n = 0;
  std::vector<PlyProp> props;
  std::vector<size_t> off;
  size_t record = 0;
  int ix = -1, iy = -1, iz = -1, ii = -1;
};

// Reads the header lines up to end_header; *line_no is left at that line.
PlyHeader ParsePlyHeader(std::istream& in, const std::string& path, int* line_no) {
  std::string line;
  if (!std::getline(in, line) || line.rfind("ply", 0) != 0) {
    throw InputError(path, 1, "not a PLY file (no 'ply' magic)");
  }
  ++*line_no;
  PlyHeader h;
  bool in_vertex = false;
  while (std::getline(in, line)) {
    ++*line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream ss(line);
    std::string key;
    ss >> key;
    if (key == "format") {
      ss >> h.format;
    } else if (key == "element") {
      std::string name;
      ss >> name;
      in_vertex = name == "vertex";
      if (in_vertex)
        ss >> h.n;
      else if (h.n == 0)
        throw InputError(path, *line_no, "PLY element before 'vertex' unsupported");
    } else if (key == "property" && in_vertex) {
      std::string type, name;
      ss >> type >> name;
      if (type == "list") throw InputError(path, *line_no, "PLY vertex list property unsupported");
      const int size = PlyTypeSize(type);
      if (size == 0) throw InputError(path, *line_no, "PLY property type '" + type + "' unknown");
      h.props.push_back({name, size, type == "float" || type == "float32"});
    } else if (key == "end_header") {
      break;
    }
  }
  return h;
}

// A supported format, x/y/z present, the point properties float32.
void LocateProperties(PlyHeader* header, const std::string& path) {
  PlyHeader& h = *header;
  if (h.format != "binary_little_endian" && h.format != "ascii") {
    throw InputError(path, 0, "PLY format '" + h.format + "' unsupported");
  }
  h.off.resize(h.props.size());
  for (size_t k = 0; k < h.props.size(); ++k) {
    h.off[k] = h.record;
    h.record += static_cast<size_t>(h.props[k].size);
    const int idx = static_cast<int>(k);
    if (h.props[k].name == "x") h.ix = idx;
    if (h.props[k].name == "y") h.iy = idx;
    if (h.props[k].name == "z") h.iz = idx;
    if (h.props[k].name == "intensity") h.ii = idx;
  }
  if (h.ix < 0 || h.iy < 0 || h.iz < 0) throw InputError(path, 0, "PLY vertex has no x/y/z");
  for (int idx : {h.ix, h.iy, h.iz, h.ii}) {
    if (idx >= 0 && !h.props[static_cast<size_t>(idx)].is_float) {
      throw InputError(
          path, 0, "PLY property '" + h.props[static_cast<size_t>(idx)].name + "' is not float32");
    }
  }
}

// A vertex with a coordinate or intensity that is not a finite float is refused, naming it.
void CheckVertex(size_t k, const LidarPoint& p, const std::string& path) {
  if (!(std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z) &&
        std::isfinite(p.intensity))) {
    throw InputError(
        path, 0,
        "PLY vertex " + std::to_string(k) + " has a non-finite value (or one beyond float)");
  }
}

void ReadAsciiVertices(std::istream& in, const PlyHeader& h, const std::string& path, int line_no,
                       LidarScan* scan) {
  std::string line;
  for (size_t k = 0; k < h.n; ++k) {
    if (!std::getline(in, line)) throw InputError(path, line_no, "PLY body truncated");
    ++line_no;
    std::istringstream ss(line);
    std::vector<double> v(h.props.size());
    for (auto& x : v) {
      if (!(ss >> x)) throw InputError(path, line_no, "PLY vertex has too few values");
    }
    auto& p = scan->points[k];
    p.x = static_cast<float>(v[static_cast<size_t>(h.ix)]);
    p.y = static_cast<float>(v[static_cast<size_t>(h.iy)]);
    p.z = static_cast<float>(v[static_cast<size_t>(h.iz)]);
    if (h.ii >= 0) p.intensity = static_cast<float>(v[static_cast<size_t>(h.ii)]);
    CheckVertex(k, p, path);
  }
}

void ReadBinaryVertices(std::istream& in, const PlyHeader& h, const std::string& path,
                        LidarScan* scan) {
  std::vector<unsigned char> body(h.n * h.record);
  in.read(reinterpret_cast<char*>(body.data()), static_cast<std::streamsize>(body.size()));
  if (static_cast<size_t>(in.gcount()) != body.size()) {
    throw InputError(path, 0,
                     "PLY body truncated: expected " + std::to_string(body.size()) +
                         " bytes, got " + std::to_string(in.gcount()));
  }
  auto getf = [&](size_t k, int idx) {
    float v;
    std::memcpy(&v, body.data() + k * h.record + h.off[static_cast<size_t>(idx)], 4);
    return v;
  };
  for (size_t k = 0; k < h.n; ++k) {
    auto& p = scan->points[k];
    p.x = getf(k, h.ix);
    p.y = getf(k, h.iy);
    p.z = getf(k, h.iz);
    if (h.ii >= 0) p.intensity = getf(k, h.ii);
    CheckVertex(k, p, path);
  }
}

}  // namespace

LidarScan ReadPly(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open PLY file");
  int line_no = 0;
  PlyHeader h = ParsePlyHeader(in, path, &line_no);
  LocateProperties(&h, path);
  // Refused before anything is allocated: more vertices than the rest of the file can hold
  // (`record` bytes each in binary, a character per value in ascii).
  const uint64_t remaining = detail::RemainingBytes(in);
  size_t least = 0;
  if (__builtin_mul_overflow(h.n, h.format == "ascii" ? h.props.size() : h.record, &least) ||
      least > remaining) {
    throw InputError(path, line_no,
                     "PLY declares " + std::to_string(h.n) + " vertices, more than the " +
                         std::to_string(remaining) + " bytes after the header hold");
  }
  LidarScan scan;
  scan.points.resize(h.n);
  if (h.format == "ascii") {
    ReadAsciiVertices(in, h, path, line_no, &scan);
  } else {
    ReadBinaryVertices(in, h, path, &scan);
  }
  return scan;
}

}  // namespace fusemap

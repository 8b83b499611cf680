#include "fusemap/io/pcd.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "fusemap/core/error.h"
#include "pcd_body.h"
#include "xyzi_records.h"

namespace fusemap {
namespace {

// Reads one element of a field at `p` as double.
double ReadElement(const unsigned char* p, char type, int size) {
  switch (type) {
    case 'F':
      if (size == 4) {
        float v;
        std::memcpy(&v, p, 4);
        return v;
      } else {
        double v;
        std::memcpy(&v, p, 8);
        return v;
      }
    case 'U':
      if (size == 1) return *p;
      if (size == 2) {
        uint16_t v;
        std::memcpy(&v, p, 2);
        return v;
      }
      if (size == 4) {
        uint32_t v;
        std::memcpy(&v, p, 4);
        return v;
      } else {
        uint64_t v;
        std::memcpy(&v, p, 8);
        return static_cast<double>(v);
      }
    default:  // 'I'
      if (size == 1) return static_cast<int8_t>(*p);
      if (size == 2) {
        int16_t v;
        std::memcpy(&v, p, 2);
        return v;
      }
      if (size == 4) {
        int32_t v;
        std::memcpy(&v, p, 4);
        return v;
      } else {
        int64_t v;
        std::memcpy(&v, p, 8);
        return static_cast<double>(v);
      }
  }
}

struct FieldSlot {
  int index = -1;     // field index in the header
  size_t offset = 0;  // byte offset within a packed record
};

// The fields a point is made of, found by name.
struct PointFields {
  FieldSlot x, y, z, intensity, ring, time_s, time_ns;
};

// Reads the header lines up to and including DATA; *line_no is left at the DATA line.
PcdHeader ParseHeaderLines(std::istream& in, const std::string& path, int* line_no) {
  PcdHeader h;
  std::string line;
  bool have_data = false;
  while (std::getline(in, line)) {
    ++*line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty() || line[0] == '#') continue;
    std::istringstream ss(line);
    std::string key;
    ss >> key;
    auto read_ints = [&](std::vector<int>& v) {
      int x;
      while (ss >> x) v.push_back(x);
    };
    if (key == "VERSION" || key == "VIEWPOINT") {
      continue;
    } else if (key == "FIELDS" || key == "COLUMNS") {
      std::string f;
      while (ss >> f) h.fields.push_back(f);
    } else if (key == "SIZE") {
      read_ints(h.sizes);
    } else if (key == "TYPE") {
      std::string t;
      while (ss >> t) h.types.push_back(t.empty() ? '?' : t[0]);
    } else if (key == "COUNT") {
      read_ints(h.counts);
    } else if (key == "WIDTH") {
      ss >> h.width;
    } else if (key == "HEIGHT") {
      ss >> h.height;
    } else if (key == "POINTS") {
      ss >> h.points;
    } else if (key == "DATA") {
      ss >> h.data;
      have_data = true;
      break;
    } else {
      throw InputError(path, *line_no, "unknown PCD header key '" + key + "'");
    }
    if (ss.fail() && !ss.eof()) throw InputError(path, *line_no, "malformed PCD header line");
  }
  if (!have_data) throw InputError(path, *line_no, "PCD header has no DATA line");
  return h;
}

// Field lists of one length, supported types and sizes, POINTS = WIDTH * HEIGHT (COUNT and
// POINTS filled in when absent).
void CheckHeader(PcdHeader* header, const std::string& path) {
  PcdHeader& h = *header;
  const size_t nf = h.fields.size();
  if (nf == 0) throw InputError(path, 0, "PCD header has no FIELDS");
  if (h.counts.empty()) h.counts.assign(nf, 1);
  if (h.sizes.size() != nf || h.types.size() != nf || h.counts.size() != nf) {
    throw InputError(path, 0,
                     "PCD header: FIELDS has " + std::to_string(nf) + " entries but SIZE has " +
                         std::to_string(h.sizes.size()) + ", TYPE " +
                         std::to_string(h.types.size()) + ", COUNT " +
                         std::to_string(h.counts.size()));
  }
  for (size_t f = 0; f < nf; ++f) {
    const int s = h.sizes[f];
    const char t = h.types[f];
    const bool ok = (t == 'F' && (s == 4 || s == 8)) ||
                    ((t == 'U' || t == 'I') && (s == 1 || s == 2 || s == 4 || s == 8));
    if (!ok || h.counts[f] < 1) {
      throw InputError(path, 0,
                       "PCD field '" + h.fields[f] + "' has unsupported TYPE " + std::string(1, t) +
                           " SIZE " + std::to_string(s) + " COUNT " + std::to_string(h.counts[f]));
    }
  }
  size_t cells = 0;
  if (__builtin_mul_overflow(h.width, h.height, &cells)) {
    throw InputError(path, 0, "PCD WIDTH*HEIGHT overflows");
  }
  if (h.points == 0) h.points = cells;
  if (h.points != cells) {
    throw InputError(
        path, 0,
        "PCD POINTS " + std::to_string(h.points) + " != WIDTH*HEIGHT " + std::to_string(cells));
  }
}

PointFields FindFields(const PcdHeader& h, const pcd_detail::PcdLayout& layout,
                       const std::string& path) {
  auto find = [&](std::initializer_list<const char*> names) {
    FieldSlot s;
    for (const char* n : names) {
      for (size_t f = 0; f < h.fields.size(); ++f) {
        if (h.fields[f] == n) {
          s.index = static_cast<int>(f);
          s.offset = layout.offsets[f];
          return s;
        }
      }
    }
    return s;
  };
  PointFields pf;
  pf.x = find({"x"});
  pf.y = find({"y"});
  pf.z = find({"z"});
  if (pf.x.index < 0 || pf.y.index < 0 || pf.z.index < 0) {
    std::string have;
    for (const auto& f : h.fields) have += (have.empty() ? "" : " ") + f;
    throw InputError(path, 0, "PCD has no x/y/z fields (FIELDS " + have + ")");
  }
  pf.intensity = find({"intensity", "i"});
  pf.ring = find({"ring"});
  pf.time_s = find({"time", "timestamp"});
  pf.time_ns = find({"t"});
  return pf;
}

// A point count the rest of the file cannot hold is refused before anything is allocated: a
// point takes `record` bytes in binary, a character per value in ascii, and no less than
// 1/kLzfMaxRatio of its bytes compressed.
void CheckBodyFits(const PcdHeader& h, size_t record, uint64_t remaining, const std::string& path) {
  const size_t n = h.points;
  size_t values = 0;
  for (const int c : h.counts) values += static_cast<size_t>(c);
  size_t body_bytes = 0;
  if (__builtin_mul_overflow(n, record, &body_bytes)) {
    throw InputError(path, 0, "PCD body size overflows (" + std::to_string(n) + " points)");
  }
  const uint64_t least = h.data == "ascii"    ? n * values
                         : h.data == "binary" ? body_bytes
                                              : body_bytes / pcd_detail::kLzfMaxRatio;
  if (least > remaining) {
    throw InputError(path, 0,
                     "PCD header declares " + std::to_string(n) + " points, more than the " +
                         std::to_string(remaining) + " bytes after the header can hold");
  }
}

bool IsFloat32(const PcdHeader& h, const FieldSlot& s) {
  return h.types[static_cast<size_t>(s.index)] == 'F' && h.sizes[static_cast<size_t>(s.index)] == 4;
}

// The common layout (float32 x y z [intensity], no ring or time): plain copies per point.
bool IsPlainXyzi(const PcdHeader& h, const PointFields& pf) {
  return IsFloat32(h, pf.x) && IsFloat32(h, pf.y) && IsFloat32(h, pf.z) &&
         (pf.intensity.index < 0 || IsFloat32(h, pf.intensity)) && pf.ring.index < 0 &&
         pf.time_s.index < 0 && pf.time_ns.index < 0;
}

void CopyPlainXyzi(const std::vector<unsigned char>& body, size_t record, const PointFields& pf,
                   const std::string& path, LidarScan* scan) {
  for (size_t k = 0; k < scan->points.size(); ++k) {
    const unsigned char* r = body.data() + k * record;
    LidarPoint& p = scan->points[k];
    std::memcpy(&p.x, r + pf.x.offset, 4);
    std::memcpy(&p.y, r + pf.y.offset, 4);
    std::memcpy(&p.z, r + pf.z.offset, 4);
    if (pf.intensity.index >= 0) std::memcpy(&p.intensity, r + pf.intensity.offset, 4);
    if (!std::isfinite(p.intensity) && std::isfinite(p.x) && std::isfinite(p.y) &&
        std::isfinite(p.z)) {
      throw InputError(path, 0, "PCD point " + std::to_string(k) + " has a non-finite intensity");
    }
  }
}

// Any other layout: each field read in its own type, ring and time checked.
void ConvertPoints(const std::vector<unsigned char>& body, size_t record, const PcdHeader& h,
                   const PointFields& pf, const std::string& path, LidarScan* scan) {
  auto get = [&](const FieldSlot& s, size_t k) {
    return ReadElement(body.data() + k * record + s.offset, h.types[static_cast<size_t>(s.index)],
                       h.sizes[static_cast<size_t>(s.index)]);
  };
  for (size_t k = 0; k < scan->points.size(); ++k) {
    LidarPoint& p = scan->points[k];
    p.x = static_cast<float>(get(pf.x, k));
    p.y = static_cast<float>(get(pf.y, k));
    p.z = static_cast<float>(get(pf.z, k));
    if (pf.intensity.index >= 0) p.intensity = static_cast<float>(get(pf.intensity, k));
    if (pf.ring.index >= 0) {
      const double ring = get(pf.ring, k);
      if (!(ring >= 0.0 && ring <= 65535.0)) {
        throw InputError(path, 0,
                         "PCD ring of point " + std::to_string(k) + " is " + std::to_string(ring) +
                             ", not in 0..65535");
      }
      p.ring = static_cast<uint16_t>(ring);
    }
    if (pf.time_s.index >= 0) {
      p.dt_s = static_cast<float>(get(pf.time_s, k));
    } else if (pf.time_ns.index >= 0) {
      p.dt_s = static_cast<float>(get(pf.time_ns, k) * 1e-9);
    }
    const bool finite_xyz = std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
    if (finite_xyz && !(std::isfinite(p.intensity) && std::isfinite(p.dt_s))) {
      throw InputError(path, 0,
                       "PCD point " + std::to_string(k) +
                           " has a non-finite intensity or time (or one beyond float)");
    }
  }
}

}  // namespace

LidarScan ReadPcd(const std::string& path, PcdHeader* header_out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open PCD file");
  int line_no = 0;
  PcdHeader h = ParseHeaderLines(in, path, &line_no);
  CheckHeader(&h, path);
  const pcd_detail::PcdLayout layout = pcd_detail::LayoutOf(h);
  const PointFields pf = FindFields(h, layout, path);
  const uint64_t remaining = detail::RemainingBytes(in);
  CheckBodyFits(h, layout.record, remaining, path);
  const std::vector<unsigned char> body =
      pcd_detail::ReadPcdBody(in, h, layout, remaining, path, line_no);
  LidarScan scan;
  scan.points.resize(h.points);
  scan.has_point_times = pf.time_s.index >= 0 || pf.time_ns.index >= 0;
  if (IsPlainXyzi(h, pf)) {
    CopyPlainXyzi(body, layout.record, pf, path, &scan);
  } else {
    ConvertPoints(body, layout.record, h, pf, path, &scan);
  }
  if (header_out) *header_out = h;
  return scan;
}

void WritePcdBinary(const std::string& path, const std::vector<LidarPoint>& points) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw InputError(path, 0, "cannot open PCD file for writing");
  const size_t n = points.size();
  out << "# .PCD v0.7 - Point Cloud Data file format\n"
      << "VERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\n"
      << "WIDTH " << n << "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " << n << "\nDATA binary\n";
  detail::WriteXyziFloat32(out, points, path);
}

}  // namespace fusemap

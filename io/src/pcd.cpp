#include "fusemap/io/pcd.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>
#include <sstream>

#include "fusemap/core/error.h"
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

// LZF decompression (the codec of PCL's binary_compressed). Returns false on corrupt input.
bool LzfDecompress(const unsigned char* in, size_t in_len, unsigned char* out, size_t out_len) {
  size_t ip = 0, op = 0;
  while (ip < in_len) {
    unsigned ctrl = in[ip++];
    if (ctrl < 32) {
      const size_t run = ctrl + 1;
      if (ip + run > in_len || op + run > out_len) return false;
      std::memcpy(out + op, in + ip, run);
      ip += run;
      op += run;
    } else {
      size_t len = ctrl >> 5;
      if (len == 7) {
        if (ip >= in_len) return false;
        len += in[ip++];
      }
      if (ip >= in_len) return false;
      const size_t back = ((ctrl & 0x1f) << 8) + in[ip++] + 1;
      len += 2;
      if (back > op || op + len > out_len) return false;
      for (size_t k = 0; k < len; ++k, ++op) out[op] = out[op - back];
    }
  }
  return op == out_len;
}

// The densest LZF back-reference: 3 bytes for 264.
constexpr uint64_t kLzfMaxRatio = 88;

struct FieldSlot {
  int index = -1;     // field index in the header
  size_t offset = 0;  // byte offset within a packed record
};

}  // namespace

LidarScan ReadPcd(const std::string& path, PcdHeader* header_out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(path, 0, "cannot open PCD file");
  PcdHeader h;
  std::string line;
  int line_no = 0;
  bool have_data = false;
  while (std::getline(in, line)) {
    ++line_no;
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
      throw InputError(path, line_no, "unknown PCD header key '" + key + "'");
    }
    if (ss.fail() && !ss.eof()) throw InputError(path, line_no, "malformed PCD header line");
  }
  if (!have_data) throw InputError(path, line_no, "PCD header has no DATA line");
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
  // Field slots in a packed record.
  std::vector<size_t> offsets(nf);
  size_t record = 0;
  for (size_t f = 0; f < nf; ++f) {
    offsets[f] = record;
    record += static_cast<size_t>(h.sizes[f]) * static_cast<size_t>(h.counts[f]);
  }
  auto find = [&](std::initializer_list<const char*> names) {
    FieldSlot s;
    for (const char* n : names) {
      for (size_t f = 0; f < nf; ++f) {
        if (h.fields[f] == n) {
          s.index = static_cast<int>(f);
          s.offset = offsets[f];
          return s;
        }
      }
    }
    return s;
  };
  const FieldSlot fx = find({"x"}), fy = find({"y"}), fz = find({"z"});
  if (fx.index < 0 || fy.index < 0 || fz.index < 0) {
    std::string have;
    for (const auto& f : h.fields) have += (have.empty() ? "" : " ") + f;
    throw InputError(path, 0, "PCD has no x/y/z fields (FIELDS " + have + ")");
  }
  const FieldSlot fi = find({"intensity", "i"});
  const FieldSlot fr = find({"ring"});
  const FieldSlot ft_s = find({"time", "timestamp"});
  const FieldSlot ft_ns = find({"t"});
  const size_t n = h.points;
  // A point count the rest of the file cannot hold is refused before anything is allocated: a
  // point takes `record` bytes in binary, a character per value in ascii, and no less than
  // 1/kLzfMaxRatio of its bytes compressed.
  size_t values = 0;
  for (const int c : h.counts) values += static_cast<size_t>(c);
  size_t body_bytes = 0;
  if (__builtin_mul_overflow(n, record, &body_bytes)) {
    throw InputError(path, 0, "PCD body size overflows (" + std::to_string(n) + " points)");
  }
  const uint64_t remaining = detail::RemainingBytes(in);
  const uint64_t least = h.data == "ascii"    ? n * values
                         : h.data == "binary" ? body_bytes
                                              : body_bytes / kLzfMaxRatio;
  if (least > remaining) {
    throw InputError(path, 0,
                     "PCD header declares " + std::to_string(n) + " points, more than the " +
                         std::to_string(remaining) + " bytes after the header can hold");
  }

  // Bring the body into packed array-of-records form.
  std::vector<unsigned char> body;
  if (h.data == "binary") {
    body.resize(n * record);
    in.read(reinterpret_cast<char*>(body.data()), static_cast<std::streamsize>(body.size()));
    if (static_cast<size_t>(in.gcount()) != body.size()) {
      throw InputError(path, 0,
                       "PCD binary body truncated: expected " + std::to_string(body.size()) +
                           " bytes for " + std::to_string(n) + " points, got " +
                           std::to_string(in.gcount()));
    }
  } else if (h.data == "binary_compressed") {
    uint32_t sizes[2];
    in.read(reinterpret_cast<char*>(sizes), 8);
    if (in.gcount() != 8) throw InputError(path, 0, "PCD compressed body has no size words");
    if (sizes[1] != n * record) {
      throw InputError(path, 0,
                       "PCD compressed body decompresses to " + std::to_string(sizes[1]) +
                           " bytes, header implies " + std::to_string(n * record));
    }
    if (sizes[0] > remaining - 8) throw InputError(path, 0, "PCD compressed body truncated");
    std::vector<unsigned char> comp(sizes[0]);
    in.read(reinterpret_cast<char*>(comp.data()), sizes[0]);
    if (static_cast<uint32_t>(in.gcount()) != sizes[0]) {
      throw InputError(path, 0, "PCD compressed body truncated");
    }
    std::vector<unsigned char> soa(sizes[1]);
    if (!LzfDecompress(comp.data(), comp.size(), soa.data(), soa.size())) {
      throw InputError(path, 0, "PCD compressed body is corrupt (LZF)");
    }
    body.resize(n * record);  // field-major -> record-major
    size_t src = 0;
    for (size_t f = 0; f < nf; ++f) {
      const size_t fs = static_cast<size_t>(h.sizes[f]) * static_cast<size_t>(h.counts[f]);
      for (size_t k = 0; k < n; ++k, src += fs) {
        std::memcpy(body.data() + k * record + offsets[f], soa.data() + src, fs);
      }
    }
  } else if (h.data == "ascii") {
    body.resize(n * record);
    for (size_t k = 0; k < n; ++k) {
      if (!std::getline(in, line)) {
        throw InputError(path, line_no,
                         "PCD ascii body has " + std::to_string(k) + " points, header says " +
                             std::to_string(n));
      }
      ++line_no;
      std::istringstream ss(line);
      for (size_t f = 0; f < nf; ++f) {
        for (int c = 0; c < h.counts[f]; ++c) {
          std::string tok;
          if (!(ss >> tok)) throw InputError(path, line_no, "PCD ascii point has too few values");
          unsigned char* dst = body.data() + k * record + offsets[f] +
                               static_cast<size_t>(c) * static_cast<size_t>(h.sizes[f]);
          double v = 0.0;
          if (tok == "nan" || tok == "NaN" || tok == "-nan") {
            v = std::numeric_limits<double>::quiet_NaN();
          } else {
            try {
              v = std::stod(tok);
            } catch (const std::exception&) {
              throw InputError(path, line_no, "PCD ascii value '" + tok + "' is not a number");
            }
          }
          if (h.types[f] == 'F' && h.sizes[f] == 4) {
            const float fv = static_cast<float>(v);
            std::memcpy(dst, &fv, 4);
          } else if (h.types[f] == 'F') {
            std::memcpy(dst, &v, 8);
          } else {
            // Integers: store in the declared width (little endian).
            if (!(std::abs(v) < 9.2e18)) {
              throw InputError(path, line_no,
                               "PCD ascii value '" + tok + "' does not fit an integer field");
            }
            const int64_t iv = static_cast<int64_t>(v);
            std::memcpy(dst, &iv, static_cast<size_t>(h.sizes[f]));
          }
        }
      }
    }
  } else {
    throw InputError(path, line_no,
                     "PCD DATA '" + h.data + "' is not ascii, binary or binary_compressed");
  }

  LidarScan scan;
  scan.points.resize(n);
  auto get = [&](const FieldSlot& s, size_t k) {
    return ReadElement(body.data() + k * record + s.offset, h.types[static_cast<size_t>(s.index)],
                       h.sizes[static_cast<size_t>(s.index)]);
  };
  scan.has_point_times = ft_s.index >= 0 || ft_ns.index >= 0;
  auto is_f32 = [&](const FieldSlot& s) {
    return h.types[static_cast<size_t>(s.index)] == 'F' &&
           h.sizes[static_cast<size_t>(s.index)] == 4;
  };
  // The common layout (float32 x y z [intensity], no ring or time): plain copies per point.
  if (is_f32(fx) && is_f32(fy) && is_f32(fz) && (fi.index < 0 || is_f32(fi)) && fr.index < 0 &&
      !scan.has_point_times) {
    for (size_t k = 0; k < n; ++k) {
      const unsigned char* r = body.data() + k * record;
      LidarPoint& p = scan.points[k];
      std::memcpy(&p.x, r + fx.offset, 4);
      std::memcpy(&p.y, r + fy.offset, 4);
      std::memcpy(&p.z, r + fz.offset, 4);
      if (fi.index >= 0) std::memcpy(&p.intensity, r + fi.offset, 4);
      if (!std::isfinite(p.intensity) && std::isfinite(p.x) && std::isfinite(p.y) &&
          std::isfinite(p.z)) {
        throw InputError(path, 0, "PCD point " + std::to_string(k) + " has a non-finite intensity");
      }
    }
    if (header_out) *header_out = h;
    return scan;
  }
  for (size_t k = 0; k < n; ++k) {
    LidarPoint& p = scan.points[k];
    p.x = static_cast<float>(get(fx, k));
    p.y = static_cast<float>(get(fy, k));
    p.z = static_cast<float>(get(fz, k));
    if (fi.index >= 0) p.intensity = static_cast<float>(get(fi, k));
    if (fr.index >= 0) {
      const double ring = get(fr, k);
      if (!(ring >= 0.0 && ring <= 65535.0)) {
        throw InputError(path, 0,
                         "PCD ring of point " + std::to_string(k) + " is " + std::to_string(ring) +
                             ", not in 0..65535");
      }
      p.ring = static_cast<uint16_t>(ring);
    }
    if (ft_s.index >= 0) {
      p.dt_s = static_cast<float>(get(ft_s, k));
    } else if (ft_ns.index >= 0) {
      p.dt_s = static_cast<float>(get(ft_ns, k) * 1e-9);
    }
    const bool finite_xyz = std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.z);
    if (finite_xyz && !(std::isfinite(p.intensity) && std::isfinite(p.dt_s))) {
      throw InputError(path, 0,
                       "PCD point " + std::to_string(k) +
                           " has a non-finite intensity or time (or one beyond float)");
    }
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

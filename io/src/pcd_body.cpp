#include "pcd_body.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>

#include "fusemap/core/error.h"

namespace fusemap::pcd_detail {
namespace {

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

std::vector<unsigned char> ReadBinary(std::istream& in, size_t n, size_t record,
                                      const std::string& path) {
  std::vector<unsigned char> body(n * record);
  in.read(reinterpret_cast<char*>(body.data()), static_cast<std::streamsize>(body.size()));
  if (static_cast<size_t>(in.gcount()) != body.size()) {
    throw InputError(path, 0,
                     "PCD binary body truncated: expected " + std::to_string(body.size()) +
                         " bytes for " + std::to_string(n) + " points, got " +
                         std::to_string(in.gcount()));
  }
  return body;
}

std::vector<unsigned char> ReadCompressed(std::istream& in, const PcdHeader& h,
                                          const PcdLayout& layout, uint64_t remaining,
                                          const std::string& path) {
  const size_t n = h.points, record = layout.record;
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
  std::vector<unsigned char> body(n * record);  // field-major -> record-major
  size_t src = 0;
  for (size_t f = 0; f < h.fields.size(); ++f) {
    const size_t fs = static_cast<size_t>(h.sizes[f]) * static_cast<size_t>(h.counts[f]);
    for (size_t k = 0; k < n; ++k, src += fs) {
      std::memcpy(body.data() + k * record + layout.offsets[f], soa.data() + src, fs);
    }
  }
  return body;
}

// One ascii value stored at `dst` in field f's type and width.
void StoreAsciiValue(const std::string& tok, const PcdHeader& h, size_t f, unsigned char* dst,
                     const std::string& path, int line_no) {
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

std::vector<unsigned char> ReadAscii(std::istream& in, const PcdHeader& h, const PcdLayout& layout,
                                     const std::string& path, int line_no) {
  const size_t n = h.points, record = layout.record;
  std::vector<unsigned char> body(n * record);
  std::string line;
  for (size_t k = 0; k < n; ++k) {
    if (!std::getline(in, line)) {
      throw InputError(
          path, line_no,
          "PCD ascii body has " + std::to_string(k) + " points, header says " + std::to_string(n));
    }
    ++line_no;
    std::istringstream ss(line);
    for (size_t f = 0; f < h.fields.size(); ++f) {
      for (int c = 0; c < h.counts[f]; ++c) {
        std::string tok;
        if (!(ss >> tok)) throw InputError(path, line_no, "PCD ascii point has too few values");
        unsigned char* dst = body.data() + k * record + layout.offsets[f] +
                             static_cast<size_t>(c) * static_cast<size_t>(h.sizes[f]);
        StoreAsciiValue(tok, h, f, dst, path, line_no);
      }
    }
  }
  return body;
}

}  // namespace

PcdLayout LayoutOf(const PcdHeader& h) {
  PcdLayout layout;
  layout.offsets.resize(h.fields.size());
  for (size_t f = 0; f < h.fields.size(); ++f) {
    layout.offsets[f] = layout.record;
    layout.record += static_cast<size_t>(h.sizes[f]) * static_cast<size_t>(h.counts[f]);
  }
  return layout;
}

std::vector<unsigned char> ReadPcdBody(std::istream& in, const PcdHeader& h,
                                       const PcdLayout& layout, uint64_t remaining,
                                       const std::string& path, int line_no) {
  if (h.data == "binary") return ReadBinary(in, h.points, layout.record, path);
  if (h.data == "binary_compressed") return ReadCompressed(in, h, layout, remaining, path);
  if (h.data == "ascii") return ReadAscii(in, h, layout, path, line_no);
  throw InputError(path, line_no,
                   "PCD DATA '" + h.data + "' is not ascii, binary or binary_compressed");
}

}  // namespace fusemap::pcd_detail

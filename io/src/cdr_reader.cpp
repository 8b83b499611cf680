#include "cdr_reader.h"

#include <algorithm>
#include <cstring>
#include <limits>

#include "fusemap/core/error.h"

namespace fusemap::rosbag2_detail {
namespace {

constexpr size_t kHeaderBytes = 4;

std::string Hex(uint8_t b) {
  const char* digits = "0123456789abcdef";
  return std::string("0x") + digits[b >> 4] + digits[b & 15];
}

}  // namespace

CdrReader::CdrReader(const uint8_t* data, size_t size, const std::string& file,
                     const std::string& where)
    : data_(data + std::min(size, kHeaderBytes)),
      size_(size > kHeaderBytes ? size - kHeaderBytes : 0),
      file_(file),
      where_(where) {
  if (size < kHeaderBytes) {
    throw InputError(file_, 0,
                     where_ + ": message cut short: " + std::to_string(size) +
                         " bytes, less than the 4-byte CDR encapsulation header");
  }
  // Byte 0 is always 0; byte 1 names the representation.
  if (data[0] != 0x00 || (data[1] != 0x00 && data[1] != 0x01)) {
    throw InputError(file_, 0,
                     where_ + ": unsupported CDR encapsulation " + Hex(data[0]) + " " +
                         Hex(data[1]) +
                         " (this reader decodes plain CDR, XCDR1: 0x00 0x00 big endian "
                         "or 0x00 0x01 little endian)");
  }
  big_endian_ = data[1] == 0x00;
}

void CdrReader::CutShort(size_t need, const char* what) const {
  throw InputError(file_, 0,
                   where_ + ": message cut short: " + what + " needs " + std::to_string(need) +
                       " bytes at offset " + std::to_string(pos_ + kHeaderBytes) +
                       ", the message has " + std::to_string(size_ + kHeaderBytes));
}

void CdrReader::Align(size_t n, const char* what) {
  const size_t pad = (n - pos_ % n) % n;
  if (pad > remaining()) CutShort(pad, what);
  pos_ += pad;
}

uint64_t CdrReader::Unsigned(size_t n, const char* what) {
  Align(n, what);
  if (n > remaining()) CutShort(n, what);
  uint64_t v = 0;
  for (size_t i = 0; i < n; ++i) {
    const uint64_t b = data_[pos_ + i];
    v |= big_endian_ ? b << (8 * (n - 1 - i)) : b << (8 * i);
  }
  pos_ += n;
  return v;
}

uint8_t CdrReader::U8(const char* what) { return static_cast<uint8_t>(Unsigned(1, what)); }
uint16_t CdrReader::U16(const char* what) { return static_cast<uint16_t>(Unsigned(2, what)); }
uint32_t CdrReader::U32(const char* what) { return static_cast<uint32_t>(Unsigned(4, what)); }

float CdrReader::F32(const char* what) {
  const uint32_t bits = U32(what);
  float v;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

double CdrReader::F64(const char* what) {
  const uint64_t bits = Unsigned(8, what);
  double v;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

void CdrReader::F64s(double* out, size_t n, const char* what) {
  for (size_t i = 0; i < n; ++i) out[i] = F64(what);
}

std::string CdrReader::String(const char* what) {
  const uint32_t n = U32(what);
  const uint8_t* p = Bytes(n, what);
  size_t len = n;
  if (len > 0 && p[len - 1] == '\0') --len;  // the length counts the terminating NUL
  return std::string(reinterpret_cast<const char*>(p), len);
}

uint32_t CdrReader::SequenceLength(size_t min_element_bytes, const char* what) {
  const uint32_t n = U32(what);
  if (min_element_bytes > 0 && n > remaining() / min_element_bytes) {
    const uint64_t need = static_cast<uint64_t>(n) * min_element_bytes;
    CutShort(need > std::numeric_limits<size_t>::max() ? std::numeric_limits<size_t>::max()
                                                       : static_cast<size_t>(need),
             what);
  }
  return n;
}

const uint8_t* CdrReader::Bytes(size_t n, const char* what) {
  if (n > remaining()) CutShort(n, what);
  const uint8_t* p = data_ + pos_;
  pos_ += n;
  return p;
}

}  // namespace fusemap::rosbag2_detail

// A bounds-checked reader of one CDR-serialized ROS 2 message (internal to the ROS 2 bag reader).
//
// The message starts with the 4-byte encapsulation header (0x00 0x00: plain CDR big endian,
// 0x00 0x01: little endian; two option bytes). Every primitive of n bytes is aligned to n (at
// most 8) counted from the first byte after that header (XCDR1). Strings are a uint32 length
// that counts the terminating NUL, then the bytes; sequences a uint32 element count, then the
// elements. A read past the end throws InputError(file, 0, where + ": message cut short ...").
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>

namespace fusemap::rosbag2_detail {

class CdrReader {
 public:
  /// `where` (e.g. "topic /imu, message 3") prefixes every error; `file` is the .db3 file.
  CdrReader(const uint8_t* data, size_t size, const std::string& file, const std::string& where);

  bool big_endian() const { return big_endian_; }
  /// Bytes of the message (after the header) not yet read.
  size_t remaining() const { return size_ - pos_; }

  uint8_t U8(const char* what);
  int8_t I8(const char* what) { return static_cast<int8_t>(U8(what)); }
  bool Bool(const char* what) { return U8(what) != 0; }
  uint16_t U16(const char* what);
  uint32_t U32(const char* what);
  int32_t I32(const char* what) { return static_cast<int32_t>(U32(what)); }
  float F32(const char* what);
  double F64(const char* what);
  void F64s(double* out, size_t n, const char* what);
  std::string String(const char* what);
  /// A sequence's element count, checked against the bytes left (each element needs at least
  /// min_element_bytes), so a corrupt count cannot make the caller allocate without bound.
  uint32_t SequenceLength(size_t min_element_bytes, const char* what);
  /// n raw bytes (a uint8[] payload): a pointer into the message, valid as long as it is.
  const uint8_t* Bytes(size_t n, const char* what);

 private:
  [[noreturn]] void CutShort(size_t need, const char* what) const;
  void Align(size_t n, const char* what);
  uint64_t Unsigned(size_t n, const char* what);

  const uint8_t* data_;  // first byte after the encapsulation header
  size_t size_;
  size_t pos_ = 0;
  bool big_endian_ = false;
  const std::string& file_;
  const std::string& where_;
};

}  // namespace fusemap::rosbag2_detail

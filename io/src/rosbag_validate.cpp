#include "rosbag_validate.h"

#include <bzlib.h>
#include <roslz4/lz4s.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <map>
#include <set>
#include <vector>

#include "fusemap/core/error.h"

namespace fusemap::rosbag_detail {
namespace {

constexpr uint8_t kMsgData = 0x02, kBagHeader = 0x03, kIndexData = 0x04, kChunk = 0x05,
                  kChunkInfo = 0x06, kConnection = 0x07;
constexpr uint32_t kMaxHeader = 1u << 24;  // 16 MiB: record headers are a few hundred bytes
constexpr uint32_t kMaxChunk = 1u << 30;   // 1 GiB uncompressed chunk

using Fields = std::map<std::string, std::string>;

class Checker {
 public:
  explicit Checker(std::string path) : path_(std::move(path)) {}

  [[noreturn]] void Fail(uint64_t offset, const std::string& why) const {
    throw InputError(path_, 0, "corrupt bag at byte " + std::to_string(offset) + ": " + why);
  }

  // Parses "len name=value" fields of a record header.
  Fields ParseHeader(const uint8_t* p, uint32_t len, uint64_t where) const {
    Fields f;
    uint32_t i = 0;
    while (i < len) {
      if (len - i < 4) Fail(where, "header field length cut short");
      uint32_t n;
      std::memcpy(&n, p + i, 4);
      i += 4;
      if (n > len - i)
        Fail(where, "header field of " + std::to_string(n) + " bytes overruns the header");
      const char* s = reinterpret_cast<const char*>(p + i);
      const void* eq = std::memchr(s, '=', n);
      if (!eq) Fail(where, "header field without '='");
      const size_t k = static_cast<const char*>(eq) - s;
      f[std::string(s, k)] = std::string(s + k + 1, n - k - 1);
      i += n;
    }
    if (!f.count("op") || f["op"].size() != 1) Fail(where, "record without an op code");
    return f;
  }

  template <typename T>
  T Get(const Fields& f, const char* name, uint64_t where) const {
    const auto it = f.find(name);
    if (it == f.end() || it->second.size() != sizeof(T)) {
      Fail(where, std::string("field '") + name + "' missing or of the wrong size");
    }
    T v;
    std::memcpy(&v, it->second.data(), sizeof(T));
    return v;
  }

  // Walks the records of a decompressed chunk; returns the offsets of its message records.
  std::set<uint32_t> CheckChunkBody(const std::vector<uint8_t>& body, uint64_t where) {
    std::set<uint32_t> messages;
    uint64_t i = 0;
    while (i < body.size()) {
      const uint64_t start = i;
      if (body.size() - i < 4) Fail(where, "chunk record cut short");
      uint32_t hlen, dlen;
      std::memcpy(&hlen, &body[i], 4);
      i += 4;
      if (hlen > body.size() - i) Fail(where, "chunk record header overruns the chunk");
      const Fields f = ParseHeader(&body[i], hlen, where);
      i += hlen;
      if (body.size() - i < 4) Fail(where, "chunk record data length cut short");
      std::memcpy(&dlen, &body[i], 4);
      i += 4;
      if (dlen > body.size() - i) Fail(where, "chunk record data overruns the chunk");
      const uint8_t op = static_cast<uint8_t>(f.at("op")[0]);
      if (op == kMsgData) {
        used_conns_.insert(Get<uint32_t>(f, "conn", where));
        Get<uint64_t>(f, "time", where);
        messages.insert(static_cast<uint32_t>(start));
      } else if (op == kConnection) {
        conns_.insert(Get<uint32_t>(f, "conn", where));
      } else {
        Fail(where, "unexpected record op " + std::to_string(op) + " inside a chunk");
      }
      i += dlen;
    }
    return messages;
  }

  std::vector<uint8_t> Decompress(const Fields& f, std::vector<uint8_t>& data, uint64_t where) {
    const std::string& compression = f.at("compression");
    const uint32_t size = Get<uint32_t>(f, "size", where);
    if (size > kMaxChunk) Fail(where, "chunk claims " + std::to_string(size) + " bytes");
    if (compression == "none") {
      if (size != data.size()) Fail(where, "uncompressed chunk size does not match its data");
      return std::move(data);
    }
    std::vector<uint8_t> out(size);
    unsigned int out_size = size;
    if (compression == "bz2") {
      const int rc = BZ2_bzBuffToBuffDecompress(reinterpret_cast<char*>(out.data()), &out_size,
                                                reinterpret_cast<char*>(data.data()),
                                                static_cast<unsigned int>(data.size()), 0, 0);
      if (rc != BZ_OK)
        Fail(where, "bz2 chunk does not decompress (code " + std::to_string(rc) + ")");
    } else if (compression == "lz4") {
      const int rc = roslz4_buffToBuffDecompress(reinterpret_cast<char*>(data.data()),
                                                 static_cast<unsigned int>(data.size()),
                                                 reinterpret_cast<char*>(out.data()), &out_size);
      if (rc != ROSLZ4_OK)
        Fail(where, "lz4 chunk does not decompress (code " + std::to_string(rc) + ")");
    } else {
      Fail(where, "unknown chunk compression '" + compression + "'");
    }
    if (out_size != size) Fail(where, "chunk decompresses to a size other than it claims");
    return out;
  }

  void Run() {
    std::ifstream in(path_, std::ios::binary | std::ios::ate);
    if (!in) throw InputError(path_, 0, "cannot open the bag");
    const uint64_t file_size = static_cast<uint64_t>(in.tellg());
    in.seekg(0);
    char magic[13] = {};
    in.read(magic, 13);
    if (!in || std::memcmp(magic, "#ROSBAG V2.0\n", 13) != 0) {
      throw InputError(path_, 0, "not a ROS bag of format 2.0 (no '#ROSBAG V2.0' line)");
    }
    uint64_t pos = 13;
    std::vector<uint8_t> header, data;
    while (pos < file_size) {
      const uint64_t start = pos;
      const Fields f = ReadRecord(in, file_size, &pos, &header, &data);
      CheckRecord(f, data, start);
    }
    CheckReferences(file_size);
  }

 private:
  // Reads the record at *pos (its data only when a later check needs it) and moves past it.
  Fields ReadRecord(std::ifstream& in, uint64_t file_size, uint64_t* pos,
                    std::vector<uint8_t>* header, std::vector<uint8_t>* data) {
    const uint64_t start = *pos;
    record_starts_.insert(start);
    uint32_t hlen = 0, dlen = 0;
    if (file_size - *pos < 4) Fail(*pos, "record cut short (truncated bag?)");
    in.read(reinterpret_cast<char*>(&hlen), 4);
    *pos += 4;
    if (hlen > kMaxHeader || hlen > file_size - *pos)
      Fail(start, "record header overruns the file (truncated bag?)");
    header->resize(hlen);
    in.read(reinterpret_cast<char*>(header->data()), hlen);
    *pos += hlen;
    const Fields f = ParseHeader(header->data(), hlen, start);
    if (file_size - *pos < 4) Fail(start, "record data length cut short (truncated bag?)");
    in.read(reinterpret_cast<char*>(&dlen), 4);
    *pos += 4;
    if (dlen > file_size - *pos) Fail(start, "record data overruns the file (truncated bag?)");
    const uint8_t op = static_cast<uint8_t>(f.at("op")[0]);
    if (op == kChunk || op == kIndexData || op == kChunkInfo) {
      data->resize(dlen);
      in.read(reinterpret_cast<char*>(data->data()), dlen);
    } else {
      in.seekg(dlen, std::ios::cur);
    }
    if (!in) Fail(start, "read error");
    *pos += dlen;
    return f;
  }

  void CheckRecord(const Fields& f, std::vector<uint8_t>& data, uint64_t start) {
    const uint8_t op = static_cast<uint8_t>(f.at("op")[0]);
    if (!header_seen_ && op != kBagHeader) Fail(start, "the first record is not the bag header");
    switch (op) {
      case kBagHeader:
        CheckBagHeader(f, start);
        break;
      case kChunk:
        if (!f.count("compression")) Fail(start, "chunk without compression field");
        chunk_starts_.insert(start);
        last_chunk_msgs_ = CheckChunkBody(Decompress(f, data, start), start);
        break;
      case kIndexData:
        CheckIndexData(f, data, start);
        break;
      case kChunkInfo:
        CheckChunkInfo(f, data, start);
        break;
      case kConnection:
        conns_.insert(Get<uint32_t>(f, "conn", start));
        if (!f.count("topic")) Fail(start, "connection without a topic");
        break;
      case kMsgData:
        Fail(start, "message record outside a chunk");
      default:
        Fail(start, "unknown record op " + std::to_string(op));
    }
  }

  void CheckBagHeader(const Fields& f, uint64_t start) {
    if (header_seen_) Fail(start, "a second bag header");
    header_seen_ = true;
    index_pos_ = Get<uint64_t>(f, "index_pos", start);
    if (f.count("encryptor") && !f.at("encryptor").empty() &&
        f.at("encryptor") != "rosbag/NoEncryptor") {
      throw InputError(path_, 0, "encrypted bags are not supported (" + f.at("encryptor") + ")");
    }
  }

  // Index data follows its chunk: each entry must point at one of that chunk's messages.
  void CheckIndexData(const Fields& f, const std::vector<uint8_t>& data, uint64_t start) {
    if (Get<uint32_t>(f, "ver", start) != 1) Fail(start, "index data of unknown version");
    used_conns_.insert(Get<uint32_t>(f, "conn", start));
    const uint32_t count = Get<uint32_t>(f, "count", start);
    if (static_cast<uint64_t>(count) * 12 != data.size())
      Fail(start, "index count does not match its data");
    for (uint32_t k = 0; k < count; ++k) {
      uint32_t offset;
      std::memcpy(&offset, &data[12 * k + 8], 4);
      if (!last_chunk_msgs_.count(offset))
        Fail(start, "index entry points outside its chunk's messages");
    }
  }

  void CheckChunkInfo(const Fields& f, const std::vector<uint8_t>& data, uint64_t start) {
    if (Get<uint32_t>(f, "ver", start) != 1) Fail(start, "chunk info of unknown version");
    chunk_info_targets_.insert(Get<uint64_t>(f, "chunk_pos", start));
    const uint32_t count = Get<uint32_t>(f, "count", start);
    if (static_cast<uint64_t>(count) * 8 != data.size())
      Fail(start, "chunk info count does not match its data");
    for (uint32_t k = 0; k < count; ++k) {
      uint32_t conn;
      std::memcpy(&conn, &data[8 * k], 4);
      used_conns_.insert(conn);
    }
  }

  // After the last record: the header's index position, the chunk infos' chunks and every used
  // connection exist.
  void CheckReferences(uint64_t file_size) const {
    if (!header_seen_) throw InputError(path_, 0, "empty bag (no bag header)");
    if (index_pos_ == 0)
      throw InputError(path_, 0, "the bag has no index (not closed when recorded?)");
    if (index_pos_ != file_size && !record_starts_.count(index_pos_)) {
      Fail(index_pos_, "the bag header's index position is not at a record");
    }
    for (uint64_t c : chunk_info_targets_) {
      if (!chunk_starts_.count(c)) Fail(c, "chunk info points at no chunk");
    }
    for (uint32_t c : used_conns_) {
      if (!conns_.count(c))
        Fail(0, "connection " + std::to_string(c) + " is used but never defined");
    }
  }

  std::string path_;
  std::set<uint32_t> conns_, used_conns_;
  uint64_t index_pos_ = 0;
  bool header_seen_ = false;
  std::set<uint32_t> last_chunk_msgs_;
  std::set<uint64_t> chunk_starts_, chunk_info_targets_, record_starts_;
};

}  // namespace

void ValidateBagStructure(const std::string& path) { Checker(path).Run(); }

}  // namespace fusemap::rosbag_detail

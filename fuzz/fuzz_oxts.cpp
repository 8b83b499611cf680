// KITTI OXTS packets (io/src/kitti_oxts.cpp): the bytes are the packet file of a one-packet OXTS
// folder; accepted packets also go through both pose conversions.
#include "fusemap/io/kitti_oxts.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace fusemap;
  static const std::string dir = [] {
    const std::string stamps =
        fuzz::WriteTempFile("oxts/timestamps.txt", "2011-09-26 13:04:32.349659964\n");
    return stamps.substr(0, stamps.size() - std::string("/timestamps.txt").size());
  }();
  fuzz::TypedErrorOrResult([&] { ParseOxtsLine(fuzz::AsText(data, size), "packet", 1); });
  fuzz::TempInput(data, size, "oxts/data/0000000000.txt");
  std::vector<OxtsPacket> packets;
  if (!fuzz::TypedErrorOrResult([&] { packets = ReadOxts(dir); })) return 0;
  fuzz::Require(packets.size() == 1, "one stamp, one packet");
  const OxtsPacket& p = packets[0];
  const double values[] = {p.lat, p.lon, p.alt,          p.roll,        p.pitch, p.yaw, p.vn,
                           p.ve,  p.vf,  p.vl,           p.vu,          p.ax,    p.ay,  p.az,
                           p.af,  p.al,  p.au,           p.wx,          p.wy,    p.wz,  p.wf,
                           p.wl,  p.wu,  p.pos_accuracy, p.vel_accuracy};
  for (double v : values) fuzz::RequireFinite(v, "packet field");
  for (const auto& poses : {OxtsPosesEnu(packets), OxtsPosesKittiMercator(packets)}) {
    for (const StampedPose& s : poses) {
      fuzz::RequireFinite(s.p, "OXTS pose position");
      fuzz::RequireFinite(s.q.coeffs(), "OXTS pose attitude");
    }
  }
  return 0;
}

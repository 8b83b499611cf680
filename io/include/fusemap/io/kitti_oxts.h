// KITTI OXTS packets (the RT3003 GPS/INS): `oxts/data/NNNNNNNNNN.txt`, one packet of 30
// whitespace-separated numbers per file, stamped by the same line of `oxts/timestamps.txt`.
// Field meanings follow `oxts/dataformat.txt`. Frames: the IMU/body frame b is x forward, y left,
// z up; ax..az and wx..wz are in b; af..au and wf..wu are in a level frame (forward/left/up along
// the earth surface); roll/pitch/yaw give R_n_b in the unit's local ENU frame n with yaw 0 = east,
// counter-clockwise positive: R_n_b = Rz(yaw) * Ry(pitch) * Rx(roll). Position and attitude are
// those of the OXTS unit itself (= the IMU, body origin).
#pragma once

#include <Eigen/Geometry>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "fusemap/core/types.h"

namespace fusemap {

struct OxtsPacket {
  int64_t t_ns = 0;
  double lat = 0, lon = 0, alt = 0;     ///< deg, deg, m (WGS84 ellipsoid height as recorded)
  double roll = 0, pitch = 0, yaw = 0;  ///< rad
  double vn = 0, ve = 0;                ///< m/s north, east
  double vf = 0, vl = 0, vu = 0;        ///< m/s forward, left (along the earth surface), up
  double ax = 0, ay = 0, az = 0;        ///< body-frame specific force [m/s^2]
  double af = 0, al = 0, au = 0;        ///< level-frame specific force [m/s^2]
  double wx = 0, wy = 0, wz = 0;        ///< body-frame angular rate [rad/s]
  double wf = 0, wl = 0, wu = 0;        ///< level-frame angular rate [rad/s]
  double pos_accuracy = 0;              ///< horizontal position accuracy (north/east) [m]
  double vel_accuracy = 0;              ///< velocity accuracy (north/east) [m/s]
  int navstat = 0;                      ///< INS navigation status (4 = locked real-time solution)
  int numsats = 0;                      ///< satellites tracked by the primary receiver
  int posmode = 0;  ///< GPS position mode: 0 none .. 3 SPS, 4 differential, 5 RTK float,
                    ///< 6 RTK integer; -1 not reported (KITTI sync interpolated packets)
  int velmode = 0;
  int orimode = 0;
};

inline constexpr int kOxtsFields = 30;
inline constexpr int kOxtsNavstatLocked = 4;

/// Parses one packet line (30 numbers; the 5 status fields may be written as 4.000 etc. but must be
/// integers). Throws InputError(file, line, ...) on a wrong field count, an unparsable or
/// non-finite number, a latitude at or beyond a pole (|lat| >= 90) or a longitude beyond 180, or
/// a non-integer status field. t_ns is left 0.
OxtsPacket ParseOxtsLine(std::string_view text, const std::string& file, int line);

/// Reads `oxts_dir/timestamps.txt` and one `data/%010d.txt` per stamp. When dataformat.txt is
/// present it must list the 30 KITTI fields in the KITTI order (its known typo, `ay` on the az
/// line, is accepted; lines starting with '#' are comments). Throws InputError naming the file and
/// line on a missing folder/file, a count mismatch between stamps and data files, or bad content
/// (see ParseOxtsLine and ReadKittiTimestamps).
std::vector<OxtsPacket> ReadOxts(const std::string& oxts_dir);

/// R_n_b from the OXTS attitude (n = ENU at the packet's own position).
Eigen::Quaterniond OxtsAttitude(const OxtsPacket& p);

/// The OXTS poses T_w_b in one local ENU frame w anchored at `origin` (GeographicLib
/// LocalCartesian on WGS84). Each packet's attitude is carried from its own ENU frame into w, so
/// meridian convergence and earth curvature are accounted for.
std::vector<StampedPose> OxtsPosesEnu(const std::vector<OxtsPacket>& packets, double lat0_deg,
                                      double lon0_deg, double alt0_m);

/// Same with the origin at the first packet.
std::vector<StampedPose> OxtsPosesEnu(const std::vector<OxtsPacket>& packets);

/// The OXTS poses as the KITTI devkit computes them (convertOxtsToPose): a spherical Mercator
/// projection with the equatorial radius, scaled by cos(lat of the first packet), altitude as z,
/// attitude Rz(yaw) Ry(pitch) Rx(roll) without meridian convergence; origin at the first packet.
/// It is not metric: at 49 deg N east distances come out ~0.19 % short and north ~0.1 % long.
/// The KITTI odometry ground truth was made this way, so compare with it through this function;
/// use OxtsPosesEnu for anything metric.
std::vector<StampedPose> OxtsPosesKittiMercator(const std::vector<OxtsPacket>& packets);

}  // namespace fusemap

// Two SensorLogs read from different containers of the same messages hold the same values
// exactly (sources and scan paths aside); every scan is loaded from both and compared.
#pragma once

#include <gtest/gtest.h>

#include "fusemap/io/sensor_log.h"

namespace fusemap::test {

inline void ExpectSameLog(const SensorLog& a, const SensorLog& b) {
  ASSERT_EQ(a.imu.size(), b.imu.size());
  for (size_t i = 0; i < a.imu.size(); ++i) {
    EXPECT_EQ(a.imu[i].t_ns, b.imu[i].t_ns) << "imu " << i;
    EXPECT_EQ(a.imu[i].acc, b.imu[i].acc) << "imu " << i;
    EXPECT_EQ(a.imu[i].gyro, b.imu[i].gyro) << "imu " << i;
  }
  ASSERT_EQ(a.wheel.size(), b.wheel.size());
  for (size_t i = 0; i < a.wheel.size(); ++i) {
    EXPECT_EQ(a.wheel[i].t_ns, b.wheel[i].t_ns) << "wheel " << i;
    EXPECT_EQ(a.wheel[i].speed, b.wheel[i].speed) << "wheel " << i;
  }
  ASSERT_EQ(a.gnss.size(), b.gnss.size());
  for (size_t i = 0; i < a.gnss.size(); ++i) {
    EXPECT_EQ(a.gnss[i].t_ns, b.gnss[i].t_ns) << "gnss " << i;
    EXPECT_EQ(a.gnss[i].status, b.gnss[i].status) << "gnss " << i;
    EXPECT_EQ(a.gnss[i].lat_deg, b.gnss[i].lat_deg) << "gnss " << i;
    EXPECT_EQ(a.gnss[i].lon_deg, b.gnss[i].lon_deg) << "gnss " << i;
    EXPECT_EQ(a.gnss[i].alt_m, b.gnss[i].alt_m) << "gnss " << i;
    EXPECT_EQ(a.gnss[i].cov_enu, b.gnss[i].cov_enu) << "gnss " << i;
  }
  EXPECT_EQ(a.gnss_independent, b.gnss_independent);
  EXPECT_TRUE(a.ground_truth.empty() && b.ground_truth.empty());
  EXPECT_EQ(a.extrinsics.T_b_l.Matrix(), b.extrinsics.T_b_l.Matrix());
  EXPECT_EQ(a.extrinsics.T_b_o.Matrix(), b.extrinsics.T_b_o.Matrix());
  EXPECT_EQ(a.extrinsics.p_b_a, b.extrinsics.p_b_a);
  ASSERT_EQ(a.scans.size(), b.scans.size());
  ASSERT_EQ(a.loader == nullptr, b.loader == nullptr);
  for (size_t i = 0; i < a.scans.size(); ++i) {
    EXPECT_EQ(a.scans[i].t_ns, b.scans[i].t_ns) << "scan " << i;
    EXPECT_EQ(a.scans[i].t_start_ns, b.scans[i].t_start_ns) << "scan " << i;
    EXPECT_EQ(a.scans[i].t_end_ns, b.scans[i].t_end_ns) << "scan " << i;
    EXPECT_EQ(a.scans[i].index, b.scans[i].index) << "scan " << i;
    const LidarScan sa = a.LoadScan(i), sb = b.LoadScan(i);
    EXPECT_EQ(sa.t_ns, sb.t_ns);
    EXPECT_EQ(sa.t_start_ns, sb.t_start_ns);
    EXPECT_EQ(sa.t_end_ns, sb.t_end_ns);
    EXPECT_EQ(sa.has_point_times, sb.has_point_times);
    ASSERT_EQ(sa.points.size(), sb.points.size()) << "scan " << i;
    for (size_t k = 0; k < sa.points.size(); ++k) {
      const LidarPoint &p = sa.points[k], &q = sb.points[k];
      const bool same = p.x == q.x && p.y == q.y && p.z == q.z && p.intensity == q.intensity &&
                        p.dt_s == q.dt_s && p.ring == q.ring;
      EXPECT_TRUE(same) << "scan " << i << " point " << k;
    }
  }
}

}  // namespace fusemap::test

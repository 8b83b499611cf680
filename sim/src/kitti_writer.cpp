#include "fusemap/sim/kitti_writer.h"

#include <tbb/parallel_for.h>

#include <GeographicLib/LocalCartesian.hpp>
#include <atomic>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>

#include "fusemap/core/error.h"
#include "fusemap/io/kitti_time.h"
#include "fusemap/sim/sim_config.h"

namespace fusemap::sim {
namespace {

namespace fs = std::filesystem;

std::string Fmt(const char* f, ...) __attribute__((format(printf, 1, 2)));
std::string Fmt(const char* f, ...) {
  char buf[1024];
  va_list ap;
  va_start(ap, f);
  std::vsnprintf(buf, sizeof(buf), f, ap);
  va_end(ap);
  return buf;
}

class Out {
 public:
  explicit Out(const fs::path& p) : path_(p.string()), f_(std::fopen(path_.c_str(), "wb")) {
    if (!f_) throw InputError(path_, 0, "cannot open for writing");
  }
  ~Out() {
    if (f_) std::fclose(f_);
  }
  Out(const Out&) = delete;
  Out& operator=(const Out&) = delete;
  void Write(const std::string& s) { Write(s.data(), s.size()); }
  void Write(const void* data, size_t n) {
    if (n && std::fwrite(data, 1, n, f_) != n) throw InputError(path_, 0, "write failed");
    bytes_ += n;
  }
  uint64_t Close() {
    if (std::fclose(f_) != 0) {
      f_ = nullptr;
      throw InputError(path_, 0, "write failed on close");
    }
    f_ = nullptr;
    return bytes_;
  }

 private:
  std::string path_;
  std::FILE* f_;
  uint64_t bytes_ = 0;
};

void MakeDir(const fs::path& p) {
  std::error_code ec;
  fs::create_directories(p, ec);
  if (ec) throw InputError(p.string(), 0, "cannot create the folder: " + ec.message());
}

std::string Name(size_t i, const char* ext) { return Fmt("%010zu.%s", i, ext); }

double WrapPi(double a) { return std::remainder(a, 2.0 * M_PI); }

const char* kOxtsFormat =
    "lat:   latitude of the oxts-unit (deg)\n"
    "lon:   longitude of the oxts-unit (deg)\n"
    "alt:   altitude of the oxts-unit (m)\n"
    "roll:  roll angle (rad),    0 = level, positive = left side up,      range: -pi   .. +pi\n"
    "pitch: pitch angle (rad),   0 = level, positive = front down,        range: -pi/2 .. +pi/2\n"
    "yaw:   heading (rad),       0 = east,  positive = counter clockwise, range: -pi   .. +pi\n"
    "vn:    velocity towards north (m/s)\n"
    "ve:    velocity towards east (m/s)\n"
    "vf:    forward velocity, i.e. parallel to earth-surface (m/s)\n"
    "vl:    leftward velocity, i.e. parallel to earth-surface (m/s)\n"
    "vu:    upward velocity, i.e. perpendicular to earth-surface (m/s)\n"
    "ax:    acceleration in x, i.e. in direction of vehicle front (m/s^2)\n"
    "ay:    acceleration in y, i.e. in direction of vehicle left (m/s^2)\n"
    "az:    acceleration in z, i.e. in direction of vehicle top (m/s^2)\n"
    "af:    forward acceleration (m/s^2)\n"
    "al:    leftward acceleration (m/s^2)\n"
    "au:    upward acceleration (m/s^2)\n"
    "wx:    angular rate around x (rad/s)\n"
    "wy:    angular rate around y (rad/s)\n"
    "wz:    angular rate around z (rad/s)\n"
    "wf:    angular rate around forward axis (rad/s)\n"
    "wl:    angular rate around leftward axis (rad/s)\n"
    "wu:    angular rate around upward axis (rad/s)\n"
    "pos_accuracy:  position accuracy (north/east in m)\n"
    "vel_accuracy:  velocity accuracy (north/east in m/s)\n"
    "navstat:       navigation status (see navstat_to_string)\n"
    "numsats:       number of satellites tracked by primary GPS receiver\n"
    "posmode:       position mode of primary GPS receiver (see gps_mode_to_string)\n"
    "velmode:       velocity mode of primary GPS receiver (see gps_mode_to_string)\n"
    "orimode:       orientation mode of primary GPS receiver (see gps_mode_to_string)\n"
    "# fusemap sim: lat lon alt roll pitch yaw vn ve vl vu are the true IMU pose and velocity;\n"
    "# ax..wu are the simulated IMU (bias + noise; af al au wf wl wu = the same in the level\n"
    "# heading frame); vf is the simulated wheel speed (scale error + noise). The GNSS fixes are\n"
    "# in ../gnss/: here numsats = posmode = velmode = orimode = 0 (no GNSS solution in these\n"
    "# packets), pos_accuracy and vel_accuracy 0.02 (the pose is exact).\n";

const char* kGnssFormat =
    "lat:     latitude of the antenna (deg)\n"
    "lon:     longitude of the antenna (deg)\n"
    "alt:     altitude of the antenna (m)\n"
    "sigma_h: 1-sigma horizontal position noise per axis (east, north) (m)\n"
    "sigma_v: 1-sigma vertical position noise (m)\n"
    "status:  fix quality, 1 = GNSS fix (epochs without a fix are not written)\n"
    "# one line per file data/NNNNNNNNNN.txt, stamped by timestamps.txt; antenna.txt holds the\n"
    "# antenna position in the IMU frame (p_b_a, m)\n";

}  // namespace

std::string KittiStamp(int64_t t_ns) { return FormatKittiTimestamp(t_ns); }

std::string DriveFolderName(const SimConfig& config) {
  return Fmt("%s_drive_%04d_extract", config.date.c_str(), config.drive);
}

namespace {

// The calibration files of the date folder: the simulated lidar extrinsics and a nominal camera
// rig (no images are simulated).
void WriteCalibFiles(const fs::path& date_dir, const SimResult& res, WriteSummary* sum) {
  const SE3 T_l_b = res.T_b_l.Inverse();
  const Eigen::Matrix3d Rlb = T_l_b.R();
  const char* calib_time = "calib_time: 01-Jan-2030 00:00:00\n";
  {
    Out o(date_dir / "calib_imu_to_velo.txt");
    o.Write(calib_time);
    o.Write(Fmt("R: %.15e %.15e %.15e %.15e %.15e %.15e %.15e %.15e %.15e\n", Rlb(0, 0), Rlb(0, 1),
                Rlb(0, 2), Rlb(1, 0), Rlb(1, 1), Rlb(1, 2), Rlb(2, 0), Rlb(2, 1), Rlb(2, 2)));
    o.Write(Fmt("T: %.15e %.15e %.15e\n", T_l_b.p.x(), T_l_b.p.y(), T_l_b.p.z()));
    sum->bytes += o.Close();
  }
  {
    // Nominal camera 0 behind the lidar: x_cam = -y_velo, y_cam = -z_velo, z_cam = x_velo.
    Out o(date_dir / "calib_velo_to_cam.txt");
    o.Write(calib_time);
    o.Write(
        "R: 0.000000e+00 -1.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00 -1.000000e+00 "
        "1.000000e+00 0.000000e+00 0.000000e+00\n");
    o.Write("T: -4.000000e-03 -7.600000e-02 -2.720000e-01\n");
    o.Write("delta_f: 0.000000e+00 0.000000e+00\ndelta_c: 0.000000e+00 0.000000e+00\n");
    sum->bytes += o.Close();
  }
  {
    Out o(date_dir / "calib_cam_to_cam.txt");
    o.Write(calib_time);
    o.Write("corner_dist: 9.950000e-02\n");
    for (int c = 0; c < 4; ++c) {
      const double bx = -0.54 * (c % 2) + (c >= 2 ? 0.06 : 0.0);
      o.Write(Fmt("S_%02d: 1.392000e+03 5.120000e+02\n", c));
      o.Write(
          Fmt("K_%02d: 9.800000e+02 0.000000e+00 6.900000e+02 0.000000e+00 9.800000e+02 "
              "2.330000e+02 0.000000e+00 0.000000e+00 1.000000e+00\n",
              c));
      o.Write(Fmt("D_%02d: 0.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00\n", c));
      o.Write(
          Fmt("R_%02d: 1.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00 1.000000e+00 "
              "0.000000e+00 0.000000e+00 0.000000e+00 1.000000e+00\n",
              c));
      o.Write(Fmt("T_%02d: %.6e 0.000000e+00 0.000000e+00\n", c, bx));
      o.Write(Fmt("S_rect_%02d: 1.242000e+03 3.750000e+02\n", c));
      o.Write(
          Fmt("R_rect_%02d: 1.000000e+00 0.000000e+00 0.000000e+00 0.000000e+00 1.000000e+00 "
              "0.000000e+00 0.000000e+00 0.000000e+00 1.000000e+00\n",
              c));
      o.Write(
          Fmt("P_rect_%02d: 7.215377e+02 0.000000e+00 6.095593e+02 %.6e 0.000000e+00 "
              "7.215377e+02 1.728540e+02 0.000000e+00 0.000000e+00 0.000000e+00 1.000000e+00 "
              "0.000000e+00\n",
              c, 7.215377e+02 * bx));
    }
    sum->bytes += o.Close();
  }
}

// OXTS at the IMU rate: true pose and velocity, simulated IMU, wheel speed as vf.
void WriteOxts(const fs::path& drive, const SimResult& res, WriteSummary* sum) {
  const SimConfig& cfg = res.config;
  const GeographicLib::LocalCartesian enu(cfg.origin.lat_deg, cfg.origin.lon_deg, cfg.origin.alt_m);
  {
    Out f(drive / "oxts" / "dataformat.txt");
    f.Write(kOxtsFormat);
    sum->bytes += f.Close();
    Out ts(drive / "oxts" / "timestamps.txt");
    for (size_t k = 0; k < res.truth.size(); ++k) {
      const NavState& x = res.truth[k];
      const ImuSample& m = res.imu[k];
      double lat, lon, alt;
      std::vector<double> M(9);
      enu.Reverse(x.p.x(), x.p.y(), x.p.z(), lat, lon, alt, M);
      // OXTS attitude and velocity are relative to the local level (ENU) at the packet:
      // v_origin = M v_local, so R_local_b = M^T R_w_b.
      const Eigen::Matrix3d Mt =
          Eigen::Map<const Eigen::Matrix<double, 3, 3, Eigen::RowMajor>>(M.data()).transpose();
      const Eigen::Vector3d v_loc = Mt * x.v;
      const Eigen::Vector3d rpy = RpyFromQuat(Eigen::Quaterniond(Mt * x.q.toRotationMatrix()));
      const double yaw = rpy.z();
      const Eigen::Matrix3d R_level_b = (Eigen::AngleAxisd(rpy.y(), Eigen::Vector3d::UnitY()) *
                                         Eigen::AngleAxisd(rpy.x(), Eigen::Vector3d::UnitX()))
                                            .toRotationMatrix();
      const Eigen::Vector3d a_l = R_level_b * m.acc, w_l = R_level_b * m.gyro;
      const double vl = -std::sin(yaw) * v_loc.x() + std::cos(yaw) * v_loc.y();
      Out o(drive / "oxts" / "data" / Name(k, "txt"));
      o.Write(
          Fmt("%.15g %.15g %.15g %.15g %.15g %.15g %.15g %.15g %.15g %.15g %.15g "
              "%.15g %.15g %.15g %.15g %.15g %.15g %.15g %.15g %.15g %.15g %.15g %.15g "
              "0.02 0.02 4 0 0 0 0\n",
              lat, lon, alt, rpy.x(), rpy.y(), WrapPi(yaw), v_loc.y(), v_loc.x(),
              res.wheel[k].speed, vl, v_loc.z(), m.acc.x(), m.acc.y(), m.acc.z(), a_l.x(), a_l.y(),
              a_l.z(), m.gyro.x(), m.gyro.y(), m.gyro.z(), w_l.x(), w_l.y(), w_l.z()));
      sum->bytes += o.Close();
      ts.Write(KittiStamp(x.t_ns) + "\n");
    }
    sum->bytes += ts.Close();
    sum->oxts_packets = res.truth.size();
    // The encoder's noise as the density fusemap's noise.wheel_speed takes: white noise of
    // sigma_mps on each sample at the IMU period dt is a density of sigma_mps * sqrt(dt).
    const double dt = static_cast<double>(std::llround(1e9 / cfg.imu.rate_hz)) * 1e-9;
    Out n(drive / "oxts" / "noise.txt");
    n.Write(Fmt("wheel_speed: %.9g\n", cfg.wheel.sigma_mps * std::sqrt(dt)));
    n.Write(
        "note: white-noise density of the simulated wheel encoder (vf) in m/s/sqrt(Hz), its "
        "per-sample sigma times the square root of the sample period (scale error not "
        "included)\n");
    sum->bytes += n.Close();
  }
}

// GNSS fixes, each epoch its own file like oxts/.
void WriteGnss(const fs::path& drive, const SimResult& res, WriteSummary* sum) {
  const SimConfig& cfg = res.config;
  {
    Out f(drive / "gnss" / "dataformat.txt");
    f.Write(kGnssFormat);
    sum->bytes += f.Close();
    Out a(drive / "gnss" / "antenna.txt");
    a.Write(Fmt("p_b_a: %.15g %.15g %.15g\n", cfg.gnss.p_b_a.x(), cfg.gnss.p_b_a.y(),
                cfg.gnss.p_b_a.z()));
    sum->bytes += a.Close();
    Out ts(drive / "gnss" / "timestamps.txt");
    for (size_t k = 0; k < res.gnss.size(); ++k) {
      const GnssFix& g = res.gnss[k].fix;
      Out o(drive / "gnss" / "data" / Name(k, "txt"));
      o.Write(Fmt("%.15g %.15g %.15g %.15g %.15g %d\n", g.lat_deg, g.lon_deg, g.alt_m,
                  std::sqrt(g.cov_enu(0, 0)), std::sqrt(g.cov_enu(2, 2)), g.status));
      sum->bytes += o.Close();
      ts.Write(KittiStamp(g.t_ns) + "\n");
    }
    sum->bytes += ts.Close();
    sum->gnss_fixes = res.gnss.size();
  }
}

// Velodyne sweeps: stamps, then the points (ray-cast here, in parallel).
void WriteVelodyne(const fs::path& drive, const SimResult& res, WriteSummary* sum) {
  if (res.config.lidar.enabled) {
    const fs::path vel = drive / "velodyne_points";
    MakeDir(vel / "data");
    Out t0(vel / "timestamps_start.txt"), t1(vel / "timestamps.txt"),
        t2(vel / "timestamps_end.txt");
    for (const SweepTimes& s : res.sweeps) {
      t0.Write(KittiStamp(s.t_start_ns) + "\n");
      t1.Write(KittiStamp(s.t_ns) + "\n");
      t2.Write(KittiStamp(s.t_end_ns) + "\n");
    }
    sum->bytes += t0.Close() + t1.Close() + t2.Close();
    std::atomic<size_t> points{0};
    std::atomic<uint64_t> bytes{0};
    tbb::parallel_for(size_t{0}, res.sweeps.size(), [&](size_t k) {
      const SimulatedScan s = res.Sweep(k);
      std::vector<float> buf(4 * s.scan.points.size());
      for (size_t i = 0; i < s.scan.points.size(); ++i) {
        const LidarPoint& p = s.scan.points[i];
        buf[4 * i] = p.x;
        buf[4 * i + 1] = p.y;
        buf[4 * i + 2] = p.z;
        buf[4 * i + 3] = p.intensity;
      }
      Out o(vel / "data" / Name(k, "bin"));
      o.Write(buf.data(), buf.size() * sizeof(float));
      bytes += o.Close();
      points += s.scan.points.size();
    });
    sum->scans = res.sweeps.size();
    sum->points = points;
    sum->bytes += bytes;
  }
}

// Ground truth and the configuration, in the drive folder (where the KITTI reader looks) and
// ground_truth.txt and sim.yaml once more at the top of OUT.
void WriteTruthAndConfig(const fs::path& root, const fs::path& drive, const SimResult& res,
                         WriteSummary* sum) {
  const SimConfig& cfg = res.config;
  {
    Out gt(drive / "ground_truth.txt");
    Out st(drive / "ground_truth_states.txt");
    gt.Write("# t x y z qx qy qz qw  (T_w_b, body = IMU frame, w = local ENU at the start pose)\n");
    st.Write("# t px py pz qx qy qz qw vx vy vz bax bay baz bgx bgy bgz  (v_w_b, true biases)\n");
    for (const NavState& x : res.truth) {
      const std::string t = Fmt("%lld.%09lld", static_cast<long long>(x.t_ns / 1000000000LL),
                                static_cast<long long>(x.t_ns % 1000000000LL));
      const std::string pose = Fmt("%s %.15g %.15g %.15g %.15g %.15g %.15g %.15g", t.c_str(),
                                   x.p.x(), x.p.y(), x.p.z(), x.q.x(), x.q.y(), x.q.z(), x.q.w());
      gt.Write(pose + "\n");
      st.Write(pose + Fmt(" %.15g %.15g %.15g %.15g %.15g %.15g %.15g %.15g %.15g\n", x.v.x(),
                          x.v.y(), x.v.z(), x.ba.x(), x.ba.y(), x.ba.z(), x.bg.x(), x.bg.y(),
                          x.bg.z()));
    }
    sum->bytes += gt.Close() + st.Close();
    Out y(drive / "sim.yaml");
    y.Write(SimConfigToYaml(cfg));
    sum->bytes += y.Close();
    std::error_code ec;
    for (const char* f : {"ground_truth.txt", "sim.yaml"}) {
      fs::copy_file(drive / f, root / f, fs::copy_options::overwrite_existing, ec);
      if (ec) throw InputError((root / f).string(), 0, "cannot write: " + ec.message());
    }
  }
}

}  // namespace

WriteSummary WriteKittiRaw(const SimResult& res, const std::string& out_dir) {
  const SimConfig& cfg = res.config;
  const fs::path root(out_dir);
  const fs::path date_dir = root / cfg.date;
  const fs::path drive = date_dir / DriveFolderName(cfg);
  WriteSummary sum;
  sum.drive_dir = drive.string();
  MakeDir(drive / "oxts" / "data");
  MakeDir(drive / "gnss" / "data");
  WriteCalibFiles(date_dir, res, &sum);
  WriteOxts(drive, res, &sum);
  WriteGnss(drive, res, &sum);
  WriteVelodyne(drive, res, &sum);
  WriteTruthAndConfig(root, drive, res, &sum);
  return sum;
}

}  // namespace fusemap::sim
